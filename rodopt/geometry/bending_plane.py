"""The basis of a rod's own bending plane about an axis: where a family of solutions is
defined up to a rotation about an axis (a held chord, a free rotation), values are compared
in it rather than in the fixed frame."""

from __future__ import annotations

import numpy as np


def bending_basis(r: np.ndarray, chord: np.ndarray, point: np.ndarray | None = None) -> np.ndarray:
    """(e_x, e_y, e_z) as columns about an axis ``chord`` through ``point`` (default r[0]), for
    node positions ``r`` (n, 3): e_z the axis, e_x toward the node farthest from it."""
    d = r - (r[0] if point is None else point)
    perp = d - np.outer(d @ chord, chord)
    ex = perp[np.argmax(np.linalg.norm(perp, axis=1))]
    ex = ex / np.linalg.norm(ex)
    return np.stack([ex, np.cross(chord, ex), chord], 1)
