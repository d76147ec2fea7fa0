"""The first-order conditions of the discrete energy as equations, and Newton on them: the
polish of every default solve, ``solver.method: newton``, the continuation corrector and the
sensitivities' implicit function theorem all use this one system.

Ipopt minimises; continuation has to follow saddles and pass folds, where a minimiser's
safeguards (inertia correction, THEORY.md pitfalls) get in the way. The equations are
    F(x, lam; p) = [grad f(x; p) + J(x; p)^T lam ; g(x; p)] = 0
(CasADi's sign, L = f + lam.g) with the exact Jacobian [[Hess L, J^T], [J, 0]] already built
for Ipopt (rodopt.variational.nlp) and dF/dp along a direction by forward AD. Symmetries
that the NLP does not gauge (the counter-spin about a common clamp axis of an isotropic rod,
rodopt.variational.symmetry) would make that Jacobian singular: each adds a border
column xi and the row xi.dx = 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..geometry import quaternion as quat
from ..geometry.tangent import tangent_basis
from .banded import BandedSingular, bordered_solve
from .numeric import NumericProblem, max_abs
from .sparsity import patterns, triplet_pattern
from .symmetry import clamp_axis, counter_spin_theta

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from ..scene.schema import Scene
    from .nlp import Problem
    from .solve import VariationalResult


log = logging.getLogger("rodopt.variational")


class KKTSystem:
    """F and its derivatives for one Problem (built once, cached with the problem)."""

    def __init__(self, problem):
        self.problem = problem
        lay = problem.layout
        self.n_x, self.n_g = lay.n_x, lay.n_g
        # a NumericProblem's derivatives come in numpy (no graph); dF/dp from its CasADi problem on first use
        self.numeric = problem if isinstance(problem, NumericProblem) else None
        self._Fp = None
        if self.numeric is None:
            self._build(problem)

    def _build(self, problem) -> None:
        lay = problem.layout
        x, p = problem.x, problem.p
        lam = ca.MX.sym("lam", lay.n_g)
        dp = ca.MX.sym("dp", problem.params.size)
        _, grad = problem.derivatives["grad_f"](x, p)
        g, J = problem.derivatives["jac_g"](x, p)
        F = ca.vertcat(grad + ca.mtimes(J.T, lam), g)
        self._F = ca.Function("kkt_residual", [x, lam, p], [F, grad])
        self._Fp = ca.Function("kkt_residual_dp", [x, lam, p, dp], [ca.jtimes(F, p, dp)])

    @classmethod
    def of(cls, problem: Problem) -> "KKTSystem":
        """The KKT system of a problem, built once and kept on it: it lives and goes with the
        problem in the one cache of built problems (rodopt.variational.solve.problem_for)."""
        kkt = getattr(problem, "_kkt_system", None)
        if kkt is None:
            kkt = problem._kkt_system = cls(problem)
        return kkt

    def residual(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, float]:
        """F and the size of grad f (the scale that the tolerance is relative to)."""
        if self.numeric is not None:
            return self.numeric.residual(x, lam, p)
        F, grad = self._F(x, lam, p)
        return np.asarray(F).ravel(), float(np.max(np.abs(np.asarray(grad)))) if self.n_x else 0.0

    def residual_dp(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray, dp: np.ndarray) -> np.ndarray:
        """dF/dp along the direction ``dp`` of the NLP parameters (a forward derivative)."""
        if self._Fp is None:
            self._Fp = KKTSystem.of(self.numeric.full)._Fp
        return np.asarray(self._Fp(x, lam, p, dp)).ravel()

    def triplets(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, values) of the symmetric matrix [[Hess L, J^T], [J, 0]]."""
        if self.numeric is not None:
            pt = self.numeric.point(x, p)
            hr, hc, hv = self.numeric.hessian_triplets(*self.numeric.hessian_blocks(pt, lam))
            jr, jc, jv = self.numeric.jacobian_triplets(pt)
            return _symmetric(hr, hc, hv, jr + self.n_x, jc, jv)
        cache = patterns(self.problem)
        H = self.problem.derivatives["hess_lag"](x, p, 1.0, lam)
        hr, hc = triplet_pattern(H, cache, "hess")
        hv = np.asarray(H.nonzeros(), float)
        _, J = self.problem.derivatives["jac_g"](x, p)
        jr, jc = triplet_pattern(J, cache, "jac")
        jv = np.asarray(J.nonzeros(), float)
        return _symmetric(hr, hc, hv, jr + self.n_x, jc, jv)

    def step(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray, F: np.ndarray, G: np.ndarray,
             gauges: Sequence[dict] = (), atol: float = 0.0) -> np.ndarray:
        """The Newton step d (n_x + n_g) of [[Hess L, J^T], [J, 0]] d = -F, each column xi of G
        (n_x x k, the free symmetries) adding the row xi.dx = 0. A NumericProblem's system is
        solved banded and bordered (rodopt.variational.banded), its symmetry rows taken at the
        node where xi is largest, its iterative refinement stopping once the residual of that
        bordered system (F + J d in F's rows, the symmetry rows' own; the local rows regularised
        into the band, banded.bordered_solve) is at most ``atol``; where that fails the whole
        matrix is factorised. RuntimeError where the matrix is singular."""
        if self.numeric is not None:
            try:
                return self._banded_step(x, lam, p, F, G, gauges, atol)
            except BandedSingular as e:
                log.info("banded Newton step: %s; factorising the whole KKT matrix", e)
        n = self.n_x + self.n_g
        cols = [pad(G[:, j], n) for j in range(G.shape[1])]
        M = augmented(self.triplets(x, lam, p), n, cols, cols)
        rhs = np.concatenate([-F, np.zeros(len(cols))])
        return splu(M).solve(rhs)[:n]

    def _banded_step(self, x, lam, p, F, G, gauges, atol: float = 0.0) -> np.ndarray:
        lay = self.problem.layout
        pt = self.numeric.point(x, p)
        D, U = self.numeric.hessian_blocks(pt, lam)
        rows = lay.row_slices()
        nf, nt = len(lay.free_nodes), lay.tangent_rows
        q = self.numeric._free(pt["q"])  # the free nodes are contiguous: a view
        # border columns: the chord and position gauge rows (dense); the frame gauges and the step's
        # gauges of free symmetries (one node's: regularised into the band); the orbit a position
        # gauge removes (B is singular along it: deflated at one node)
        local_cols = []  # (node, 4-vector, rhs)
        for i, k in enumerate(lay.frame_gauges):
            local_cols.append((self.numeric.free_index(k), pt["frame_gauge"][:, i],
                               -F[self.n_x + rows["frame_gauge"].start + i]))
        for j in range(G.shape[1]):  # at the node the symmetry moves most
            xi = G[:, j].reshape(nf, 4)
            node = int(np.argmax(np.sum(xi * xi, 1)))
            local_cols.append((node, xi[node] / np.linalg.norm(xi[node]), 0.0))
        deflating = self._position_gauged(q, gauges)
        k = nt + len(local_cols) + len(deflating)
        E = np.zeros((5 * nf, k), order="F")
        s = np.zeros(k)
        for j in range(nt):
            E[:, j].reshape(nf, 5)[:, :4] = pt["Jt"][j]
            s[j] = -F[self.n_x + j]
        local, deflate = [], []
        for j, (node, v, rhs) in enumerate(local_cols, start=nt):
            E[5 * node:5 * node + 4, j] = v
            s[j] = rhs
            local.append((j, node))
        for j, (node, v) in enumerate(deflating, start=nt + len(local_cols)):
            E[5 * node:5 * node + 4, j] = v
            deflate.append((j, node))
        r = np.empty((nf, 5))
        r[:, :4] = -F[:self.n_x].reshape(nf, 4)
        r[:, 4] = -F[self.n_x + rows["norm"].start:self.n_x + rows["norm"].stop]
        z, t = bordered_solve(D, U, 2 * q, E, r.ravel(), s, local=local, deflate=deflate, compiled=self.numeric.compiled,
                              overwrite_D=True, atol=atol)  # D is this step's
        Z = z.reshape(nf, 5)
        d = np.empty(self.n_x + self.n_g)
        d[:self.n_x] = Z[:, :4].ravel()
        d[self.n_x:self.n_x + nt] = t[:nt]
        d[self.n_x + rows["norm"].start:self.n_x + rows["norm"].stop] = Z[:, 4]
        d[self.n_x + rows["frame_gauge"].start:self.n_x + rows["frame_gauge"].stop] = t[nt:nt + len(lay.frame_gauges)]
        return d

    def matrix(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray) -> sp.csc_matrix:
        """The symmetric matrix [[Hess L, J^T], [J, 0]] as a sparse CSC matrix."""
        n = self.n_x + self.n_g
        r, c, v = self.triplets(x, lam, p)
        return sp.csc_matrix((v, (r, c)), shape=(n, n))

    @staticmethod
    def _position_gauged(q: np.ndarray, gauges: Sequence[dict]) -> list[tuple[int, np.ndarray]]:
        """(node, direction) of each symmetry a position gauge row removes (a rigid rotation or
        the counter-spin about the gauge's axis), at the node its orbit moves most:
        dq_k = 1/2 sum_i theta_ki B_i q_k, |dq_k| = |theta_k| / 2."""
        out = []
        qn = q / np.linalg.norm(q, axis=1, keepdims=True)
        for g in gauges:
            if g.get("kind") != "position":
                continue
            a = np.asarray(g["axis"], float)
            if g.get("symmetry") == "counter-spin":
                # |theta_k|^2 = |a|^2 - 2 a.d3_k + 1: largest where d3 is farthest from a (no theta at every node)
                node = int(np.argmin(quat.d3(qn) @ a))
                theta = counter_spin_theta(qn[node:node + 1], a)[0]
            else:
                thetas = quat.fixed_to_body(qn, np.broadcast_to(a, (len(qn), 3)))
                node = int(np.argmax(np.sum(thetas * thetas, 1)))
                theta = thetas[node]
            v = np.einsum("ijl,l,i->j", quat.B, qn[node], theta)
            out.append((node, v / np.linalg.norm(v)))
        return out

    def generators(self, x: np.ndarray, p: np.ndarray, gauges: Sequence[dict] = ()) -> np.ndarray:
        """Columns (n_x x k): directions of the symmetries the NLP leaves ungauged at x: the
        counter-spin about a common clamp axis, and a rigid rotation that the solve took for
        the spin because its start was straight (it is not once the rod bends)."""
        thetas = []
        a = clamp_axis(self.problem, p)
        spun = [g for g in gauges if g.get("symmetry") == "rigid rotation" and str(g.get("kind", "")).startswith("same as spin")]
        if a is None and not spun:
            return np.zeros((self.n_x, 0))  # nothing ungauged (no frames to normalise at 10^5 nodes)
        q = x.reshape(-1, 4)
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        if a is not None:
            thetas.append(counter_spin_theta(q, a))
        for g in spun:
            axis = np.asarray(g["axis"], float)
            # the part of the rotation that is not the gauged spin (theta = R^T a - (a.d3) e3)
            body = quat.fixed_to_body(q, np.broadcast_to(axis, (len(q), 3)))
            body[:, 2] -= np.mean(body[:, 2])
            thetas.append(body)
        cols = []
        for theta in thetas:
            if np.max(np.linalg.norm(theta, axis=1)) < 1e-6:
                continue  # straight on the axis: no orbit
            xi = tangent_basis(q) @ theta.ravel()
            cols.append(xi / np.linalg.norm(xi))
        return np.column_stack(cols) if cols else np.zeros((self.n_x, 0))


