"""Newton on the first-order conditions of the planar energy, with a tridiagonal-bordered solve.

The KKT matrix [[H, J^T], [J, 0]] has a tridiagonal H (one angle per node, neighbours only)
and r <= 2 dense rows J (the held chord): H^-1 applied to [g, J^T] by one banded LU (LAPACK
gbsv), then the r x r Schur complement S = J H^-1 J^T. By Haynsworth's theorem the number of
negative eigenvalues of H on the tangent space of the constraints is neg(H) + pos(S) - r, so
the minimiser (the default, like Ipopt) can correct the inertia as Ipopt does: H + delta I
until that count is zero, then a backtracking line search on the l1 merit E + rho |c|_1.
``minimise=False`` is plain Newton to the nearest critical point (``solver.method: newton``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..band_inertia import definite, tridiagonal_count_below
from .energy import PlanarEnergy


@dataclass
class NewtonResult:
    """The planar Newton solve: node angles theta and chord multipliers nu, whether it converged,
    iterations, the scaled gradient and constraint residuals, the history and the inertia
    corrections taken."""
    theta: np.ndarray
    nu: np.ndarray
    converged: bool
    iterations: int
    residual: float  # max |grad L| / (moment scale), and
    constraint: float  # max |c| / L at the end
    message: str
    history: list[float] = field(default_factory=list)
    corrections: int = 0  # iterations that needed an inertia correction


def _solve(diag, off, jac, rhs, shift: float = 0.0):
    """H^-1 rhs (H = tridiagonal + shift I) and the Schur complement J H^-1 J^T: LAPACK's
    tridiagonal solve with partial pivoting (dgtsv, as scipy's solve_banded calls it for one
    band either side, without its argument checks: a Newton iteration calls it once or more)."""
    from scipy.linalg.lapack import dgtsv

    if len(diag) == 1:
        X = np.column_stack([rhs, jac.T]) / (diag[0] + shift)
    else:
        *_, X, info = dgtsv(off, diag + shift, off, np.column_stack([rhs, jac.T]), overwrite_d=1)
        if info > 0:
            raise np.linalg.LinAlgError("singular matrix")
    return X[:, 0], X[:, 1:], jac @ X[:, 1:]


def negative_count(diag: np.ndarray, off: np.ndarray, jac: np.ndarray, shift: float, schur: np.ndarray) -> int:
    """Negative eigenvalues of H + shift I on the null space of J (Haynsworth)."""
    neg = tridiagonal_count_below(diag + shift, off, 0.0) if len(diag) > 1 else int(diag[0] + shift < 0)
    pos = int(np.count_nonzero(np.linalg.eigvalsh(schur) > 0)) if len(jac) else 0
    return neg + pos - len(jac)


def _definite(diag: np.ndarray, off: np.ndarray, shift: float) -> bool:
    """Whether the tridiagonal H + shift I is positive definite (LAPACK's banded Cholesky): no
    negative eigenvalue, the inertia count of an unconstrained minimiser at a tenth of the cost."""
    ab = np.zeros((2, len(diag)))
    ab[0, 1:] = off
    ab[1] = diag
    return definite(ab, -shift)  # diag - (-shift) is diag + shift to the bit


def solve(energy: PlanarEnergy, theta0: np.ndarray, free: np.ndarray, *, nu0: np.ndarray | None = None, minimise: bool = True,
          max_iter: int = 100, moment_scale: float = 1.0, tol: float = 1e-10) -> NewtonResult:
    """The critical point of the planar energy nearest theta0 (a minimum with ``minimise``).

    ``free``: boolean mask of the angles that are unknowns (clamped ends are not). Converged
    when max |dL/dtheta| <= tol moment_scale h_max and max |c| <= 1e-12 L, after the Newton step
    has reached rounding (quadratic convergence: one more step from there changes nothing)."""
    theta = np.array(theta0, float)
    r = len(energy.rows)
    nu = np.zeros(r) if nu0 is None else np.array(nu0, float)
    L = float(energy.h.sum())
    h_max = float(energy.h.max())
    scale = moment_scale * h_max  # dE/dtheta_k is h times a moment balance
    K_scale = float(energy.K.max()) / h_max  # the size of H's entries
    rho, shift, history, corrections = 0.0, 0.0, [], 0
    here = None  # the energy at theta where the last line search computed it
    message = ""
    for it in range(max_iter + 1):
        grad, diag, off, jac = energy.derivatives(theta, nu)
        c = energy.constraints(theta)
        g, J = grad[free], jac[:, free]
        d, o = diag[free], off[free[:-1] & free[1:]]
        res, con = float(np.abs(g).max()) if g.size else 0.0, float(np.abs(c).max()) if r else 0.0
        history.append(res / scale)
        if it == max_iter:
            message = f"no convergence in {max_iter} Newton iterations"
            break
        step_shift = 0.0
        if minimise:
            # as Ipopt: no shift first, then the last one / 4 (at least 1e-4 of H's scale), x 8
            while True:
                try:
                    Hg, HJ, S = _solve(d, o, J, g, step_shift)
                    bad = not _definite(d, o, step_shift) if r == 0 else negative_count(d, o, J, step_shift, S) > 0
                except (np.linalg.LinAlgError, ValueError):
                    bad = True
                if not bad:
                    break
                step_shift = max(1e-4 * K_scale, shift / 4) if step_shift == 0.0 else 8 * step_shift
                if step_shift > 1e12 * K_scale:
                    return NewtonResult(theta, nu, False, it, res / scale, con / L, "the inertia could not be corrected",
                                        history, corrections)
            corrections += step_shift > 0
            shift = step_shift
        else:
            try:
                Hg, HJ, S = _solve(d, o, J, g)
            except (np.linalg.LinAlgError, ValueError):
                return NewtonResult(theta, nu, False, it, res / scale, con / L, "singular Newton matrix", history)
        dnu = np.linalg.solve(S, c - J @ Hg) if r else np.zeros(0)
        dtheta = -(Hg + HJ @ dnu)
        step = np.zeros_like(theta)
        step[free] = dtheta
        size = float(np.abs(dtheta).max()) if dtheta.size else 0.0
        alpha = 1.0
        accepted = None  # E at the accepted trial, which is the next iterate (the same sum)
        if minimise and size > 1e-8:
            rho = max(rho, 2 * float(np.abs(nu + dnu).max()) if r else 0.0)
            phi0 = (energy.value(theta) if here is None else here) + rho * float(np.abs(c).sum())
            slope = float(g @ dtheta) - rho * float(np.abs(c).sum())
            for _ in range(40):
                trial = theta + alpha * step
                e = energy.value(trial)
                phi = e + rho * float(np.abs(energy.constraints(trial)).sum())
                if phi <= phi0 + 1e-4 * alpha * slope or abs(phi - phi0) <= 1e-15 * max(1.0, abs(phi0)):
                    accepted = e
                    break
                alpha *= 0.5
        here = accepted
        theta = theta + alpha * step
        nu = nu + alpha * dnu
        if size <= 1e-13 * max(1.0, float(np.abs(theta).max())) and shift == 0.0:
            grad, *_ = energy.derivatives(theta, nu)
            res = float(np.abs(grad[free]).max()) if free.any() else 0.0
            con = float(np.abs(energy.constraints(theta)).max()) if r else 0.0
            history.append(res / scale)
            converged = res <= tol * scale and con <= 1e-12 * L
            return NewtonResult(theta, nu, converged, it + 1, res / scale, con / L,
                                "converged" if converged else "the Newton step vanished above the tolerance",
                                history, corrections)
    return NewtonResult(theta, nu, False, max_iter, history[-1], con / L, message, history, corrections)
