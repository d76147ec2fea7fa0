"""A fixed-step explicit Runge-Kutta integrator of order 8 for the interval flows of (7.159).

The alternative to CVODES (``hamiltonian.integrator: rk8``). The tableau is Dormand and
Prince's 12-stage eighth-order one (DOP853, its eighth-order weights; scipy ships the
coefficients). Steps are uniform in the interval's dimensionless tau in [0, 1], so the flow
is one CasADi Function (a ``mapaccum`` over the steps), and its 14 x 14 sensitivity is the
exact derivative of that discrete flow by forward AD: Newton sees the Jacobian of exactly the
map it solves with. The error is O((lambda dt)^8); with lambda dt <= STEP_RESOLUTION the tip of
the alpha = 3 cantilever is exact to 1e-12 (8 steps), where CVODES at rtol 1e-14 takes ~20x
longer with its 196 sensitivity equations.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..constitutive import Diagonal, Law
from . import system
from .shooting import interval_field, law_sources, per_interval

ORDER = 8
STEP_RESOLUTION = 0.25  # lambda * dt per step: the error ~ (0.25)^8 times the tableau's constant


@lru_cache(maxsize=None)
def dop853_tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, c) of the order-8 Dormand-Prince tableau (the stages DOP853 steps with), from
    scipy's coefficient file read on its own: importing scipy.integrate for it costs 30-70 ms
    of a first solve (quadrature, BDF, cubature modules) that nothing else needs."""
    import importlib.util
    from pathlib import Path

    import scipy

    path = Path(scipy.__file__).parent / "integrate" / "_ivp" / "dop853_coefficients.py"
    spec = importlib.util.spec_from_file_location("rodopt._dop853_coefficients", path)
    if spec is not None and path.is_file():
        dop = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(dop)
    else:  # another layout of scipy: the ordinary import
        from scipy.integrate._ivp import dop853_coefficients as dop
    s = dop.N_STAGES
    return np.asarray(dop.A[:s, :s], float), np.asarray(dop.B, float), np.asarray(dop.C[:s], float)


def _field(x, tau, p, energy: bool, law: Law):
    f, w = interval_field(x[: system.STATE], tau, p, law)
    return ca.vertcat(f, w) if energy else f  # with the elastic energy int W ds


@lru_cache(maxsize=None)
def step(energy: bool = False, law: Law = Diagonal()) -> ca.Function:
    """One step (x, tau, dt, p) -> x after dt; with ``energy`` the state carries int W ds."""
    A, B, C = dop853_tableau()
    n = system.STATE + (1 if energy else 0)
    x = ca.SX.sym("x", n)
    tau, dt = ca.SX.sym("tau"), ca.SX.sym("dt")
    p = ca.SX.sym("p", per_interval(law))
    k = []
    for i in range(len(B)):
        xi = x + dt * sum(A[i, j] * k[j] for j in range(i) if A[i, j] != 0) if i else x
        k.append(_field(xi, tau + C[i] * dt, p, energy, law))
    xn = x + dt * sum(B[i] * k[i] for i in range(len(B)) if B[i] != 0)
    return ca.Function("rk8_step", [x, tau, dt, p], [xn], ["x", "tau", "dt", "p"], ["xf"])


@lru_cache(maxsize=None)
def _steps(count: int, energy: bool, law: Law = Diagonal()) -> ca.Function:
    """count steps with given (tau_k, dt_k): x0 -> the state after every step (n x count)."""
    one = step(energy, law)
    return one.mapaccum("rk8_steps", count, [0], [0])


@lru_cache(maxsize=None)
def flow(count: int, law: Law = Diagonal()) -> ca.Function:
    """x0 (14), p (the interval's numbers) -> xf: tau in [0, 1] in ``count`` uniform steps."""
    x0 = ca.MX.sym("x0", system.STATE)
    p = ca.MX.sym("p", per_interval(law))
    taus = ca.DM(np.arange(count) / count).T
    X = _steps(count, False, law)(x0, taus, ca.DM.ones(1, count) / count, p)
    return ca.Function("rk8_flow", [x0, p], [X[:, -1]], ["x0", "p"], ["xf"])


