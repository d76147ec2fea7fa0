"""Link, twist and writhe of a solved rod, where a closure defines them (see topology)."""

from __future__ import annotations

import math

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.angles import relative_turn, relative_turn_mod
from ..scene.schema import Scene
from . import topology
from .errors import DoesNotApply
from .moments import twist_angle

ON_AXIS = 1e-9  # relative to the length: how close to the clamps' axis the ends must be


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def link_twist_writhe(scene: Scene, eq: Equilibrium, turns: float | None = None) -> dict:
    """Tw = ∫ u3 ds / 2π, Wr of the closed curve, Lk = Tw + Wr, and the independent value
    Lk must take (``link_expected``) with their difference ``defect`` (discretisation error;
    a jump of ±2 where the rod passes through itself or through the closing rays). ``turns``:
    Tw where twist_angle has computed it already (its ``turns``)."""
    start, end = scene.ends.start, scene.ends.end
    if not (start.clamped and end.clamped):
        raise DoesNotApply("defined for closed rods and for rods clamped at both ends on one axis; "
                           "this rod has an unclamped end")
    L = scene.rod.length
    q0, qL = np.asarray(start.rotation.quaternion), np.asarray(end.rotation.quaternion)
    tw = turns if turns is not None else twist_angle(scene, eq)["turns"]
    points, every = topology.polygon(eq.r)
    chord = eq.r[-1] - eq.r[0]
    if np.linalg.norm(chord) <= ON_AXIS * L:
        if quat.frame_angle(q0, qL) > 1e-9:
            raise DoesNotApply("the ends meet but the clamp frames differ: the ribbon does not close")
        wr = topology.writhe(points[:-1], closed=True)  # r(L) is r(0): one vertex, not a tiny closing edge
        expected = _gauss_link(eq, every)
        closure = "closed rod: r(L) = r(0) with the same clamp frame"
        basis = "the Gauss linking number of the centre line and its push-off along d1"
    else:
        a = _unit(quat.d3(q0))
        if np.linalg.norm(_unit(quat.d3(qL)) - a) > 1e-9:
            raise DoesNotApply("the rod is open and its clamps point along different axes: writhe needs a closure")
        if np.linalg.norm(np.cross(chord, a)) > ON_AXIS * L or chord @ a <= 0:
            raise DoesNotApply("the clamps share an axis but the ends do not both lie on it, r(L) ahead of r(0)")
        wr = topology.open_writhe_on_axis(points, a)
        turn = relative_turn(scene, a)
        literal = turn is not None
        if not literal:
            turn = relative_turn_mod(scene, a)
        expected = turn / (2 * math.pi)
        closure = (f"closed by the clamps' axis {np.round(a, 12).tolist()} outside the rod (the ray into r(0) and "
                   "the ray out of r(L), joined at infinity)")
        basis = ("the end clamp's turn about the axis relative to the start clamp, / 2π"
                 + ("" if literal else " (from the quaternions: known modulo 2)"))
    link = tw + wr
    defect = link - expected
    if "modulo" in basis:
        defect = (defect + 1) % 2 - 1
    return {"link": link, "twist": tw, "writhe": wr, "closure": closure, "link_expected": expected,
            "link_expected_from": basis, "defect": defect, "writhe_edges": len(points) - 1,
            "writhe_every_node": every}


def _gauss_link(eq: Equilibrium, every: int) -> float:
    """Lk of the closed centre line with the curve pushed off along d1 by a hundredth of the
    shortest edge (the push-off then crosses nothing)."""
    idx = np.r_[np.arange(0, len(eq.s) - 1, every)]
    r = eq.r[idx]
    d1 = quat.directors(eq.q[idx])[..., 0]
    eps = 0.01 * float(np.min(np.linalg.norm(np.diff(np.vstack([r, r[:1]]), axis=0), axis=1)))
    return topology.linking_number(r, r + eps * d1)
