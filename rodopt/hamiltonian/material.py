"""Stiffness and unstressed strains on the integration intervals.

A scene's tables are piecewise linear and may jump (a repeated s). The vector field is smooth
only between breakpoints, so the shooting integrates interval by interval, each interval
inside one linear piece of every table: on [a, b] the material is the straight line between
its right limit at a and its left limit at b.
"""

from __future__ import annotations

import numpy as np

from ..scene.scales import Scales, min_bending_stiffness, scales_of  # noqa: F401 (the shooting's units)
from ..scene.schema import Field3, Rod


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
