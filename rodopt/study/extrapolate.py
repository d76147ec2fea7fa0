"""Observed orders, Richardson extrapolation and the Pareto front of (time, error) points.

The discretisation error of every measure expands in even powers of h (every quantity of
the discrete energy 7.137 is a midpoint rule; THEORY.md): A_h = A + c_1 h^2 + c_2 h^4 + ...
Eliminating the first j terms from j + 1 meshes gives a route of order 2(j + 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence


@dataclass(frozen=True)
class ExtrapolationRoute:
    """Richardson on ``meshes`` nested meshes, eliminating h^2, ..., h^(2 meshes - 2)."""

    name: str
    meshes: int

    @property
    def order(self) -> int:
        """The declared order: 2 per mesh (the error expansion is even in h)."""
        return 2 * self.meshes


RICHARDSON = ExtrapolationRoute("richardson", 2)  # declared order 4
ROMBERG = ExtrapolationRoute("romberg", 3)  # declared order 6
ROUTES = (RICHARDSON, ROMBERG)


def extrapolate(hs: Sequence[float] | np.ndarray, values: Sequence[float | np.ndarray] | np.ndarray, base_order: int = 2) -> np.ndarray:
    """A(h -> 0) from values A(h_j) (arrays of one shape), assuming
    A_h = A + sum_{i=1}^{J-1} c_i h^(base_order i): a Vandermonde solve in h^base_order."""
    hs = np.asarray(hs, float)
    V = np.stack([hs ** (base_order * i) for i in range(len(hs))], 1)
    weights = np.linalg.solve(V.T, np.eye(len(hs))[0])  # sum_j w_j h_j^(p i) = delta_i0
    vals = np.stack([np.asarray(v, float) for v in values])
    return np.tensordot(weights, vals, axes=1)


def fitted_order(elements: Sequence[float] | np.ndarray, errors: Sequence[float] | np.ndarray) -> float:
    """The log-log slope -d log(error)/d log(N) by least squares (NaN with < 2 usable points)."""
    N, e = np.asarray(elements, float), np.asarray(errors, float)
    ok = np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(-np.polyfit(np.log(N[ok]), np.log(e[ok]), 1)[0])


def asymptotic_points(elements: Sequence[float] | np.ndarray, errors: Sequence[float] | np.ndarray, *, floor: float, keep: int = 4) -> np.ndarray:
    """Indices of the finest meshes whose errors stand clear of the rounding floor (at least
    100 floor), at most ``keep`` of them: the range the fitted order is taken on."""
    e = np.asarray(errors, float)
    ok = np.nonzero(np.isfinite(e) & (e > 100 * floor))[0]
    return ok[-keep:]


def pareto_front(times: Sequence[float] | np.ndarray, errors: Sequence[float] | np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both time and error, fastest first."""
    t, e = np.asarray(times, float), np.asarray(errors, float)
    ok = np.nonzero(np.isfinite(t) & np.isfinite(e))[0]
    front, best = [], np.inf
    for i in ok[np.lexsort((e[ok], t[ok]))]:
        if e[i] < best:
            front.append(int(i))
            best = e[i]
    return np.array(front, dtype=int)