def _symmetric(hr, hc, hv, jr, jc, jv):
    """The triplets of [[H, J^T], [J, 0]] from H's upper triangle and J's (rows already offset)."""
    off = hr != hc
    return (np.concatenate([hr, hc[off], jr, jc]), np.concatenate([hc, hr[off], jc, jr]),
            np.concatenate([hv, hv[off], jv, jv]))


def augmented(triplets: tuple[np.ndarray, np.ndarray, np.ndarray], n: int, columns: Sequence[np.ndarray] = (), rows: Sequence[np.ndarray] = (), corner: np.ndarray | None = None) -> sp.csc_matrix:
    """[[K, columns], [rows, corner]] from K's triplets (n x n) and dense border vectors of
    length n (or longer: the entries past n fall into the corner block), in one assembly."""
    r, c, v = (list(a) for a in ([t] for t in triplets))
    k = max(len(columns), len(rows))
    for j, col in enumerate(columns):
        nz = np.flatnonzero(col)
        r.append(nz)
        c.append(np.full(len(nz), n + j))
        v.append(col[nz])
    for i, row in enumerate(rows):
        nz = np.flatnonzero(row)
        r.append(np.full(len(nz), n + i))
        c.append(nz)
        v.append(row[nz])
    if corner is not None:
        corner = np.atleast_2d(np.asarray(corner, float))
        ci, cj = np.nonzero(corner)
        r.append(n + ci)
        c.append(n + cj)
        v.append(corner[ci, cj])
    m = n + k
    return sp.csc_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(m, m))


