"""Damped Newton on a square system, with its outcome kept as data."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

log = logging.getLogger("rodopt.hamiltonian")

CONVERGED = "converged"
MAX_ITERATIONS = "max_iterations"
LINE_SEARCH_FAILED = "line_search_failed"
SINGULAR = "singular_jacobian"
INTEGRATION_FAILED = "integration_failed"

MIN_STEP = 2.0**-10


@dataclass
class NewtonOutcome:
    w: np.ndarray
    residual: float  # max norm of F at w
    iterations: int
    status: str
    history: list[float] = field(default_factory=list)
    condition: float = float("nan")  # 2-norm condition number of the last Jacobian
    detail: str = ""

    @property
    def converged(self) -> bool:
        return self.status == CONVERGED


def _norm(F: np.ndarray) -> float:
    return float(np.max(np.abs(F))) if F.size else 0.0


def _solve(J, F) -> np.ndarray:
    """J^-1 F by sparse LU: the multiple-shooting matrix is block bidiagonal, and dense
    LAPACK on a machine shared by many threads is slower than SuperLU on the blocks."""
    if F.size == 0:
        return np.zeros(0)
    with np.errstate(all="ignore"):
        lu = spla.splu(sp.csc_matrix(J))
        return lu.solve(F)


def condition(J) -> float:
    """The 1-norm condition number of J (exact for small systems, estimated for large)."""
    J = sp.csc_matrix(J)
    if J.shape[0] == 0:
        return 1.0
    try:
        if J.shape[0] <= 40:
            return float(np.linalg.cond(J.toarray(), 1))
        lu = spla.splu(J)
        inv = spla.LinearOperator(J.shape, matvec=lu.solve, rmatvec=lambda x: lu.solve(x, trans="T"), dtype=float)
        return float(spla.onenormest(J) * spla.onenormest(inv))
    except RuntimeError:  # SuperLU: exactly singular
        return float("inf")


def _polish(fun, w, F, J, res, cond):
    """One more full step once converged: quadratic convergence takes the residual from tol
    to the integrator's noise for the price of one solve; kept only if it helps."""
    try:
        trial = w - _solve(J, F)
        rt = _norm(fun(trial))
    except RuntimeError:
        return w, res, cond
    return (trial, rt, cond) if np.isfinite(rt) and rt < res else (w, res, cond)


def newton(
    fun: Callable[[np.ndarray], np.ndarray],
    fun_jac: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    w0: np.ndarray,
    *,
    tol: float,
    max_iterations: int,
) -> NewtonOutcome:
    """Newton with backtracking on max|F|. ``fun`` may raise RuntimeError (a failed
    integration): a trial point that fails counts as a worse one."""
    w = np.array(w0, float)
    try:
        F, J = fun_jac(w)
    except RuntimeError as e:
        return NewtonOutcome(w, float("inf"), 0, INTEGRATION_FAILED, detail=str(e).splitlines()[0])
    res = _norm(F)
    history = [res]
    cond = float("nan")
    for it in range(max_iterations + 1):
        if not np.isfinite(res):
            return NewtonOutcome(w, res, it, INTEGRATION_FAILED, history, cond, "the integrated flow is not finite")
        if res <= tol:
            w, res, cond = _polish(fun, w, F, J, res, condition(J))
            history.append(res)
            return NewtonOutcome(w, res, it, CONVERGED, history, cond)
        if it == max_iterations:
            break
        try:
            step = -_solve(J, F)
        except RuntimeError:  # SuperLU: exactly singular
            return NewtonOutcome(w, res, it, SINGULAR, history, float("inf"), "the Newton matrix is singular")
        if not np.all(np.isfinite(step)):
            return NewtonOutcome(w, res, it, SINGULAR, history, float("inf"), "the Newton step is not finite")
        t = 1.0
        while True:
            trial = w + t * step
            try:
                Ft = fun(trial)
                rt = _norm(Ft)
            except RuntimeError:
                rt = float("inf")
            if np.isfinite(rt) and rt <= (1 - 1e-4 * t) * res:
                break
            t *= 0.5
            if t < MIN_STEP:
                return NewtonOutcome(w, res, it, LINE_SEARCH_FAILED, history, condition(J),
                                     f"no step of length >= {MIN_STEP:g} reduces the residual {res:.3e}")
        w = trial
        try:
            F, J = fun_jac(w)
        except RuntimeError as e:
            return NewtonOutcome(w, rt, it + 1, INTEGRATION_FAILED, history, cond, str(e).splitlines()[0])
        res = _norm(F)
        history.append(res)
        log.debug("  Newton %d: residual %.3e (step %.3g)", it + 1, res, t)
    return NewtonOutcome(w, res, max_iterations, MAX_ITERATIONS, history, condition(J))
