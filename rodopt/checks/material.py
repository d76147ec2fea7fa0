"""K(s) and u^(s) at the points of a sampled equilibrium (right limits at a jump)."""

from __future__ import annotations

import numpy as np

from ..scene.schema import Rod


def at(rod: Rod, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(s, float)
    return rod.stiffness.sample(s), rod.intrinsic_strains.sample(s)
