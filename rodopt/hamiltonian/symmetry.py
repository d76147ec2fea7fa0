"""A symmetry the supports do not list: rigid rotation about an axis with a counter-spin.

For an isotropic rod (K1 = K2, u^1 = u^2 = 0) a constant spin of the material frame about d3
costs nothing. Turning the whole rod by theta about an axis a through p and spinning its
frame back by -theta leaves a clamp whose d3 lies along a unchanged, so whenever every clamp
points along a and the held positions and dead loads are invariant under the rotation, the
equilibria come in one-parameter families (the plane of a buckled clamped-clamped elastica
between ends on its axis, of a column with an axial load, ...). Its Noether integral is
    J = (mbar + (r - p) x n).a - m3,
the difference of the axial moment (7.160) and m3 (isotropic); J = 0 at both ends. Newton
then needs a gauge (the unknowns at s = 0 kept orthogonal to the orbit) and one end
condition less (the one J(L) = J(0) already implies).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene.schema import Scene
from ..scene.supports import supports_of


@dataclass(frozen=True)
class CounterSpin:
    """The counter-spin of an isotropic rod whose clamps point along one axis: the axis (unit)
    and a point on it."""
    axis: np.ndarray  # unit, along d3 of the clamps
    point: np.ndarray  # a point on the axis


def counter_spin(scene: Scene) -> CounterSpin | None:
    """The rotation-with-counter-spin symmetry of a scene, if it has one."""
    sup = supports_of(scene)
    return None if sup.counter_axis is None else CounterSpin(axis=sup.counter_axis, point=sup.counter_point)
