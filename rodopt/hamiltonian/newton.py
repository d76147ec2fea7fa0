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
    """The end of a Newton solve of the shooting equations F(w) = 0: the unknowns, the max norm of F,
    iterations, status, the residual history, the last Jacobian's condition number and the steps
    taken by least squares."""
    w: np.ndarray
    residual: float  # max norm of F at w
    iterations: int
    status: str
    history: list[float] = field(default_factory=list)
    condition: float = float("nan")  # 1-norm condition number of the last Jacobian
    detail: str = ""
    minimum_norm_steps: int = 0  # steps taken by least squares where LU's did not reduce F

    @property
    def converged(self) -> bool:
        """True where the status is converged (the residual met its tolerance)."""
        return self.status == CONVERGED


def _norm(F: np.ndarray) -> float:
    return float(np.max(np.abs(F))) if F.size else 0.0


def _solve(J, F) -> np.ndarray:
    """J^-1 F by sparse LU: the multiple-shooting matrix is block bidiagonal, and dense
    LAPACK on a machine shared by many threads is slower than SuperLU on the blocks."""
    if F.size == 0:
        return np.zeros(0)
    with np.errstate(all="ignore"):
        if not sp.issparse(J):  # single shooting: a few unknowns
            try:
                return np.linalg.solve(J, F)
            except np.linalg.LinAlgError:
                raise RuntimeError("singular Newton matrix") from None
        lu = spla.splu(sp.csc_matrix(J))
        return lu.solve(F)


def _minimum_norm(J, F) -> np.ndarray | None:
    """The least-squares step of smallest norm, for a numerically singular J (an ungauged
    family of equilibria): it moves across the family, not along it."""
    if J.shape[0] > 2000:
        return None
    with np.errstate(all="ignore"):
        return np.linalg.lstsq(J.toarray() if sp.issparse(J) else J, F, rcond=1e-11)[0]


def condition(J: np.ndarray | sp.spmatrix) -> float:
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


def _try(fun, w, step, res, t=1.0):
    """(accepted, trial point, its residual) for the Armijo test on max|F|."""
    trial = w + step
    try:
        rt = _norm(fun(trial))
    except RuntimeError:
        rt = float("inf")
    return bool(np.isfinite(rt) and rt <= (1 - 1e-4 * t) * res), trial, rt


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
    minimum_norm = 0

    def outcome(status, it, detail="", condition_=None):
        return NewtonOutcome(w, res, it, status, history, cond if condition_ is None else condition_, detail, minimum_norm)

    for it in range(max_iterations + 1):
        if not np.isfinite(res):
            return outcome(INTEGRATION_FAILED, it, "the integrated flow is not finite")
        if res <= tol:
            w, res, cond = _polish(fun, w, F, J, res, condition(J))
            history.append(res)
            return outcome(CONVERGED, it)
        if it == max_iterations:
            break
        try:
            step = -_solve(J, F)
        except RuntimeError:  # SuperLU: exactly singular
            step = _minimum_norm(J, -F)
            if step is None:
                return outcome(SINGULAR, it, "the Newton matrix is singular", float("inf"))
        if not np.all(np.isfinite(step)):
            return outcome(SINGULAR, it, "the Newton step is not finite", float("inf"))
        ok, trial, rt = _try(fun, w, step, res)
        if not ok:  # a nearly singular matrix (an ungauged family) spoils the LU step
            alternative = _minimum_norm(J, -F)
            if alternative is not None:
                ok, trial2, rt2 = _try(fun, w, alternative, res)
                if ok:
                    trial, rt = trial2, rt2
                    minimum_norm += 1
        t = 1.0
        while not ok:
            t *= 0.5
            if t < MIN_STEP:
                return outcome(LINE_SEARCH_FAILED, it, f"no step of length >= {MIN_STEP:g} reduces the residual {res:.3e}",
                               condition(J))
            ok, trial, rt = _try(fun, w, t * step, res, t)
        w = trial
        try:
            F, J = fun_jac(w)
        except RuntimeError as e:
            res = rt
            return outcome(INTEGRATION_FAILED, it + 1, str(e).splitlines()[0])
        res = _norm(F)
        history.append(res)
        log.debug("  Newton %d: residual %.3e (step %.3g)", it + 1, res, t)
    return outcome(MAX_ITERATIONS, max_iterations, condition_=condition(J))
