"""Stiffness and unstressed strains on the integration intervals.

A scene's tables are piecewise linear and may jump (a repeated s). The vector field is smooth
only between breakpoints, so the shooting integrates interval by interval, each interval
inside one linear piece of every table: on [a, b] the material is the straight line between
its right limit at a and its left limit at b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene.schema import Field3, Rod


@dataclass(frozen=True)
class Scales:
    """Units of the dimensionless shooting: lengths by L, stiffness by K0 (mean bending stiffness)."""

    length: float
    stiffness: float

    @property
    def force(self) -> float:
        return self.stiffness / self.length**2

    @property
    def moment(self) -> float:
        return self.stiffness / self.length

    def state(self) -> np.ndarray:
        """Unit of each of the 14 phase variables (r, q, n, nu)."""
        return np.r_[np.full(3, self.length), np.ones(4), np.full(3, self.force), np.full(4, self.moment)]


def scales_of(rod: Rod) -> Scales:
    K = rod.stiffness
    values = np.asarray([K.constant] if K.constant is not None else K.values, float)
    return Scales(length=float(rod.length), stiffness=float(np.mean(values[:, :2])))


def breakpoints(rod: Rod) -> np.ndarray:
    """The s where some table changes slope or jumps, inside (0, L)."""
    pts = np.concatenate([rod.stiffness.breakpoints(), rod.intrinsic_strains.breakpoints()])
    L = rod.length
    return np.unique(pts[(pts > 1e-12 * L) & (pts < L * (1 - 1e-12))])


def _limits(field: Field3, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Values at a (from the right) and b (from the left) of the linear piece holding [a, b]."""
    if field.constant is not None:
        v = np.asarray(field.constant, float)
        return v, v
    s = np.asarray(field.s, float)
    vals = np.asarray(field.values, float)
    mid = 0.5 * (a + b)
    i = int(np.clip(np.searchsorted(s, mid, side="right") - 1, 0, len(s) - 2))
    while i < len(s) - 2 and s[i + 1] <= s[i]:
        i += 1
    s0, s1 = s[i], s[i + 1]
    line = lambda t: vals[i] + (vals[i + 1] - vals[i]) * (t - s0) / (s1 - s0)  # noqa: E731
    return line(a), line(b)


def interval_material(rod: Rod, nodes: np.ndarray, scales: Scales) -> np.ndarray:
    """Per interval [nodes_j, nodes_j+1]: dimensionless (K_a, K_b, u^_a, u^_b), shape (J, 12)."""
    out = []
    for a, b in zip(nodes[:-1], nodes[1:]):
        Ka, Kb = _limits(rod.stiffness, a, b)
        ua, ub = _limits(rod.intrinsic_strains, a, b)
        out.append(np.r_[Ka / scales.stiffness, Kb / scales.stiffness, ua * scales.length, ub * scales.length])
    return np.array(out)


def min_bending_stiffness(rod: Rod) -> float:
    K = rod.stiffness
    values = np.asarray([K.constant] if K.constant is not None else K.values, float)
    return float(values[:, :2].min())
