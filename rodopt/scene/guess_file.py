"""A scene's ``initial_guess.from``: the node arrays of a saved solution (a run directory's
solution.npz, or a .npz file), read as part of the scene's input."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import SceneError


def read_solution(path: str | Path) -> dict[str, np.ndarray]:
    """Arrays of a saved solution: a run directory or a .npz file."""
    p = Path(path)
    if p.is_dir():
        p = p / "solution.npz"
    try:
        with np.load(p) as data:
            out = {k: data[k] for k in data.files}
    except (OSError, ValueError) as e:
        raise SceneError("initial_guess.from", f"cannot read a solution from {str(path)!r}: {e}") from None
    for key in ("s", "q"):
        if key not in out:
            raise SceneError("initial_guess.from", f"{str(path)!r} has no array {key!r}")
    return out