@lru_cache(maxsize=None)
def sensitivity(count: int, law: Law = Diagonal()) -> ca.Function:
    """Like CVODES on the variational equations: x0 = (x, vec S0) -> xf = (x(1), vec dx(1)/dx(0)).
    S0 is ignored (the identity): the derivative is of the discrete flow, by forward AD."""
    x0 = ca.MX.sym("x", system.STATE)
    p = ca.MX.sym("p", per_interval(law))
    xf = flow(count, law)(x0, p)
    inner = ca.Function("rk8_flow_jacobian", [x0, p], [ca.vertcat(xf, ca.vec(ca.jacobian(xf, x0)))])
    z0 = ca.MX.sym("x0", system.STATE * (system.STATE + 1))
    return ca.Function("rk8_sensitivity", [z0, p], [inner(z0[: system.STATE], p)], ["x0", "p"], ["xf"])


def compiled(count: int, law: Law = Diagonal()) -> tuple[ca.Function, ca.Function]:
    """flow and sensitivity of ``count`` steps as generated C (rodopt.codegen's disk cache);
    the CasADi graph where no compiler works."""
    import logging
    from pathlib import Path

    from .. import codegen

    here = Path(__file__).parent
    try:
        fns = codegen.cached("rk8", f"steps={count} law={law!r}",
                             [here / n for n in ("rk.py", "system.py", "shooting.py", "loads.py")] + law_sources(),
                             lambda: [flow(count, law), sensitivity(count, law)],
                             what=f"the rk8 flow and its sensitivity ({count} steps per interval)")
        return fns["rk8_flow"], fns["rk8_sensitivity"]
    except (OSError, codegen.CompileError) as e:
        logging.getLogger("rodopt.hamiltonian").warning("rk8 not compiled (%s): using the CasADi graph", e)
        return flow(count, law), sensitivity(count, law)


def steps_for(rate: float, interval: float) -> int:
    """Uniform steps for a dimensionless interval length where the solution turns at ``rate``
    (per unit dimensionless s): lambda dt <= STEP_RESOLUTION, at least 2."""
    return int(max(2, np.ceil(rate * interval / STEP_RESOLUTION)))


class Sampler:
    """States inside an interval (and its energy) from the same RK8 map, on a grid holding
    every sample point, each gap cut into steps of at most 1/count."""

    def __init__(self, count: int, law: Law = Diagonal()):
        self.count = count
        self.law = law

    def interval(self, x0: np.ndarray, material: np.ndarray, taus: np.ndarray) -> tuple[np.ndarray, float]:
        """The states at the relative positions ``taus`` of one interval, integrated by the rk8
        scheme from ``x0`` with the interval's material (the grid refined to hit every tau)."""
        taus = np.asarray(taus, float)
        points = np.unique(np.r_[0.0, taus, 1.0])
        grid = [0.0]
        for a, b in zip(points[:-1], points[1:]):
            pieces = max(1, int(np.ceil((b - a) * self.count - 1e-9)))
            grid += list(a + (b - a) * np.arange(1, pieces + 1) / pieces)
        grid = np.array(grid)
        fn = _steps(len(grid) - 1, True, self.law)
        X = np.asarray(fn(np.r_[x0, 0.0], grid[:-1][None, :], np.diff(grid)[None, :], material))
        X = np.column_stack([np.r_[x0, 0.0], X])
        index = np.searchsorted(grid, taus - 1e-15)
        index = np.clip(index, 0, len(grid) - 1)
        # the grid point nearest each sample (they are on the grid up to rounding)
        better = np.clip(index - 1, 0, len(grid) - 1)
        index = np.where(np.abs(grid[better] - taus) < np.abs(grid[index] - taus), better, index)
        return X[: system.STATE, index], float(X[system.STATE, -1])
