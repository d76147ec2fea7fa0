"""Damped Newton on a square system, then Levenberg-Marquardt where Newton stalls, with the
outcome kept as data.

Newton with backtracking converges in a few steps from a start inside its basin. Where the
system has a soft direction (a near-symmetry: a localized helix on a long rod in tension
slides along it for an energy ~ exp(-50), issue 10 case 5), the Newton step along it is
huge and the linear model wrong that far out: the line search takes ever shorter steps and
stalls. Levenberg-Marquardt (trust region in the Marquardt metric diag(J^T J), so that the
columns' units do not matter) then takes the steps the linear model can be trusted with and
re-linearises; it converged there in 27 steps where Newton stalled at 1e-6."""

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
LM_ITERATIONS = 100  # Levenberg-Marquardt steps after Newton gave up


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
    levenberg_marquardt: int = 0  # Levenberg-Marquardt steps taken after Newton stalled
    step: float = float("nan")  # max |(J^-1 F)_j / columns_j| at w: the next Newton step, an error estimate of w
    step_vector: np.ndarray | None = None  # that step itself (w + step_vector is Newton's next iterate)
    newton_status: str = ""  # how the Newton phase ended, where Levenberg-Marquardt followed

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


def _minimum_norm(J, F, columns=None) -> np.ndarray | None:
    """The least-squares step of smallest norm (in the unknowns' own units), for a
    numerically singular J (an ungauged family of equilibria): it moves across the family,
    not along it."""
    if J.shape[0] > 2000:
        return None
    c = np.ones(J.shape[1]) if columns is None else np.asarray(columns, float)
    with np.errstate(all="ignore"):
        A = (J.toarray() if sp.issparse(J) else np.asarray(J)) * c[None, :]
        return c * np.linalg.lstsq(A, F, rcond=1e-11)[0]


def condition(J: np.ndarray | sp.spmatrix, columns: np.ndarray | None = None) -> float:
    """The 1-norm condition number of J with its columns in the unknowns' own units (exact for
    small systems, estimated for large)."""
    J = sp.csc_matrix(J)
    if columns is not None:
        J = sp.csc_matrix(J @ sp.diags(np.asarray(columns, float)))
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


def _sq(F: np.ndarray) -> float:
    return float(F @ F)


def _met(F: np.ndarray, tol) -> bool:
    """Every row within its tolerance (a number, or one per row: tol plus the row's noise floor)."""
    return bool(F.size == 0 or np.all(np.abs(F) <= tol))


def levenberg_marquardt(fun: Callable[[np.ndarray], np.ndarray],
                        fun_jac: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], w: np.ndarray, F: np.ndarray,
                        J: np.ndarray | sp.spmatrix, *, tol: float | np.ndarray, max_iterations: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray | sp.spmatrix, int, bool]:
    """(w, F, J, steps, converged) after at most ``max_iterations`` accepted-or-rejected steps
    on ||F||^2 with the gain-ratio update of mu (Nielsen); stops at max|F| <= tol or when
    mu has grown so large that no step is trusted."""
    sparse = sp.issparse(J)
    steps = 0
    mu = None
    nu_ = 2.0
    for _ in range(max_iterations):
        if _met(F, tol):
            return w, F, J, steps, True
        A = (J.T @ J).tocsc() if sparse else J.T @ J
        g = J.T @ F
        d = np.asarray(A.diagonal()).ravel().copy()
        d[d <= 0] = max(float(np.max(d)) if d.size else 1.0, 1.0) * 1e-30
        if mu is None:
            mu = 1e-6
        try:
            with np.errstate(all="ignore"):
                if sparse:
                    step = -spla.spsolve(A + mu * sp.diags(d), g)
                else:
                    step = -np.linalg.solve(A + mu * np.diag(d), g)
        except (np.linalg.LinAlgError, RuntimeError):
            mu *= nu_
            nu_ *= 2
            continue
        if not np.all(np.isfinite(step)):
            mu *= nu_
            nu_ *= 2
            continue
        try:
            Ft = fun(w + step)
        except RuntimeError:
            Ft = None
        predicted = _sq(F) - _sq(F + J @ step)
        ratio = (_sq(F) - _sq(Ft)) / predicted if Ft is not None and np.all(np.isfinite(Ft)) and predicted > 0 else -1.0
        if ratio > 1e-4:
            w = w + step
            steps += 1
            try:
                F, J = fun_jac(w)
            except RuntimeError:
                return w, Ft, J, steps, False
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            nu_ = 2.0
            log.debug("  Levenberg-Marquardt %d: residual %.3e (mu %.1e)", steps, _norm(F), mu)
        else:
            mu *= nu_
            nu_ *= 2
            if mu > 1e20:
                break
    return w, F, J, steps, _met(F, tol)