def pad(v: np.ndarray, n: int) -> np.ndarray:
    """``v`` followed by zeros up to length ``n``."""
    out = np.zeros(n)
    out[: len(v)] = v
    return out


@dataclass
class NewtonResult:
    """Newton's outcome on the first-order conditions: the primal and dual point reached,
    whether |F|_inf met the tolerance, the iterations, the final residual and a message."""
    x: np.ndarray
    lam: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str
    optimality: float | None = None  # residual / max(1, max |grad f|) at x, lam (``optimality``), where Newton evaluated it


def solver_tol(scene: Scene) -> float:
    """The scene's solver.tol, or the default the Ipopt solve uses for its mesh."""
    from .solve import default_tol

    return scene.solver.tol if scene.solver.tol is not None else default_tol(scene.discretisation.elements)


def tolerance(tol: float, grad_scale: float) -> float:
    """Absolute tolerance on |F|_inf: the solver tolerance relative to the size of grad f."""
    return tol * max(1.0, grad_scale)


LINEAR_FRACTION = 1e-3  # the Newton step's linear residual, as a fraction of the tolerance on |F|_inf


def newton(kkt: KKTSystem, x: np.ndarray, lam: np.ndarray, p: np.ndarray, *, tol: float, max_iter: int = 25,
           gauges: Sequence[dict] = (), progress: bool = False,
           start: tuple[np.ndarray, float] | None = None) -> NewtonResult:
    """Newton on F(x, lam; p) = 0 at fixed p (converges to saddles as to minima); ``progress``:
    log each iteration once the solve has run for a second; ``start``: ``kkt.residual`` at the
    given (x, lam), where the caller has it already."""
    import time

    t0 = time.perf_counter()
    x, lam = np.array(x, float), np.array(lam, float)
    n = kkt.n_x + kkt.n_g
    G = kkt.generators(x, p, gauges)
    first = None
    for it in range(max_iter + 1):
        F, gscale = start if it == 0 and start is not None else kkt.residual(x, lam, p)
        res = max_abs(F)
        if not np.isfinite(res):
            return NewtonResult(x, lam, False, it, res, "the residual is not finite")
        first = res if first is None else first
        if progress and time.perf_counter() - t0 > 1.0:
            log.info("  Newton iteration %d: first-order residual %.2e (%.1f s)", it, res, time.perf_counter() - t0)
        if res <= tolerance(tol, gscale):
            return NewtonResult(x, lam, True, it, res, "converged", res / max(1.0, gscale) if F.size else 0.0)
        if it == max_iter:
            break
        if res > 1e6 * max(first, 1e-300):
            return NewtonResult(x, lam, False, it, res, "Newton diverged")
        try:
            # the linear residual F + J d need not be below a thousandth of the tolerance on F: the
            # residual at the new point (measured, not assumed, above) decides convergence
            d = kkt.step(x, lam, p, F, G, gauges, atol=LINEAR_FRACTION * tolerance(tol, gscale))
        except RuntimeError:
            return NewtonResult(x, lam, False, it, res, "singular Jacobian of the first-order conditions")
        x += d[: kkt.n_x]
        lam += d[kkt.n_x:n]
    return NewtonResult(x, lam, False, max_iter, res, f"no convergence in {max_iter} Newton iterations")


