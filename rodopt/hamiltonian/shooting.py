"""Single and multiple shooting for (7.159), with exact sensitivities of the integrated flow.

The arc [0, L] is cut into intervals at the shooting nodes and at the breakpoints of the
material tables; on each interval the dimensionless flow is one CVODES call over
tau in [0, 1] (s = a + tau h), the material linear in tau. Segment k > 0 starts from an
unknown state x_k (14 numbers): the residual is
    [ x_k - Phi_k(x_{k-1}) for every interior node ;  end conditions(Phi(x_{M-1})) ]
and the Jacobian is CasADi's derivative of that graph: CVODES forward sensitivities, not
finite differences. A problem is built once per structure (boundary layout, intervals,
segments, tolerances) and called with the numbers.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from . import system
from .boundary import Boundary

MATERIAL = 13  # per interval: h, K_a, K_b, u^_a, u^_b


def interval_dae(quadrature: bool = False) -> dict:
    """The flow of one interval in tau in [0, 1]; p = (h, K_a, K_b, u^_a, u^_b)."""
    x = ca.SX.sym("x", system.STATE)
    tau = ca.SX.sym("tau")
    p = ca.SX.sym("p", MATERIAL)
    h, Ka, Kb, ua, ub = p[0], p[1:4], p[4:7], p[7:10], p[10:13]
    K = Ka + tau * (Kb - Ka)
    uhat = ua + tau * (ub - ua)
    f, _ = system.vector_field_sx(x, K, uhat)
    dae = {"x": x, "t": tau, "p": p, "ode": h * f}
    if quadrature:
        _, q, _, nu = system.split(x)
        m = system.body_moments_sx(q, nu)
        dae["quad"] = h * ca.sum1(m**2 / (2 * K))  # elastic energy W* (7.153)
    return dae


def integrator_options(rtol: float, atol: float) -> dict:
    # Adams: the flow is not stiff, and at tight tolerances it takes fewer steps than BDF.
    return {
        "reltol": rtol,
        "abstol": atol,
        "max_num_steps": 200000,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
        "fsens_err_con": True,
        "print_stats": False,
    }


@dataclass(frozen=True)
class Structure:
    boundary: tuple
    intervals: int
    segment_starts: tuple[int, ...]  # interval index where each segment begins (0 first)
    rtol: float
    atol: float

    @property
    def segments(self) -> int:
        return len(self.segment_starts)


class ShootingProblem:
    """The residual and Jacobian of one structure as CasADi Functions of (w, p)."""

    def __init__(self, structure: Structure, boundary: Boundary):
        t0 = time.perf_counter()
        self.structure = structure
        self.boundary = boundary
        self.flow = ca.integrator("interval_flow", "cvodes", interval_dae(), 0.0, 1.0,
                                  integrator_options(structure.rtol, structure.atol))
        self._build()
        self.build_seconds = time.perf_counter() - t0

    @property
    def n_w(self) -> int:
        return self.boundary.n_unknowns + system.STATE * (self.structure.segments - 1)

    @property
    def n_p(self) -> int:
        return Boundary.param_size() + MATERIAL * self.structure.intervals

    def _build(self) -> None:
        st, bd = self.structure, self.boundary
        w = ca.MX.sym("w", self.n_w)
        p = ca.MX.sym("p", self.n_p)
        pb = p[: Boundary.param_size()]
        mat = ca.reshape(p[Boundary.param_size():], MATERIAL, st.intervals)
        d0 = bd.n_unknowns
        X = bd.initial_state(w[:d0], pb)
        starts, residual = [], []
        segment = 0
        for j in range(st.intervals):
            if j > 0 and j in st.segment_starts:
                segment += 1
                xk = w[d0 + system.STATE * (segment - 1): d0 + system.STATE * segment]
                residual.append(X - xk)
                X = xk
            starts.append(X)
            X = self.flow(x0=X, p=mat[:, j])["xf"]
        residual.append(bd.conditions(X, pb))
        F = ca.vertcat(*residual)
        self.residual = ca.Function("shooting_residual", [w, p], [F], ["w", "p"], ["F"])
        self.residual_jacobian = ca.Function("shooting_jacobian", [w, p], [F, ca.jacobian(F, w)], ["w", "p"], ["F", "J"])
        self.states = ca.Function("shooting_states", [w, p], [ca.horzcat(*starts), X], ["w", "p"], ["starts", "end"])

    @staticmethod
    def unknowns(boundary: Boundary, start_states: np.ndarray) -> np.ndarray:
        """w from scaled states at the segment starts, (segments, 14); ``boundary`` carries this
        scene's numbers (a cached problem only shares their structure)."""
        w0 = boundary.unknowns_from(start_states[0])
        return np.concatenate([w0, np.ravel(start_states[1:])])


_PROBLEMS: "OrderedDict[tuple, ShootingProblem]" = OrderedDict()
_MAX_CACHED = 8


def problem_for(structure: Structure, boundary: Boundary) -> tuple[ShootingProblem, float]:
    """The cached problem of a structure and the seconds spent building it now."""
    key = (structure, boundary.key)
    if key in _PROBLEMS:
        _PROBLEMS.move_to_end(key)
        return _PROBLEMS[key], 0.0
    problem = ShootingProblem(structure, boundary)
    _PROBLEMS[key] = problem
    while len(_PROBLEMS) > _MAX_CACHED:
        _PROBLEMS.popitem(last=False)
    return problem, problem.build_seconds


class Sampler:
    """Dense output: the converged trajectory at given s, with the elastic energy."""

    def __init__(self, rtol: float, atol: float):
        self.options = integrator_options(rtol, atol)
        self.options.pop("fsens_err_con")
        self._cache: dict = {}

    def _integrator(self, grid: tuple[float, ...]):
        if grid not in self._cache:
            self._cache[grid] = ca.integrator("interval_samples", "cvodes", interval_dae(quadrature=True), 0.0,
                                              list(grid), self.options)
        return self._cache[grid]

    def interval(self, x0: np.ndarray, material: np.ndarray, taus: np.ndarray):
        """States at tau in (0, 1] (each column) and the energy over the whole interval."""
        grid = tuple(np.round(np.r_[taus, 1.0], 15))
        grid = tuple(sorted(set(grid)))
        out = self._integrator(grid)(x0=x0, p=material)
        xf = np.asarray(out["xf"])
        qf = np.asarray(out["qf"]).ravel()
        index = {g: i for i, g in enumerate(grid)}
        cols = [index[float(np.round(t, 15))] for t in taus]
        return xf[:, cols], float(qf[-1])


@dataclass(frozen=True)
class Intervals:
    """Interval nodes (dimensionless s in [0, 1]) and where each shooting segment starts."""

    nodes: np.ndarray
    segment_starts: tuple[int, ...]

    @cached_property
    def count(self) -> int:
        return len(self.nodes) - 1


def intervals(segments: int, breaks: np.ndarray) -> Intervals:
    """Uniform shooting nodes merged with the material breakpoints (all scaled by L)."""
    shooting = np.linspace(0.0, 1.0, segments + 1)
    nodes = np.unique(np.concatenate([shooting, breaks]))
    # merge nodes closer than rounding so that no interval is degenerate
    keep = np.r_[True, np.diff(nodes) > 1e-12]
    nodes = nodes[keep]
    nodes[-1] = 1.0
    starts = sorted({int(np.argmin(np.abs(nodes - s))) for s in shooting[:-1]})
    return Intervals(nodes=nodes, segment_starts=tuple(starts))
