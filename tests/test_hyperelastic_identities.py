"""The Legendre identities (7.149-7.151) and Hamilton's equations (7.159) for a general W, by
automatic differentiation (CasADi) and by finite differences (numpy), on random points.

W here is coupled, non-polynomial and depends on s: no quadratic shortcut can pass."""

import casadi as ca
import numpy as np
import pytest

from rodopt.constitutive import Coupled, Expression
from rodopt.geometry import quaternion as quat
from rodopt.hamiltonian import system

TEXT = ("0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.3*K1*w1*w3 + 0.25*beta*(w1**2 + w2**2)**2"
        " + c*(cosh(w3) - 1)*(1 + 0.5*s)")
LAW = Expression(TEXT, ("beta", "c"))
K_ROW = np.array([1.2, 2.0, 0.9, 0.4, 1.5, 0.7])  # K1 K2 K3 s beta c
MATRIX = Coupled()
M_ROW = np.array([1.0, 2.5, 0.7, 0.2, 0.3, 0.25])  # K11 K22 K33 K23 K13 K12
rng = np.random.default_rng(5)
W = rng.normal(size=(12, 3)) * np.array([[0.3], [1.0], [2.0]]).repeat(4, 0)


def fd_gradient(f, x, eps=1e-6):
    """Central differences of a function of the strains (..., 3): the last axis is d/dx_i."""
    out = np.zeros(np.shape(f(x)) + (3,))
    for i in range(3):
        e = np.zeros(3)
        e[i] = eps
        out[..., i] = (f(x + e) - f(x - e)) / (2 * eps)
    return out


