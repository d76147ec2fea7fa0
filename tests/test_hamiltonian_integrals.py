"""Each integral (7.160-7.162) is constant along a random trajectory of (7.159), and the two
constitutive ones fail exactly where the seed says they do not apply."""

import casadi as ca
import numpy as np
import pytest

from rodopt.hamiltonian import system
from rodopt.hamiltonian.loads import LOAD
from rodopt.hamiltonian.shooting import integrator_options, interval_dae

rng = np.random.default_rng(3)
GRID = np.linspace(0.05, 1.0, 20)
CONSERVED = 1e-10


def trajectory(Ka, Kb, ua, ub, length=1.0):
    """Integrals (20 samples x 10) along the flow from a random phase point."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x0 = np.r_[rng.normal(size=3), q, rng.normal(size=3), rng.normal(size=4)]
    F = ca.integrator("random", "cvodes", interval_dae(), 0.0, list(GRID), integrator_options(1e-13, 1e-13))
    p = np.r_[length, Ka, Kb, ua, ub, np.zeros(LOAD)]  # no load along the rod
    X = np.column_stack([x0, np.asarray(F(x0=x0, p=p)["xf"])])
    taus = np.r_[0.0, GRID]
    K = np.outer(1 - taus, Ka) + np.outer(taus, Kb)
    U = np.outer(1 - taus, ua) + np.outer(taus, ub)
    return np.asarray(system.functions()["integrals"].map(len(taus))(X, K.T, U.T)).T


def drift(I, name):
    values = I[:, system.INTEGRALS[name]]
    return float(np.max(np.linalg.norm(values - values[0], axis=1)))


def test_general_rod_keeps_the_eight_integrals():
    """Anisotropic, s-dependent K and u^: n, mbar + r x n, |q|^2, nu.q + 2 r.n stay put; m3 and
    H do not (the rod is neither isotropic nor uniform)."""
    I = trajectory([1.0, 2.0, 0.7], [1.5, 1.2, 0.9], [0.3, -0.2, 0.5], [0.1, 0.4, -0.3])
    for name in ("n", "moment", "q_norm", "gauge"):
        assert drift(I, name) < CONSERVED, name
    assert drift(I, "m3") > 1e-3
    assert drift(I, "H") > 1e-3


def test_isotropic_rod_keeps_m3():
    """K1 = K2 and u^1 = u^2 = 0, both s-dependent: m3 is a ninth integral, H is not one."""
    I = trajectory([1.0, 1.0, 0.6], [1.8, 1.8, 0.9], [0.0, 0.0, 0.4], [0.0, 0.0, -0.5])
    assert drift(I, "m3") < CONSERVED
    assert drift(I, "H") > 1e-3
    for name in ("n", "moment", "q_norm", "gauge"):
        assert drift(I, name) < CONSERVED, name


@pytest.mark.parametrize("uhat", [[0.0, 0.0, 0.0], [0.7, -0.4, 1.1]])
def test_uniform_rod_keeps_H(uhat):
    """Constant anisotropic K and u^: H (7.158) is a tenth integral, m3 is not one."""
    K = [1.0, 2.5, 0.8]
    I = trajectory(K, K, uhat, uhat)
    assert drift(I, "H") < CONSERVED
    assert drift(I, "m3") > 1e-3
