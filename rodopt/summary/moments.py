"""The largest moments along the rod and the total twist."""

from __future__ import annotations

import math

import numpy as np

from ..equilibrium import Equilibrium
from ..scene.schema import Scene
from ..variational.resolution import neighbour_rotations
from .topology import twist


# Values within this (relative) of the largest count as equal to it: a uniform moment (a
# straight twisted rod) differs from node to node by rounding only, and its largest is then
# reported at the first node, not wherever the rounding put it.
TIE = 1e-9


def largest(values: np.ndarray, s: np.ndarray) -> tuple[float, float, int]:
    """The largest value, at the first node (smallest s) within TIE of it."""
    top = float(np.max(values))
    k = int(np.argmax(values >= top * (1 - TIE)))
    return top, float(s[k]), k


def max_bending_moment(scene: Scene, eq: Equilibrium) -> dict:
    """max over the nodes of sqrt(m1² + m2²) (body components), where, and its components."""
    value, s, k = largest(np.hypot(eq.m[:, 0], eq.m[:, 1]), eq.s)
    return {"value": value, "s": s, "m1": float(eq.m[k, 0]), "m2": float(eq.m[k, 1])}


def max_twisting_moment(scene: Scene, eq: Equilibrium) -> dict:
    """max over the nodes of |m3|, where, and m3 there (signed)."""
    value, s, k = largest(np.abs(eq.m[:, 2]), eq.s)
    return {"value": value, "s": s, "m3": float(eq.m[k, 2])}


def twist_angle(scene: Scene, eq: Equilibrium) -> dict:
    """∫ u3 ds, the material frame's total (literal) turn about the tangent, from the
    rotations between neighbouring frames, and its elastic part ∫ (u3 - û3) ds."""
    total = 2 * math.pi * twist(eq.q)
    uhat = scene.rod.intrinsic_strains.element_average(np.asarray(eq.s, float))[:, 2]
    natural = float(np.sum(np.diff(eq.s) * uhat))
    out = {"angle": total, "angle_deg": math.degrees(total), "turns": total / (2 * math.pi), "elastic": total - natural}
    _, dot = neighbour_rotations(eq.q)
    slips = int(np.sum(dot <= 0))
    if slips:
        out["note"] = (f"{slips} phase slip(s): neighbouring frames more than half a turn apart (q_k.q_k+1 <= 0), "
                       "so the discrete rod is not resolved there and each slip adds its literal turn")
    return out
