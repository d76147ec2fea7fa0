"""How close the rod comes to itself (rodopt.geometry.self_intersection), as an item of the
engineering summary: rodopt does not model contact, so it says where the rod would."""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry.self_intersection import self_intersection
from ..scene.schema import Rod, Scene


def contact_radius(rod: Rod) -> tuple[float | None, str | None]:
    """(the radius the self-intersection test uses, where it comes from): ``rod.radius``,
    else half the smallest dimension of ``rod.section`` (a strip passes through itself where
    its centre lines come closer than its thickness), else (None, None)."""
    if rod.radius is not None:
        return float(rod.radius), "rod.radius"
    if rod.section is None:
        return None, None
    sec = rod.section.at_stations()
    return float(np.min(np.minimum(sec.c1, sec.c2))), "rod.section (half its smallest dimension)"


def self_intersection_of(scene: Scene, eq: Equilibrium) -> dict:
    """``summary.self_intersection``: the closest approach of two parts of the rod, whether it
    passes through itself there, and the radius used and where it came from."""
    radius, source = contact_radius(scene.rod)
    return {**self_intersection(eq.s, eq.r, radius).to_dict(), "radius_from": source}
