"""The constitutive law's numbers and the unstressed strains on the integration intervals.

A scene's tables are piecewise linear and may jump (a repeated s). The vector field is smooth
only between breakpoints, so the shooting integrates interval by interval, each interval
inside one linear piece of every table: on [a, b] the material is the straight line between
its right limit at a and its left limit at b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constitutive import Constitutive
from ..scene.schema import Rod


@dataclass(frozen=True)
class Scales:
    """Units of the dimensionless shooting: lengths by L, stiffness by K0 (mean bending stiffness)."""

    length: float
    stiffness: float

    @property
    def force(self) -> float:
        """K0/L^2: the unit of forces."""
        return self.stiffness / self.length**2

    @property
    def moment(self) -> float:
        """K0/L: the unit of moments."""
        return self.stiffness / self.length

    def state(self) -> np.ndarray:
        """Unit of each of the 14 phase variables (r, q, n, nu)."""
        return np.r_[np.full(3, self.length), np.ones(4), np.full(3, self.force), np.full(4, self.moment)]


def scales_of(rod: Rod) -> Scales:
    """The shooting's units of a rod: its length and the mean bending stiffness."""
    K = rod.stiffness
    values = np.asarray([K.constant] if K.constant is not None else K.values, float)
    return Scales(length=float(rod.length), stiffness=float(np.mean(values[:, :2])))


def breakpoints(rod: Rod) -> np.ndarray:
    """The s where some table changes slope or jumps, inside (0, L)."""
    pts = np.concatenate([rod.stiffness.breakpoints(), rod.intrinsic_strains.breakpoints()])
    L = rod.length
    return np.unique(pts[(pts > 1e-12 * L) & (pts < L * (1 - 1e-12))])


def interval_material(law: Constitutive, nodes: np.ndarray) -> np.ndarray:
    """Per interval [nodes_j, nodes_j+1] (physical s): the law's (k_a, k_b, u^_a, u^_b) in its
    units (a scaled copy for the shooting), shape (J, 2P + 6)."""
    return np.array([law.interval(a, b) for a, b in zip(nodes[:-1], nodes[1:])])


def min_bending_stiffness(rod: Rod) -> float:
    """The smallest bending stiffness (K1 or K2) anywhere along the rod."""
    K = rod.stiffness
    values = np.asarray([K.constant] if K.constant is not None else K.values, float)
    return float(values[:, :2].min())