def _polish(fun, w, F, J, res, cond, columns=None):
    """One more full step once converged: quadratic convergence takes the residual from tol
    to the integrator's noise for the price of one solve; kept only if it helps. Returns
    (w, residual, condition, the next step at w, its size in the unknowns' units): Newton's own
    estimate of how far w is from the root (J taken at the point before)."""
    c = np.ones(len(w)) if columns is None else np.asarray(columns, float)
    try:
        step = _solve(J, F)
        trial = w - step
        Ft = fun(trial)
        rt = _norm(Ft)
    except RuntimeError:
        return w, res, cond, None
    if np.isfinite(rt) and rt < res:
        try:
            after = -_solve(J, Ft)
        except RuntimeError:
            after = None
        return trial, rt, cond, after
    return w, res, cond, -step


def _size(step, columns) -> float:
    if step is None or not np.all(np.isfinite(step)):
        return float("nan")
    return _norm(step / (np.ones(len(step)) if columns is None else np.asarray(columns, float)))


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
    tol: float | np.ndarray,
    max_iterations: int,
    columns: np.ndarray | None = None,
    fallback: bool = True,
) -> NewtonOutcome:
    """Newton with backtracking on max|F|, then (``fallback``) Levenberg-Marquardt from the
    last iterate where the line search failed or the iterations ran out. ``fun`` may raise
    RuntimeError (a failed integration): a trial point that fails counts as a worse one.
    ``columns``: the unknowns' typical sizes (minimum-norm steps and condition numbers are
    taken in those units). ``tol``: a number, or one per row of F."""
    outcome = _newton(fun, fun_jac, w0, tol=tol, max_iterations=max_iterations, columns=columns)
    if (outcome.converged or not fallback or max_iterations == 0
            or outcome.status not in (LINE_SEARCH_FAILED, MAX_ITERATIONS, SINGULAR)):
        return outcome
    try:
        F, J = fun_jac(outcome.w)
    except RuntimeError:
        return outcome
    w, F, J, steps, ok = levenberg_marquardt(fun, fun_jac, outcome.w, F, J, tol=tol, max_iterations=LM_ITERATIONS)
    res = _norm(F)
    history = outcome.history + [res]
    if not ok:
        if res < outcome.residual:
            outcome.w, outcome.residual = w, res
        outcome.history = history
        outcome.levenberg_marquardt = steps
        outcome.newton_status = outcome.status
        outcome.detail = (f"{outcome.detail}; then {steps} Levenberg-Marquardt steps reached residual {res:.3e}"
                          if outcome.detail else f"{steps} Levenberg-Marquardt steps reached residual {res:.3e}")
        return outcome
    cond = condition(J, columns)
    w, res, cond, after = _polish(fun, w, F, J, res, cond, columns)
    history.append(res)
    return NewtonOutcome(w, res, outcome.iterations + steps, CONVERGED, history, cond, "", outcome.minimum_norm_steps,
                         steps, outcome.status, _size(after, columns), after)


def _newton(fun, fun_jac, w0, *, tol, max_iterations: int, columns=None) -> NewtonOutcome:
    w = np.array(w0, float)
    try:
        F, J = fun_jac(w)
    except RuntimeError as e:
        return NewtonOutcome(w, float("inf"), 0, INTEGRATION_FAILED, detail=str(e).splitlines()[0])
    res = _norm(F)
    history = [res]
    cond = float("nan")
    minimum_norm = 0
    after = None

    def outcome(status, it, detail="", condition_=None):
        return NewtonOutcome(w, res, it, status, history, cond if condition_ is None else condition_, detail, minimum_norm,
                             step=_size(after, columns), step_vector=after)

    for it in range(max_iterations + 1):
        if not np.isfinite(res):
            return outcome(INTEGRATION_FAILED, it, "the integrated flow is not finite")
        if _met(F, tol):
            w, res, cond, after = _polish(fun, w, F, J, res, condition(J, columns), columns)
            history.append(res)
            return outcome(CONVERGED, it)
        if it == max_iterations:
            break
        try:
            step = -_solve(J, F)
        except RuntimeError:  # SuperLU: exactly singular
            step = _minimum_norm(J, -F, columns)
            if step is None:
                return outcome(SINGULAR, it, "the Newton matrix is singular", float("inf"))
        if not np.all(np.isfinite(step)):
            return outcome(SINGULAR, it, "the Newton step is not finite", float("inf"))
        ok, trial, rt = _try(fun, w, step, res)
        if not ok:  # a nearly singular matrix (an ungauged family) spoils the LU step
            alternative = _minimum_norm(J, -F, columns)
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
                               condition(J, columns))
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
    return outcome(MAX_ITERATIONS, max_iterations, condition_=condition(J, columns))