def solve_by_newton(scene: Scene, *, progress: bool = False, max_iter: int = 50,
                    guess: np.ndarray | None = None) -> VariationalResult:
    """Newton on the first-order conditions from the scene's initial guess (solver.method:
    newton), or from ``guess`` (node frames): it converges to the critical point nearest the
    guess, saddles included (an S-shaped start gives the S-shaped, unstable, equilibrium),
    with no globalisation. The guess, layout and gauges are those of an Ipopt solve stopped
    before its first step."""
    from .solve import note_distance_from_guess, result_at, setup_of, solve_variational

    start = solve_variational(scene, progress=progress, guess=guess, ipopt_overrides={"max_iter": 0})
    if start.x is None or start.p is None or not np.all(np.isfinite(start.x)):
        return start
    setup = setup_of(scene, start)
    nr = newton(KKTSystem.of(setup.problem), start.x, np.zeros(start.layout.n_g), start.p, tol=solver_tol(scene),
                max_iter=max_iter, gauges=start.gauges)
    status = NEWTON_CONVERGED if nr.converged else "Newton_Failed"
    message = ("converged by Newton on the first-order conditions from the initial guess" if nr.converged else
               f"not converged: Newton on the first-order conditions from the initial guess: {nr.message}")
    res = result_at(scene, setup, nr.x, nr.lam, status=status, converged=nr.converged, iterations=nr.iterations,
                    seconds=start.total_seconds, message=message)
    _carry(start, res)
    if res.converged:
        note_distance_from_guess(res, setup.sup, setup.mesh)
    return res


