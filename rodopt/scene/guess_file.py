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
    where = "initial_guess.from"
    missing = [key for key in ("s", "q") if key not in out]
    if missing:
        raise SceneError(where, f"{str(path)!r} has no array {' or '.join(map(repr, missing))} (a guess needs s, the "
                         f"arc lengths of the nodes, and q, their Euler parameters, shape (len(s), 4); it has "
                         f"{', '.join(sorted(out)) or 'no arrays'})")
    s, q = np.asarray(out["s"]), np.asarray(out["q"])
    if s.ndim != 1 or len(s) < 2 or not np.issubdtype(s.dtype, np.number):
        raise SceneError(where, f"{str(path)!r}: s must be a list of at least 2 arc lengths, got shape {s.shape}")
    if q.shape != (len(s), 4) or not np.issubdtype(q.dtype, np.number):
        raise SceneError(where, f"{str(path)!r}: q must have shape ({len(s)}, 4) (one quaternion per s), got {q.shape}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(q))):
        raise SceneError(where, f"{str(path)!r}: s and q must be finite")
    if not np.all(np.diff(s) > 0):
        raise SceneError(where, f"{str(path)!r}: s must increase from node to node")
    if np.any(np.linalg.norm(q, axis=1) == 0):
        raise SceneError(where, f"{str(path)!r}: q has a zero quaternion")
    return out
