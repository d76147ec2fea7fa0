"""Pseudo-arclength continuation: the parameter becomes an unknown, so folds are passed.

On the branch {F(x, lam; p(v)) = 0} (rodopt.variational.kkt) a point y = (x, lam, v) is
followed with the unit tangent tau of the branch (in the metric ds^2 = w_x |dx|^2 + dv^2,
multipliers left out) and the step ds: predictor y0 + ds tau, corrector Newton on
    F(x, lam; p(v)) = 0,   w_x tau_x.(x - x0) + tau_v (v - v0) = ds        (Keller 1977)
whose bordered Jacobian [[dF/d(x,lam), dF/dv], [w_x tau_x, 0, tau_v]] stays regular at a
fold, where dF/d(x,lam) alone is singular. The tangent solves the same bordered matrix with
right-hand side (0, 1), which also keeps its orientation. w_x = span^2 / (free nodes) makes
s a length in parameter units: a change of the shape of size one over the whole rod counts
as much as a change of the parameter over its whole sweep.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import SuperLU, splu

from ..scene.errors import SceneError
from ..variational.kkt import KKTSystem, augmented, pad, tolerance
from .parameter import LayoutChanged, ParameterPath

if TYPE_CHECKING:
    from .point import Point


TARGET_TURN = 0.15  # radians between consecutive tangents (in the metric) the step aims at
# ... where the predictor is second order (``bend_of``): its error ~ turn^2 ds / 6 against turn
# ds / 2, so twice the turn still predicts better than the first-order predictor at TARGET_TURN,
# and stays well below the turn at which a step is refused (inner product 0.8, 0.64 rad)
TARGET_TURN_BENT = 0.3
TARGET_ITERATIONS = 4  # corrector iterations the step aims at (3 is Newton from a good predictor)
MAX_GROWTH, MAX_SHRINK = 2.0, 0.5
CHORD_FROM = 1e4  # a residual this many tolerances or fewer: the corrector's last factorisation is reused


def factor(M: sp.spmatrix) -> SuperLU:
    """SuperLU of a bordered Jacobian. Its pattern is the symmetric KKT matrix's with a few
    dense border rows and columns: a minimum-degree ordering of A^T + A keeps the fill of the
    banded part (2.6x faster than the default COLAMD at 400 elements, the same accuracy)."""
    return splu(M, permc_spec="MMD_AT_PLUS_A")


def next_step(ds: float, iterations: int, turn: float, *, smallest: float, largest: float, bent: bool = False) -> float:
    """The step after a converged one of length ds: grown while the corrector converges in
    few iterations and the branch turns little over the step, shrunk where either struggles.
    The branch turns by about kappa ds (kappa its curvature in the metric, which weighs the
    shape against the parameter), so ds TARGET_TURN / turn is the step that would have turned
    by TARGET_TURN; Newton's iterations grow with the predictor's error (~ kappa ds^2), each
    one above (below) TARGET_ITERATIONS costs (gains) a factor sqrt(2). The change is at most x2, /2 per step.
    ``bent``: the step was predicted to second order (TARGET_TURN_BENT)."""
    by_turn = (TARGET_TURN_BENT if bent else TARGET_TURN) / max(turn, 1e-12)
    by_iterations = 2.0 ** ((TARGET_ITERATIONS - iterations) / 2)
    factor = float(np.clip(min(by_turn, by_iterations), MAX_SHRINK, MAX_GROWTH))
    return float(np.clip(ds * factor, smallest, largest))


@dataclass
class Tangent:
    """A tangent of the branch in the unknowns of the continuation: the NLP primal ``x``, the
    multipliers ``lam`` and the parameter ``v``."""
    x: np.ndarray
    lam: np.ndarray
    v: float


def bend_of(previous: Tangent, tangent: Tangent, ds: float) -> Tangent:
    """d^2y/ds^2 of the branch from its unit tangents at two points ds apart (a difference:
    first order, what a second-order predictor needs)."""
    return Tangent((tangent.x - previous.x) / ds, (tangent.lam - previous.lam) / ds, (tangent.v - previous.v) / ds)


@dataclass
class Correction:
    """The outcome of one corrector (or of Newton at a fixed parameter): the point reached,
    whether it converged, the Newton iterations, the final residual |F|_inf, and why not."""
    x: np.ndarray
    lam: np.ndarray
    v: float
    converged: bool
    iterations: int
    residual: float
    message: str


class Arclength:
    """Pseudo-arclength continuation of the first-order conditions F(x, lam; p(v)) = 0 along one
    parameter path: tangents from the bordered Jacobian, a predictor along the tangent and a
    Newton corrector on the hyperplane w_x tau_x.(x - x0) + tau_v (v - v0) = ds. The weight
    w_x = span^2 / (n_x / 4) makes the parameter and the shape count alike in the arclength."""
    def __init__(self, kkt: KKTSystem, path: ParameterPath, layout, *, span: float, tol: float,
                 max_iter: int = 12, gauges=()):
        self.kkt, self.path, self.layout = kkt, path, layout
        self.span = span
        self.w_x = span**2 / max(1, layout.n_x // 4)
        self.tol = tol
        self.max_iter = max_iter
        self.gauges = gauges

    def norm(self, t: Tangent) -> float:
        """The length of a tangent in the arclength metric, sqrt(w_x |x|^2 + v^2)."""
        return float(np.sqrt(self.w_x * t.x @ t.x + t.v**2))

    def inner(self, a: Tangent, b: Tangent) -> float:
        """The inner product of two tangents in the arclength metric (1 for the same unit tangent)."""
        return float(self.w_x * a.x @ b.x + a.v * b.v)

    def turn(self, a: Tangent, b: Tangent) -> float:
        """The angle between two unit tangents in the metric (radians)."""
        return float(np.arccos(np.clip(self.inner(a, b), -1.0, 1.0)))

    def distance(self, A: Point, ds: float, c: Correction) -> float:
        """How far the corrector moved from the predictor A + ds tau_A (the metric's length):
        more than a fraction of the step means it converged onto another part of the curve."""
        dx = c.x - (A.x + ds * A.tangent.x)
        dv = c.v - (A.value + ds * A.tangent.v)
        return float(np.sqrt(self.w_x * dx @ dx + dv**2))

    def _jacobian(self, x, lam, v, row: Tangent, dp=None):
        """The bordered Jacobian [[dF/d(x,lam), G, dF/dv], [G^T, 0, 0], [w_x row_x, 0, row_v]]
        (G: generators of the symmetries the NLP leaves ungauged) and the size k of G."""
        p = self.path.p(v, self.layout)
        if dp is None:
            dp = self.path.dp(v, self.layout, self.span)
        Fv = self.kkt.residual_dp(x, lam, p, dp)
        n = self.kkt.n_x + self.kkt.n_g
        G = self.kkt.generators(x, p, self.gauges)
        k = G.shape[1]
        cols = [pad(G[:, j], n + k + 1) for j in range(k)] + [np.concatenate([Fv, np.zeros(k + 1)])]
        rows = [pad(G[:, j], n + k + 1) for j in range(k)]
        rows.append(np.concatenate([pad(self.w_x * row.x, n), np.zeros(k), [row.v]]))
        return augmented(self.kkt.triplets(x, lam, p), n, cols, rows), k

    def tangent(self, x: np.ndarray, lam: np.ndarray, v: float, previous: Tangent) -> Tangent:
        """The unit tangent at a point of the branch, oriented along ``previous``."""
        M, k = self._jacobian(x, lam, v, previous)
        n = self.kkt.n_x + self.kkt.n_g
        rhs = np.zeros(n + k + 1)
        rhs[-1] = 1.0
        d = factor(M).solve(rhs)
        t = Tangent(d[: self.kkt.n_x], d[self.kkt.n_x:n], float(d[-1]))
        s = self.norm(t)
        return Tangent(t.x / s, t.lam / s, t.v / s)

    def correct(self, x0: np.ndarray, lam0: np.ndarray, v0: float, tangent: Tangent, ds: float,
                bend: Tangent | None = None, start: tuple | None = None) -> Correction:
        """Predictor along the tangent, Newton corrector on the arclength hyperplane. ``bend``:
        the branch's second derivative d^2y/ds^2 where known (``bend_of``), which makes the
        predictor y0 + ds tau + ds^2/2 bend; ``start``: (x, lam, v) to start Newton from
        instead (a point between two known ones). The hyperplane, hence the point reached, is
        the same either way."""
        if start is not None:
            x, lam, v = start
        else:
            x = x0 + ds * tangent.x
            lam = lam0 + ds * tangent.lam
            v = v0 + ds * tangent.v
            if bend is not None:
                x, lam, v = x + 0.5 * ds**2 * bend.x, lam + 0.5 * ds**2 * bend.lam, v + 0.5 * ds**2 * bend.v
        n = self.kkt.n_x + self.kkt.n_g
        res = np.inf
        dp = lu = None
        k = 0
        for it in range(self.max_iter + 1):
            try:
                p = self.path.p(v, self.layout)
            except (SceneError, LayoutChanged) as e:  # a value the scene refuses, or other supports
                return Correction(x, lam, v, False, it, res, f"{type(e).__name__}: {e}")
            F, gscale = self.kkt.residual(x, lam, p)
            a = self.w_x * tangent.x @ (x - x0) + tangent.v * (v - v0) - ds
            res = float(np.max(np.abs(F))) if F.size else 0.0
            if not np.isfinite(res):
                return Correction(x, lam, v, False, it, res, "the residual is not finite")
            if res <= tolerance(self.tol, gscale) and abs(a) <= 1e-9 * max(self.span, abs(ds)):
                return Correction(x, lam, v, True, it, res, "converged")
            if it == self.max_iter:
                break
            if dp is None:  # dp/dv once per corrector: p is affine in most parameters, smooth in the rest
                dp = self.path.dp(v, self.layout, self.span)
            # within CHORD_FROM of the tolerance the last factorisation will do: the step it
            # gives differs from Newton's by |dx_last| |d|, far below the tolerance there
            if lu is None or res > CHORD_FROM * tolerance(self.tol, gscale):
                M, k = self._jacobian(x, lam, v, tangent, dp)
                try:
                    lu = factor(M)
                except RuntimeError:
                    return Correction(x, lam, v, False, it, res, "singular bordered Jacobian")
            d = lu.solve(np.concatenate([-F, np.zeros(k), [-a]]))
            x = x + d[: self.kkt.n_x]
            lam = lam + d[self.kkt.n_x:n]
            v = v + float(d[-1])
        return Correction(x, lam, v, False, self.max_iter, res,
                          f"the corrector did not converge in {self.max_iter} Newton iterations (residual {res:.2e})")