NEWTON_CONVERGED = "Newton_Converged"
# Ipopt's statuses at a point that may already be a solution: it met its acceptable level,
# or its steps became too small to change x (rounding, at the solution, in the scaled units)
NEAR_SOLUTION = ("Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")


def _carry(before, after) -> None:
    """What a result knew about its start, carried over to a result computed from it."""
    after.guess = before.guess
    after.notes = list(before.notes)
    after.warnings = list(before.warnings)
    after.q_guess = before.q_guess


def optimality(kkt: KKTSystem, x: np.ndarray, lam: np.ndarray, p: np.ndarray) -> float:
    """The first-order residual |F|_inf relative to max(1, |grad f|_inf), in the scaled
    units of the NLP: the measure ``solver.tol`` is compared with (see :func:`rodopt.variational.kkt.tolerance`)."""
    F, gscale = kkt.residual(x, lam, p)
    return float(np.max(np.abs(F)) / max(1.0, gscale)) if F.size else 0.0


def acceptance(scene: Scene, elements: int) -> tuple[float, float, float, Callable[[float], str]]:
    """(tol, floor, limit, met) of a first-order residual on a mesh of ``elements``: the
    solver.tol asked for (or the default), the rounding floor of the mesh, the level a residual
    is accepted at (a tol the user asked for is kept; the default one yields to the floor) and
    ``met(r)``, the phrase saying what a residual r met (polish, rodopt.variational.sequenced)."""
    from ..scene.scales import stiffness_values
    from .solve import rounding_floor

    tol = solver_tol(scene)
    K = stiffness_values(scene.rod)
    floor = rounding_floor(elements, float(K.max() / K.min()))
    limit = tol if scene.solver.tol is not None else max(tol, floor)

    def met(r: float) -> str:
        if r <= tol:
            return f"met to {r:.2e} (solver.tol = {tol:g})"
        return (f"met to {r:.2e}, at the rounding floor of {elements} elements with K_max/K_min = "
                f"{K.max() / K.min():.3g} (1e-14 N K_max/K_min = {floor:.2e}), above the default solver.tol {tol:g}")

    return tol, floor, limit, met


