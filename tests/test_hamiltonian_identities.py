"""Identities behind (7.143-7.162) beyond tests/test_quaternion.py: the quaternion algebra of
B_i and F_i, dd3/dq B_j q, and the symbolic vector field being Hamilton's equations of H."""

import casadi as ca
import numpy as np
import pytest

from rodopt.geometry import quaternion as quat
from rodopt.geometry import symbolic
from rodopt.hamiltonian import system

rng = np.random.default_rng(11)
QS = [q / np.linalg.norm(q) for q in rng.normal(size=(6, 4))]
EPS = np.zeros((3, 3, 3))
for i, j, k in [(0, 1, 2), (1, 2, 0), (2, 0, 1)]:
    EPS[i, j, k], EPS[j, i, k] = 1.0, -1.0


def test_B_algebra_and_F_commute_with_B():
    """B_i q = q e_i and F_i q = e_i q (Hamilton products with the pure unit quaternions), so
    B_i B_j = -delta_ij I - eps_ijk B_k, F_i F_j = -delta_ij I + eps_ijk F_k, and body and
    fixed rotations commute: B_i F_j = F_j B_i."""
    I = np.eye(4)
    for i in range(3):
        for j in range(3):
            expected_B = -(i == j) * I - np.einsum("k,kab->ab", EPS[i, j], quat.B)
            expected_F = -(i == j) * I + np.einsum("k,kab->ab", EPS[i, j], quat.F)
            assert np.allclose(quat.B[i] @ quat.B[j], expected_B)
            assert np.allclose(quat.F[i] @ quat.F[j], expected_F)
            assert np.allclose(quat.B[i] @ quat.F[j], quat.F[j] @ quat.B[i])


@pytest.mark.parametrize("q", QS)
def test_F_q_orthonormal_basis(q):
    M = np.stack([q] + [quat.F[i] @ q for i in range(3)])
    assert np.allclose(M @ M.T, np.eye(4), atol=1e-14)


@pytest.mark.parametrize("q", QS)
def test_d3_jacobian_on_body_generators(q):
    """(dd3/dq) B_j q = 2 eps_j3k d_k, the step from (7.143) to (7.144)."""
    D = quat.directors(q)
    J = quat.d3_jacobian(q)
    for j in range(3):
        assert np.allclose(J @ quat.B[j] @ q, 2 * D @ EPS[j, 2], atol=1e-14)


@pytest.mark.parametrize("q", QS[:3])
def test_moments_do_not_see_the_gauge(q):
    """m_i = nu.B_i q / 2 is the same for nu and nu + c q (7.155, 7.162)."""
    m, r, n = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    nu = system.conjugate_from_moments(q, m, r, n)
    assert np.isclose(nu @ q + 2 * r @ n, 0.0, atol=1e-13)
    assert np.allclose(system.body_moments(q, nu), m, atol=1e-13)
    assert np.allclose(system.body_moments(q, nu + 3.7 * q), m, atol=1e-13)


def test_symbolic_pieces_match_numpy():
    q = ca.SX.sym("q", 4)
    J = ca.Function("J", [q], [symbolic.d3_jacobian_sx(q), symbolic.d3_sx(q)])
    for qv in QS:
        Jv, dv = J(qv)
        assert np.allclose(np.asarray(Jv), quat.d3_jacobian(qv), atol=1e-15)
        assert np.allclose(np.asarray(dv).ravel(), quat.d3(qv), atol=1e-15)


def test_vector_field_is_hamiltons_equations_of_H():
    """(7.159) = (dH/dn, dH/dnu, -dH/dr, -dH/dq) with H of (7.158), on random phase points."""
    x = ca.SX.sym("x", 14)
    K, uhat = ca.SX.sym("K", 3), ca.SX.sym("uhat", 3)
    f, H = system.vector_field_sx(x, K, uhat)
    g = ca.gradient(H, x)
    symplectic = ca.vertcat(g[7:10], g[10:14], -g[0:3], -g[3:7])
    check = ca.Function("check", [x, K, uhat], [f, symplectic])
    for _ in range(5):
        xv = rng.normal(size=14)
        Kv, uv = rng.uniform(0.5, 2, 3), rng.normal(size=3)
        a, b = check(xv, Kv, uv)
        assert np.allclose(np.asarray(a), np.asarray(b), atol=1e-12)
