"""Located folds and bifurcations that are images of earlier ones under a symmetry.

A branch that is symmetric under a reflection (the twisted arch and the twisted loop:
turning the clamp by ``a`` or by ``4 pi - a`` gives mirror-image shapes) meets every fold
twice, once as itself and once as its mirror image; a closed branch of a rod with a
rotational symmetry (an isotropic rod clamped on its axis) may also pass the same fold
turned about the axis, at the same parameter value. Images share the energy and the
magnitudes of the force and of both end moments (a reflection or a rotation keeps lengths);
located points of another kind do not share all four to the bisection's accuracy.
"""

from __future__ import annotations

import numpy as np


def _invariants(record: dict) -> np.ndarray | None:
    if not all(k in record for k in ("energy", "force", "end_moment")):
        return None
    return np.array([record["energy"], np.linalg.norm(record["force"]), np.linalg.norm(record["end_moment"])])


def image_of(record: dict, earlier: list[dict], *, rtol: float, same: float) -> tuple[int, str] | None:
    """(k, kind) when the located point ``record`` is an image of ``earlier[k]``: the same
    kind on the same branch, energy, |force| and |end moment| equal to ``rtol`` of their
    scale; ``kind`` is "turned" where the parameters agree to ``same`` (the same state turned
    about a symmetry axis), "mirror" where they do not. Only points that are not images
    themselves are partners: the first of a family stands for it. None otherwise."""
    mine = _invariants(record)
    if mine is None:
        return None
    for k, other in enumerate(earlier):
        theirs = _invariants(other)
        if theirs is None or "image_of" in other or other["kind"] != record["kind"] or other.get("branch") != record.get("branch"):
            continue
        scale = np.maximum(np.abs(mine), np.abs(theirs)).max()
        if np.all(np.abs(mine - theirs) <= rtol * max(scale, 1e-300)):
            return k, "turned" if abs(other["parameter"] - record["parameter"]) <= same else "mirror"
    return None
