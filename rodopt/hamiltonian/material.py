"""The constitutive law's numbers and the unstressed strains on the integration intervals.

A scene's tables are piecewise linear and may jump (a repeated s). The vector field is smooth
only between breakpoints, so the shooting integrates interval by interval, each interval
inside one linear piece of every table: on [a, b] the material is the straight line between
its right limit at a and its left limit at b.
"""

from __future__ import annotations

import numpy as np

from ..constitutive import Constitutive
from ..scene.scales import Scales, min_bending_stiffness, scales_of  # noqa: F401 (the shooting's units)
from ..scene.schema import Rod


def breakpoints(rod: Rod) -> np.ndarray:
    """The s where some table changes slope or jumps, inside (0, L); none for constant fields
    (answered without building their tables: every default solve asks)."""
    if rod.stiffness.constant is not None and rod.intrinsic_strains.constant is not None:
        return np.zeros(0)
    pts = np.concatenate([rod.stiffness.breakpoints(), rod.intrinsic_strains.breakpoints()])
    L = rod.length
    return np.unique(pts[(pts > 1e-12 * L) & (pts < L * (1 - 1e-12))])


def interval_material(law: Constitutive, nodes: np.ndarray) -> np.ndarray:
    """Per interval [nodes_j, nodes_j+1] (physical s): the law's (k_a, k_b, u^_a, u^_b) in its
    units (a scaled copy for the shooting), shape (J, 2P + 6)."""
    return np.array([law.interval(a, b) for a, b in zip(nodes[:-1], nodes[1:])])
