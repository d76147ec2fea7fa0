"""The load f(s) at the points of a sampled equilibrium (the material: rodopt.constitutive)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..scene.loads import LoadModel


def load_at(loads: LoadModel | None, s: np.ndarray) -> np.ndarray:
    """f at the samples (len(s), 3), zero without loads: the left limit at a jump (a sample on
    an interval node is the state where that interval ends), the right limit at s = 0."""
    s = np.asarray(s, float)
    if loads is None or not loads.active:
        return np.zeros((len(s), 3))
    f = loads.density(s, side="left")
    f[s <= s[0]] = loads.density(s[s <= s[0]], side="right")
    return f