@pytest.mark.parametrize("law, k", [(LAW, K_ROW), (MATRIX, M_ROW)], ids=["expression", "matrix"])
def test_legendre_identities_by_finite_differences(law, k):
    v = law.moment(W, k)
    # v = dW/dw (7.149), and its Jacobian the Hessian
    assert np.allclose(v, fd_gradient(lambda w: law.energy(w, k), W), rtol=1e-7, atol=1e-7)
    H = law.hessian(W, k)
    fdH = np.stack([fd_gradient(lambda w: law.moment(w, k)[..., i], W) for i in range(3)], -2)
    assert np.allclose(H, fdH, rtol=1e-6, atol=1e-6)
    # phi inverts it (7.150)
    assert np.allclose(law.strain(v, k), W, rtol=1e-10, atol=1e-12)
    # dW*/dv = phi(v), d2W*/dv2 = (d2W/dw2)^-1 (7.151)
    assert np.allclose(fd_gradient(lambda x: law.conjugate(x, k), v), W, rtol=1e-6, atol=1e-6)
    fdHs = np.stack([fd_gradient(lambda x: law.strain(x, k)[..., i], v) for i in range(3)], -2)
    assert np.allclose(fdHs, np.linalg.inv(H), rtol=1e-5, atol=1e-6)
    # W* is the Legendre transform: sup over w' of v.w' - W(w'), attained at w' = phi(v) (Fenchel)
    Ws = law.conjugate(v, k)
    for _ in range(20):
        other = W + rng.normal(size=W.shape) * 0.5
        assert np.all(Ws >= np.sum(v * other, -1) - law.energy(other, k) - 1e-12 * (1 + np.abs(Ws)))
    assert np.allclose(Ws, np.sum(v * W, -1) - law.energy(W, k), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("law, k", [(LAW, K_ROW), (MATRIX, M_ROW)], ids=["expression", "matrix"])
def test_legendre_identities_by_automatic_differentiation(law, k):
    """The symbolic laws (phi by Newton with its implicit-function derivative for the
    expression) against the numpy ones: phi, dW*/dv = phi, d2W*/dv2 = (d2W/dw2)^-1."""
    v, kk = ca.SX.sym("v", 3), ca.SX.sym("k", law.size)
    Ws = law.conjugate_sx(v, kk)
    grad = ca.gradient(Ws, v)
    hess, _ = ca.hessian(Ws, v)
    fn = ca.Function("f", [v, kk], [law.strain_sx(v, kk), grad, hess, Ws, law.energy_at_moment_sx(v, kk)])
    w, kk = ca.SX.sym("w", 3), ca.SX.sym("k", law.size)
    moment = ca.Function("m", [w, kk], [law.moment_sx(w, kk), law.energy_sx(w, kk)])
    for w_true in W:
        vv, Wv = (np.asarray(x).ravel() for x in moment(w_true, k))
        assert np.allclose(vv, law.moment(w_true, k), rtol=1e-13, atol=1e-13)
        assert Wv[0] == pytest.approx(float(law.energy(w_true, k)), rel=1e-13, abs=1e-14)
        phi, g, H, ws, e = (np.asarray(x) for x in fn(vv, k))
        assert np.allclose(phi.ravel(), w_true, rtol=1e-11, atol=1e-12)
        assert np.allclose(g.ravel(), w_true, rtol=1e-11, atol=1e-12)
        assert np.allclose(H, np.linalg.inv(law.hessian(w_true, k)), rtol=1e-9, atol=1e-11)
        assert ws.item() == pytest.approx(float(law.conjugate(vv, k)), rel=1e-11, abs=1e-12)
        assert e.item() == pytest.approx(float(law.energy(w_true, k)), rel=1e-11, abs=1e-12)


def test_dimensionless_form_is_the_same_law_in_units_of_L_and_K0():
    """W~(w~) = (L^2/K0) W(w~/L): moments in K0/L, strains in 1/L, energy in K0/L^2."""
    L, K0 = 2.5, 3.0
    scaled = LAW.scaled()
    k = np.r_[K_ROW, L, K0]
    assert np.allclose(scaled.energy(W * L, k), LAW.energy(W, K_ROW) * L**2 / K0, rtol=1e-13)
    assert np.allclose(scaled.moment(W * L, k), LAW.moment(W, K_ROW) * L / K0, rtol=1e-13)
    assert np.allclose(scaled.strain(LAW.moment(W, K_ROW) * L / K0, k), W * L, rtol=1e-10, atol=1e-12)
    assert np.allclose(scaled.diagonal(k), K_ROW[:3] / K0)


@pytest.mark.parametrize("law, k", [(LAW, K_ROW), (MATRIX, M_ROW)], ids=["expression", "matrix"])
def test_vector_field_is_hamiltons_equations_of_H_for_a_general_W(law, k):
    """(7.159) = (dH/dn, dH/dnu, -dH/dr, -dH/dq) with H = W*(m) + u^.m + n.d3 (7.154), by AD of H
    and by central differences of the numbers of H."""
    fns = system.functions(law)
    x = ca.SX.sym("x", 14)
    kk, uhat = ca.SX.sym("k", law.size), ca.SX.sym("uhat", 3)
    f, H = system.vector_field_sx(x, kk, uhat, law=law)
    g = ca.gradient(H, x)
    check = ca.Function("check", [x, kk, uhat], [f, ca.vertcat(g[7:10], g[10:14], -g[0:3], -g[3:7])])
    for _ in range(4):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        m = rng.normal(size=3) * 1.5
        r, n = rng.normal(size=3), rng.normal(size=3)
        nu = system.conjugate_from_moments(q, m, r, n)
        xv = np.concatenate([r, q, n, nu])
        uv = rng.normal(size=3) * 0.3
        a, b = (np.asarray(z).ravel() for z in check(xv, k, uv))
        assert np.allclose(a, b, atol=1e-10)
        Hn = lambda z: float(fns["hamiltonian"](z, k, uv, np.zeros(3)))  # noqa: E731
        eps = 1e-6
        grad = np.array([(Hn(xv + eps * e) - Hn(xv - eps * e)) / (2 * eps) for e in np.eye(14)])
        assert np.allclose(a, np.concatenate([grad[7:10], grad[10:14], -grad[0:3], -grad[3:7]]), atol=1e-6)
        # q' = 1/2 sum u_i B_i q with u = u^ + phi(m) (7.156)
        u = uv + law.strain(m, k)
        assert np.allclose(a[3:7], 0.5 * np.einsum("i,ijl,l->j", u, quat.B, q), atol=1e-10)