def polish(scene: Scene, result: VariationalResult) -> VariationalResult:
    """Finish a solve Ipopt ended at one of NEAR_SOLUTION. The first-order residual reached is
    measured against the solver.tol asked for (``result.optimality``): where it meets it, the
    point is the answer (converged, with a note saying what Ipopt reported); otherwise Newton
    on the first-order conditions goes on from it (at a saddle Ipopt's inertia correction
    regularises every step and its convergence stalls, THEORY.md pitfalls, while Newton
    converges quadratically). Returns a converged result (Ipopt's status kept), or the input
    with its message saying what was reached against what was asked."""
    from .solve import note_distance_from_guess, result_at, setup_of

    if result.x is None or result.p is None or not np.all(np.isfinite(result.x)):
        return result
    setup = setup_of(scene, result)
    kkt = KKTSystem.of(setup.problem)
    tol, floor, limit, accepted = acceptance(scene, result.elements)
    reached = optimality(kkt, result.x, result.lam_g, result.p)
    info = {"solver_status": result.status, "reached": reached, "requested": tol, "rounding_floor": floor,
            "measure": "max |grad L, g| / max(1, max |grad f|), in the scene's scales"}

    if reached <= limit:
        x, lam, how, final = result.x, result.lam_g, "met", reached
        message = f"converged: Ipopt ended at {result.status}, with the first-order conditions {accepted(reached)}"
    else:
        nr = newton(kkt, result.x, result.lam_g, result.p, tol=tol, gauges=result.gauges)
        if nr.optimality is not None:  # converged: Newton measured it at (nr.x, nr.lam)
            after = nr.optimality
        else:
            after = optimality(kkt, nr.x, nr.lam, result.p) if np.all(np.isfinite(nr.x)) else np.inf
        if not nr.converged and not after <= limit:
            result.optimality = {**info, "newton": nr.message}
            result.message += (f"; the first-order conditions are met to {reached:.2e}, solver.tol asks {tol:g}"
                               + (f" (the rounding floor is {floor:.2e})" if floor > tol else "")
                               + f", and Newton from there: {nr.message}")
            return result
        x, lam, how, final = nr.x, nr.lam, f"reached by {nr.iterations} Newton iterations", after
        info["newton_iterations"] = nr.iterations
        message = (f"converged: Ipopt stopped at {result.status} ({reached:.2e} against solver.tol = {tol:g}), then "
                   f"{nr.iterations} Newton iterations on the first-order conditions: {accepted(after)}"
                   + (" (a saddle, typically)" if nr.converged else ""))
    polished = result_at(scene, setup, x, lam, status=result.status, converged=True, iterations=result.iterations,
                         seconds=result.solve_seconds, message=message)
    _carry(result, polished)
    polished.build_seconds = result.build_seconds
    polished.total_seconds = result.total_seconds
    polished.optimality = {**info, "final": final}  # measured at (x, lam) above
    polished.notes.append(f"Ipopt ended at {result.status}; first-order residual {polished.optimality['final']:.2e} ({how})")
    if polished.converged:
        note_distance_from_guess(polished, setup.sup, setup.mesh)
    return polished
