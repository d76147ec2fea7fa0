"""The engineering summary of an equilibrium: numbers a user asks for, not the solver.

Numerics only (no YAML, plotting or rendering). ``engineering_summary`` builds the
``summary`` section of result.json in one place: each item is one line below, a function
of (scene, equilibrium) returning a mapping, or raising DoesNotApply with the reason, which
is listed under ``not_applicable``. Add an item by adding a line.
"""

from __future__ import annotations

from ..equilibrium import Equilibrium
from ..scene.schema import Scene
from .contact import self_intersection_of
from .ends import reactions, tip_displacement, tip_rotation
from .errors import DoesNotApply
from .link import link_twist_writhe
from .moments import max_bending_moment, max_twisting_moment, twist_angle
from .stresses import stresses

UNITS = ("the scene's own, consistently: lengths as rod.length, forces as stiffness/length², moments as "
         "stiffness/length, stresses as force/length², angles in radians unless marked _deg or turns")


def engineering_summary(scene: Scene, eq: Equilibrium) -> dict:
    """The ``summary`` mapping of result.json for a converged equilibrium."""
    out: dict = {"units": UNITS}
    skipped: dict[str, str] = {}
    items = [
        ("tip_displacement", tip_displacement),
        ("tip_rotation", tip_rotation),
        ("twist_angle", twist_angle),
        ("max_bending_moment", max_bending_moment),
        ("max_twisting_moment", max_twisting_moment),
        ("reactions", reactions),
        ("stresses", stresses),
        # the twist once: link reads twist_angle's turns
        ("link_twist_writhe", lambda sc, e: link_twist_writhe(sc, e, out.get("twist_angle", {}).get("turns"))),
        ("self_intersection", self_intersection_of),
    ]
    for key, item in items:
        try:
            out[key] = item(scene, eq)
        except DoesNotApply as e:
            skipped[key] = str(e)
    if skipped:
        out["not_applicable"] = skipped
    return out


__all__ = ["DoesNotApply", "engineering_summary"]
