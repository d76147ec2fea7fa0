"""Tip-loaded anisotropic cantilevers with a general W, against an independent solution of the
Kirchhoff equations written here (rotation matrices, not rodopt's Euler parameters):
    r' = d3,  R' = R [u]x (R = [d1 d2 d3]),  m' = -d3 x n  (fixed frame, n = F constant),
    u = phi(R^T m), phi = (dW/dw)^-1,
clamped at s = 0 (r = 0, R = I) with m(L) = 0, by shooting on m(0) (DOP853 at rtol 1e-12 and
Newton with finite-difference Jacobians). phi is written out by hand: Cardano's root of
K w + beta w^3 = v for the separable quartic, K^-1 v for the coupled matrix, with K and beta
varying along s for the tabulated cases. The variational
error falls as h^2 (fitted), and the Hamiltonian cross-check agrees."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import rodopt
from rodopt.scene import build_scene

L = 1.0
F = np.array([1.5, 0.8, -0.6])  # a dead tip force out of every symmetry plane
KD = np.array([1.0, 2.5, 0.7])
BETA = np.array([2.0, 1.0, 3.0])
KM = np.array([[1.0, 0.25, 0.3], [0.25, 2.5, 0.2], [0.3, 0.2, 0.7]])  # bend-twist and bend-bend coupling


KM_END = np.array([[2.0, -0.2, 0.1], [-0.2, 1.0, 0.3], [0.1, 0.3, 1.5]])  # the far end of a table of matrices


def cardano(K, beta, v):
    """The real root of beta w^3 + K w - v = 0 (one real root for K, beta > 0)."""
    p, q = K / beta, -v / beta
    D = np.sqrt(q**2 / 4 + p**3 / 27)
    return np.cbrt(-q / 2 + D) + np.cbrt(-q / 2 - D)


def phi_quartic(v, s):
    return cardano(KD, BETA, v)


def phi_tapered_quartic(v, s):
    """K from the table [KD at 0, KD/2 at L], beta(s) = BETA (1 + s)."""
    return cardano(KD * (1 - 0.5 * s / L), BETA * (1 + s), v)


def phi_matrix(v, s):
    return np.linalg.solve(KM, v)


def phi_matrix_table(v, s):
    return np.linalg.solve(KM + (KM_END - KM) * s / L, v)


def _skew(u):
    return np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])


def kirchhoff(phi):
    """Tip position, clamp moment m(0) (fixed frame) and the strains along s, by shooting."""

    def rhs(s, y):
        R = y[3:12].reshape(3, 3)
        m = y[12:15]
        u = phi(R.T @ m, s)
        return np.concatenate([R[:, 2], (R @ _skew(u)).ravel(), -np.cross(R[:, 2], F)])

    def shoot(m0):
        y0 = np.concatenate([np.zeros(3), np.eye(3).ravel(), m0])
        return solve_ivp(rhs, (0, L), y0, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)

    m0 = fsolve(lambda m0: shoot(m0).y[12:15, -1], np.cross([0, 0, L], F), xtol=1e-13)
    sol = shoot(m0)
    assert np.max(np.abs(sol.y[12:15, -1])) < 1e-10
    return sol.y[0:3, -1], m0


def scene(stiffness, energy, elements):
    rod = {"length": L, "stiffness": stiffness}
    if energy:
        rod["energy"] = energy
    return build_scene({"name": "cantilever", "rod": rod,
                        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": F.tolist()}},
                        "discretisation": {"elements": elements}, "solver": {"stability": False}})


QUARTIC = "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*(b1*w1**4 + b2*w2**4 + b3*w3**4)"
CASES = {
    "quartic": (KD.tolist(), {"expression": QUARTIC, "parameters": dict(zip(("b1", "b2", "b3"), BETA.tolist()))},
                phi_quartic),
    "coupled matrix": (KM.tolist(), None, phi_matrix),
    # tables in s: the diagonal tabulated under an expression that also reads s, and a table of matrices
    "tapered quartic": ({"s": [0, L], "values": [KD.tolist(), (KD / 2).tolist()]},
                        {"expression": QUARTIC.replace("0.25*(", "0.25*(1 + s)*("),
                         "parameters": dict(zip(("b1", "b2", "b3"), BETA.tolist()))}, phi_tapered_quartic),
    "table of matrices": ({"s": [0, L], "values": [KM.tolist(), KM_END.tolist()]}, None, phi_matrix_table),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_tip_loaded_anisotropic_cantilever_against_kirchhoff(case):
    stiffness, energy, phi = CASES[case]
    tip, m0 = kirchhoff(phi)
    Ns = np.array([10, 20, 40])
    errors = []
    for N in Ns:
        result = rodopt.solve(scene(stiffness, energy, int(N)))
        v = result.variational
        assert v.converged, v.message
        errors.append(max(np.linalg.norm(v.equilibrium.end_position - tip), np.linalg.norm(v.equilibrium.start_moment - m0)))
    slope = np.polyfit(np.log(L / Ns), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)
    lam = float(np.max(np.abs(v.equilibrium.u)))  # the rate at which the frame turns
    assert errors[-1] < L * (lam * L / Ns[-1]) ** 2
    ham = result.sections["hamiltonian"]
    assert ham.converged, ham.message
    assert np.linalg.norm(ham.equilibrium.end_position - tip) < 1e-8
    assert np.linalg.norm(ham.equilibrium.start_moment - m0) < 1e-8
    assert result.sections["cross_check"] == "agree"
    # the shooting's fixed-frame balance, integrated between its samples: exact up to the integrator
    assert result.sections["comparison"]["fixed_frame_balance_residual"]["hamiltonian"] < 1e-9
