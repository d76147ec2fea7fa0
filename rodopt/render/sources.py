"""Solutions to draw, from memory or from disk: run directories, solution .npz files, and
directories of them (a sequence)."""

from __future__ import annotations

import json
import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from ..io.rundir import LAST_ITERATE, RESULT, SOLUTION, OutputError

if TYPE_CHECKING:
    import os
    from collections.abc import Iterable

log = logging.getLogger("rodopt.render")


@dataclass(frozen=True)
class Source:
    """A solution to draw: the equilibrium, the run directory it came from, the scene and
    result.json found beside it, and whether it is a converged solution."""
    equilibrium: Equilibrium
    directory: Path | None = None  # where the solution lives (its run directory)
    scene: object | None = None  # the Scene, when result.json beside the arrays has it
    result: dict | None = None  # that result.json
    converged: bool = True


def equilibrium_from_arrays(arrays: dict, *, method: str = "variational", energy: float = float("nan")) -> Equilibrium:
    """An Equilibrium from saved arrays (solution.npz's ``s, r, q, u, m, force``, ``nu`` when
    there; other arrays become extras). Raises OutputError naming a missing array."""
    for key in ("s", "r", "q", "u", "m", "force"):
        if key not in arrays:
            raise OutputError(f"the arrays have no {key!r}: not a rodopt solution")
    return Equilibrium.from_arrays(arrays, method, energy)


def _read_npz(path: Path) -> dict:
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as e:
        raise OutputError(f"{path}: cannot read a solution ({e})") from None


def _read_result(directory: Path) -> tuple[dict | None, object | None]:
    path = directory / RESULT
    if not path.is_file():
        return None, None
    try:
        result = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise OutputError(f"{path}: cannot read ({e})") from None
    scene = None
    if isinstance(result.get("scene_input"), dict):
        from ..scene.build import build_scene
        from ..scene.errors import SceneError

        try:
            scene = build_scene(result["scene_input"])
        except SceneError as e:  # written by another version, say: draw without the end marks
            log.warning("%s: its scene_input is not a valid scene here (%s); drawing without the supports", path, e)
    return result, scene


SWEEP_STATE = "sweep.json"  # rodopt.io.sweep.STATE (not imported: the core of a sweep is not needed here)


def _sweep_scene(npz: Path, arrays: dict):
    """The scene of a sweep's point (points/NNNN.npz, critical/NN.npz): the sweep's scene
    (sweep.json in the directory above) with the swept scalar at the point's value."""
    state = npz.parent.parent / SWEEP_STATE
    if not state.is_file() or "parameter" not in arrays:
        return None
    from ..scene.build import build_scene
    from ..scene.errors import SceneError

    try:
        saved = json.loads(state.read_text())
        scene = build_scene(saved["scene"])
        return scene.replace(saved["settings"]["param"], float(arrays["parameter"]))
    except (OSError, json.JSONDecodeError, KeyError, TypeError, SceneError) as e:
        log.warning("%s: its sweep's scene cannot be read (%s); drawing without the supports", npz, e)
        return None


def read_source(path: str | Path) -> Source:
    """A run directory (solution.npz, else last_iterate.npz) or one .npz file; result.json
    beside it, when there, supplies the scene (for the end marks) and the energy; a point of
    a sweep takes the sweep's scene at its parameter value."""
    path = Path(path)
    if path.is_dir():
        npz = path / SOLUTION if (path / SOLUTION).is_file() else path / LAST_ITERATE
        if not npz.is_file():
            raise OutputError(f"{path}: holds neither {SOLUTION} nor {LAST_ITERATE}")
    elif path.is_file():
        npz = path
    else:
        raise OutputError(f"{path}: no such file or directory")
    directory = npz.parent
    result, scene = _read_result(directory)
    method = "hamiltonian" if "hamiltonian" in npz.stem else "variational"
    section = (result or {}).get(method) or {}
    # "unconfirmed" (exit 5) is a converged solve whose answer no check backs: drawn as a solution
    converged = npz.name != LAST_ITERATE and (result or {}).get("status", "converged") in ("converged", "unconfirmed")
    arrays = _read_npz(npz)
    if result is None:
        scene = _sweep_scene(npz, arrays)
    eq = equilibrium_from_arrays(arrays, method=method, energy=section.get("energy", float("nan")) or float("nan"))
    return Source(eq, directory, scene, result, converged)


def _natural(path: Path):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def sequence_paths(directory: Path) -> list[Path]:
    """The solutions of a sequence directory: its .npz files, else its subdirectories' solution.npz,
    in natural order (step-2 before step-10)."""
    files = sorted((p for p in directory.glob("*.npz") if p.name != LAST_ITERATE), key=_natural)
    if not files:
        files = sorted(directory.glob(f"*/{SOLUTION}"), key=_natural)
    return files


def solutions(items: Equilibrium | str | os.PathLike | Iterable[Equilibrium | str | os.PathLike]) -> list[Source]:
    """Sources of Equilibrium objects, files and directories; a directory that is not a run
    directory is a sequence."""
    if isinstance(items, (str, Path, Equilibrium)):
        items = [items]
    out = []
    for item in items:
        if isinstance(item, Equilibrium):
            out.append(Source(item))
            continue
        p = Path(item)
        if (p / SWEEP_STATE).is_file() and (p / "points").is_dir():  # a sweep directory: its points
            p = p / "points"
        if p.is_dir() and not (p / SOLUTION).is_file() and not (p / LAST_ITERATE).is_file():
            found = sequence_paths(p)
            if not found:
                raise OutputError(f"{p}: holds no solution (.npz files, or run directories with {SOLUTION})")
            out += [read_source(f) for f in found]
        else:
            out.append(read_source(p))
    return out
