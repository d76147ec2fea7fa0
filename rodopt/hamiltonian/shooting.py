"""Single and multiple shooting for (7.159), with exact sensitivities of the integrated flow.

The arc [0, L] is cut into intervals at the shooting nodes and at the breakpoints of the
material tables; on each interval the dimensionless flow is one CVODES call over
tau in [0, 1] (s = a + tau h), the material linear in tau. Segment k > 0 starts from an
unknown state y_k (14 numbers): the residual is
    [ T^-1(Phi_{k-1}(T(y_{k-1}))) - y_k for every interior node ;  end conditions(Phi(x_{M-1})) ]
where y = T^-1(x) = (r, q, n, mu) replaces nu by its gauge-free part
mu = nu + 2 (r.n) q/|q|^2 (= 2 sum_i m_i B_i q in the gauge nu.q + 2 r.n = 0, 7.162). In
tension the gauge term -2 (r.n) q of nu grows along the rod (to 5,700 K0/L on a rod pulled by
T L^2/K0 = 2,900), so that a node's q moved with its nu held would swing its moments by that
much: in y the nodes are as well conditioned at s = L as at s = 0 (a segment's scaled
sensitivity 74 where it was 1,800, issue 10 case 5). Its Jacobian is assembled from the intervals' sensitivity matrices, which CVODES
integrates with the flow (forward sensitivities, not finite differences). A problem is built once per structure (boundary layout, intervals,
segments, tolerances) and called with the numbers.
Loads along the rod (rodopt.hamiltonian.loads) come in with each interval's numbers: f linear
inside it, and the jump n(s_p+) = n(s_p-) - P where an interval ends at a point load, so
point loads are interval nodes and, where multiple shooting cuts there, segment boundaries.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..cache import Built
from ..constitutive import Diagonal, Law, sources as law_sources
from . import system
from .boundary import Boundary
from .loads import LOAD, density_sx, jump_of

N_SLOTS = system.SLICES["n"]


def material_size(law: Law) -> int:
    """Numbers per interval before the loads: h, k_a, k_b (the law's P each), u^_a, u^_b."""
    return 1 + 2 * law.size + 6


def per_interval(law: Law) -> int:
    """Numbers per interval: the material, then the loads (f_a, f_b, the jump of n at the end)."""
    return material_size(law) + LOAD


def interval_field(x: ca.SX, tau: ca.SX, p: ca.SX, law: Law) -> tuple[ca.SX, ca.SX]:
    """h f(x) on one interval at tau in [0, 1], the material and the load linear in tau between
    its ends, p = (h, k_a, k_b, u^_a, u^_b, loads); and h W(phi(m)), the elastic energy there."""
    P = law.size
    h, ka, kb, ua, ub = p[0], p[1:1 + P], p[1 + P:1 + 2 * P], p[1 + 2 * P:4 + 2 * P], p[4 + 2 * P:7 + 2 * P]
    k = ka + tau * (kb - ka)
    uhat = ua + tau * (ub - ua)
    f, _ = system.vector_field_sx(x, k, uhat, density_sx(p[material_size(law):], tau), law)
    _, q, _, nu = system.split(x)
    return h * f, h * law.energy_at_moment_sx(system.body_moments_sx(q, nu), k)


def interval_dae(quadrature: bool = False, law: Law = Diagonal()) -> dict:
    """The flow of one interval in tau in [0, 1]; p = (h, k_a, k_b, u^_a, u^_b, loads)."""
    x = ca.SX.sym("x", system.STATE)
    tau = ca.SX.sym("tau")
    p = ca.SX.sym("p", per_interval(law))
    f, energy = interval_field(x, tau, p, law)
    dae = {"x": x, "t": tau, "p": p, "ode": f}
    if quadrature:
        dae["quad"] = energy  # the elastic energy int W ds
    return dae


def variational_dae(law: Law = Diagonal()) -> dict:
    """The flow with its forward sensitivities: (x, S) with S' = (df/dx) S, S(0) = I, so that
    S(1) = dPhi/dx(0) to the integrator's tolerance. Written out symbolically, one CVODES call
    integrates both (CasADi's own derivative of an integrator call costs 20x more here)."""
    dae = interval_dae(law=law)
    x, f = dae["x"], dae["ode"]
    S = ca.SX.sym("S", system.STATE, system.STATE)
    return {"x": ca.vertcat(x, ca.vec(S)), "t": dae["t"], "p": dae["p"],
            "ode": ca.vertcat(f, ca.vec(ca.mtimes(ca.jacobian(f, x), S)))}


IDENTITY = np.eye(system.STATE).ravel(order="F")


def gauge_free(x: np.ndarray) -> np.ndarray:
    """y = T^-1(x): nu -> mu = nu + 2 (r.n) q/|q|^2 (the node coordinates of multiple shooting)."""
    y = np.array(x, float)
    r, q, n = x[..., 0:3], x[..., 3:7], x[..., 7:10]
    y[..., 10:14] += (2 * np.sum(r * n, -1) / np.sum(q * q, -1))[..., None] * q
    return y


def with_gauge(y: np.ndarray) -> np.ndarray:
    """x = T(y): mu -> nu = mu - 2 (r.n) q/|q|^2."""
    x = np.array(y, float)
    r, q, n = y[..., 0:3], y[..., 3:7], y[..., 7:10]
    x[..., 10:14] -= (2 * np.sum(r * n, -1) / np.sum(q * q, -1))[..., None] * q
    return x


def _gauge_jacobian(z: np.ndarray, sign: float) -> np.ndarray:
    """d/dz of z -> z with its last four entries changed by sign 2 (r.n) q/|q|^2."""
    r, q, n = z[0:3], z[3:7], z[7:10]
    qq = float(q @ q)
    rn = float(r @ n)
    J = np.eye(system.STATE)
    J[10:14, 0:3] = sign * 2 * np.outer(q, n) / qq
    J[10:14, 7:10] = sign * 2 * np.outer(q, r) / qq
    J[10:14, 3:7] = sign * 2 * rn * (np.eye(4) / qq - 2 * np.outer(q, q) / qq**2)
    return J


def integrator_options(rtol: float, atol: float) -> dict:
    """The CVODES options of the shooting's integrator at these tolerances (Adams, functional
    iteration)."""
    # Adams: the flow is not stiff, and at tight tolerances it takes fewer steps than BDF.
    return {
        "reltol": rtol,
        "abstol": atol,
        "max_num_steps": 200000,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
        "print_stats": False,
    }


@dataclass(frozen=True)
class Structure:
    """What fixes a compiled shooting problem of (7.159): the boundary's key, the intervals and where
    each segment starts, the integrator (cvodes or rk8), its tolerances or steps, and the form of
    the constitutive law."""
    boundary: tuple
    intervals: int
    segment_starts: tuple[int, ...]  # interval index where each segment begins (0 first)
    rtol: float
    atol: float
    integrator: str = "cvodes"  # or "rk8" (rodopt.hamiltonian.rk)
    steps: int = 0  # rk8: uniform steps per interval
    compiled: bool = False  # rk8: generated C (rodopt.codegen)
    law: Law = Diagonal()  # the form of the constitutive law, in its scaled form

    @property
    def segments(self) -> int:
        """The number of shooting segments (1 for single shooting)."""
        return len(self.segment_starts)


class ShootingProblem:
    """The residual and its Jacobian for one structure, as numbers from CasADi Functions.

    The flow of an interval and its 14 x 14 sensitivity matrix come from one CVODES call on
    the flow and its variational equations (forward sensitivities); the block-bidiagonal multiple-shooting Jacobian is assembled from
    them, d x(0)/d w0 and d(end conditions)/d x(L), so the cost is one forward-sensitivity
    integration of the arc, whatever the number of segments."""

    def __init__(self, structure: Structure, boundary: Boundary):
        t0 = time.perf_counter()
        self.structure = structure
        self.boundary = boundary
        if structure.integrator == "rk8":
            from . import rk

            if structure.compiled:
                self.flow, self.sensitivity = rk.compiled(structure.steps, structure.law)
            else:
                self.flow, self.sensitivity = rk.flow(structure.steps, structure.law), rk.sensitivity(structure.steps, structure.law)
        else:
            self.flow = ca.integrator("interval_flow", "cvodes", interval_dae(law=structure.law), 0.0, 1.0,
                                      integrator_options(structure.rtol, structure.atol))
            self.sensitivity = ca.integrator("interval_sensitivity", "cvodes", variational_dae(structure.law), 0.0, 1.0,
                                             integrator_options(structure.rtol, structure.atol))
        w0 = ca.MX.sym("w0", boundary.n_unknowns)
        pb = ca.MX.sym("pb", Boundary.param_size())
        x0 = boundary.initial_state(w0, pb)
        self.start = ca.Function("shooting_start", [w0, pb], [x0, ca.jacobian(x0, w0)])
        xL = ca.MX.sym("xL", system.STATE)
        C = boundary.conditions(xL, pb)
        self.end = ca.Function("shooting_end", [xL, pb], [C, ca.jacobian(C, xL)])
        self.single = self._single_shooting(w0, pb) if structure.integrator == "rk8" and structure.segments == 1 else None
        self.build_seconds = time.perf_counter() - t0

    def _single_shooting(self, w0, pb):
        """Single shooting with rk8 as one Function of (w0, p): start, every interval's flow
        and the end conditions composed, the Jacobian by forward AD in the few unknowns
        (not the 14 x 14 sensitivity). Generated C with ``structure.compiled``."""
        from . import rk

        st = self.structure
        flow = rk.flow(st.steps, st.law)  # the CasADi graph (a compiled flow has no derivatives)
        size, loads = per_interval(st.law), material_size(st.law)
        mat = ca.MX.sym("mat", st.intervals * size)
        x = self.boundary.initial_state(w0, pb)
        for j in range(st.intervals):
            pj = mat[j * size:(j + 1) * size]
            x = flow(x, pj)
            x = x + ca.vertcat(ca.MX.zeros(N_SLOTS.start), jump_of(pj[loads:]), ca.MX.zeros(system.STATE - N_SLOTS.stop))
        C = self.boundary.conditions(x, pb)
        p = ca.vertcat(pb, mat)
        residual = ca.Function("single_residual", [w0, p], [C])
        jacobian = ca.Function("single_jacobian", [w0, p], [C, ca.jacobian(C, w0)])
        if not st.compiled:
            return residual, jacobian
        from pathlib import Path

        from .. import codegen

        here = Path(__file__).parent
        sources = [here / n for n in ("shooting.py", "rk.py", "system.py", "boundary.py", "loads.py")] + law_sources()
        try:
            fns = codegen.cached("single", repr((st, self.boundary.key)), sources, lambda: [residual, jacobian],
                                 what=f"the single-shooting residual and Jacobian (rk8, {st.intervals} intervals)")
            return fns["single_residual"], fns["single_jacobian"]
        except (OSError, codegen.CompileError):
            return residual, jacobian

    def _split(self, w, p):
        d0 = self.boundary.n_unknowns
        pb = p[: Boundary.param_size()]
        mat = np.reshape(p[Boundary.param_size():], (self.structure.intervals, per_interval(self.structure.law)))
        nodes = np.reshape(w[d0:], (-1, system.STATE))
        return w[:d0], nodes, pb, mat

    def _sweep(self, w, p, jacobians: bool):
        """Integrate every interval; returns interval start states, the residual pieces and,
        with jacobians, the chained sensitivities of each segment."""
        w0, nodes, pb, mat = self._split(np.asarray(w, float), np.asarray(p, float))
        out = self.start(w0, pb)
        X = np.asarray(out[0]).ravel()
        dX0 = np.asarray(out[1]).reshape(system.STATE, -1)
        starts, gaps, chains = [], [], []
        segment, S = 0, np.eye(system.STATE)
        for j in range(self.structure.intervals):
            if j > 0 and j in self.structure.segment_starts:
                y = nodes[segment]
                gaps.append(gauge_free(X) - y)
                chains.append(_gauge_jacobian(X, 1.0) @ S)  # d y(s_k^-) / d (previous unknowns)
                X = with_gauge(y)
                S = _gauge_jacobian(y, -1.0) if jacobians else np.eye(system.STATE)
                segment += 1
            starts.append(X)
            if jacobians:
                xf = np.asarray(self.sensitivity(x0=np.r_[X, IDENTITY], p=mat[j])["xf"]).ravel()
                X, S = xf[: system.STATE], xf[system.STATE:].reshape(system.STATE, system.STATE, order="F") @ S
            else:
                X = np.asarray(self.flow(x0=X, p=mat[j])["xf"]).ravel()
            X[N_SLOTS] += jump_of(mat[j, material_size(self.structure.law):])  # n(s_p+) = n(s_p-) - P (its sensitivity is I)
            if not np.all(np.isfinite(X)):
                raise RuntimeError("the integrated flow is not finite")
        chains.append(S)
        C, dC = self.end(X, pb)
        return np.array(starts), X, gaps, chains, np.asarray(C).ravel(), np.asarray(dC).reshape(-1, system.STATE), dX0

    def residual(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """F(w): the continuity gaps at the interior segment starts, then the end conditions."""
        if self.single is not None:
            F = np.asarray(self.single[0](w, p)).ravel()
            if not np.all(np.isfinite(F)):
                raise RuntimeError("the integrated flow is not finite")
            return F
        _, _, gaps, _, C, _, _ = self._sweep(w, p, False)
        return np.concatenate(gaps + [C])

    def residual_jacobian(self, w: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray | sp.spmatrix]:
        """(F, J) with rows: continuity gaps of the interior nodes, then end conditions; J
        sparse, or dense for the few unknowns of single shooting with rk8."""
        if self.single is not None:
            F, J = self.single[1](w, p)
            F = np.asarray(F).ravel()
            if not np.all(np.isfinite(F)):
                raise RuntimeError("the integrated flow is not finite")
            return F, np.asarray(J)
        _, _, gaps, chains, C, dC, dX0 = self._sweep(w, p, True)
        M, n, d0 = self.structure.segments, system.STATE, self.boundary.n_unknowns
        blocks = [[None] * M for _ in range(M)]
        first = chains[0] @ dX0  # d x(s_1^-) / d w0
        for k in range(M - 1):  # gap k: Phi_k(x_k) - x_{k+1}
            blocks[k][k] = sp.csr_matrix(first if k == 0 else chains[k])
            blocks[k][k + 1] = -sp.identity(n, format="csr")
        blocks[M - 1][M - 1] = sp.csr_matrix(dC @ (first if M == 1 else chains[M - 1]))
        # columns: w0 (d0) then the interior node states
        widths = [d0] + [n] * (M - 1)
        heights = [n] * (M - 1) + [len(C)]
        for k in range(M):
            for c in range(M):
                if blocks[k][c] is None and (k == c or k + 1 == c):
                    blocks[k][c] = sp.csr_matrix((heights[k], widths[c]))
        J = sp.bmat(blocks, format="csc")
        return np.concatenate(gaps + [C]), J

    def states(self, w: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state at the start of every interval (columns) and the state at s = L, integrated from w."""
        starts, X, *_ = self._sweep(w, p, False)
        return starts.T, X

    @staticmethod
    def unknowns(boundary: Boundary, start_states: np.ndarray) -> np.ndarray:
        """w from scaled states at the segment starts, (segments, 14); ``boundary`` carries this
        scene's numbers (a cached problem only shares their structure)."""
        w0 = boundary.unknowns_from(start_states[0])
        return np.concatenate([w0, np.ravel(gauge_free(np.asarray(start_states[1:], float)))])


_PROBLEMS: "Built[ShootingProblem]" = Built(8)


def problem_for(structure: Structure, boundary: Boundary) -> tuple[ShootingProblem, float]:
    """The cached problem of a structure and the seconds spent building it now."""
    problem, built = _PROBLEMS.get((structure, boundary.key), lambda: ShootingProblem(structure, boundary))
    return problem, problem.build_seconds if built else 0.0


class Sampler:
    """Dense output: the converged trajectory at given s, with the elastic energy."""

    def __init__(self, rtol: float, atol: float, law: Law = Diagonal()):
        self.options = integrator_options(rtol, atol)
        self.law = law
        self._cache: dict = {}

    def _integrator(self, grid: tuple[float, ...]):
        if grid not in self._cache:
            self._cache[grid] = ca.integrator("interval_samples", "cvodes", interval_dae(True, self.law), 0.0,
                                              list(grid), self.options)
        return self._cache[grid]

    def interval(self, x0: np.ndarray, material: np.ndarray, taus: np.ndarray) -> tuple[np.ndarray, float]:
        """States at tau in (0, 1] (each column) and the energy over the whole interval."""
        # one rounding of the whole array (not one np.round per sample: 0.4 s at 10^5 elements)
        rounded = np.round(np.r_[np.asarray(taus, float), 1.0], 15)
        unique, cols = np.unique(rounded, return_inverse=True)
        F = self._integrator(tuple(unique.tolist()))
        # evaluated into numpy arrays (CasADi's buffer interface): converting the DM of 14 x 10^5
        # samples to numpy cost more than the integration (~50 ns a number through SWIG)
        x0 = np.ascontiguousarray(np.asarray(x0, float).ravel())
        material = np.ascontiguousarray(np.asarray(material, float).ravel())
        xf = np.empty((len(unique), F.size1_out("xf")))  # column-major (14, samples): row-major (samples, 14)
        qf = np.empty((len(unique), F.size1_out("qf")))
        if x0.size != F.numel_in("x0") or material.size != F.numel_in("p"):  # as a call's dimension check
            raise RuntimeError(f"interval: {x0.size} states and {material.size} parameters for an integrator of "
                               f"{F.numel_in('x0')} and {F.numel_in('p')}")
        buffer, evaluate = F.buffer()
        buffer.set_arg(F.index_in("x0"), memoryview(x0))
        buffer.set_arg(F.index_in("p"), memoryview(material))
        buffer.set_res(F.index_out("xf"), memoryview(xf))
        buffer.set_res(F.index_out("qf"), memoryview(qf))
        evaluate()  # raises RuntimeError where CVODES fails, as a call does
        return xf[cols.ravel()[:-1]].T, float(qf[-1, -1])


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
