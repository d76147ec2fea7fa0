"""Run directories: written under a temporary name and moved into place in one step, so an
interrupted run never leaves half-written files and never touches an earlier run silently.
A single file is written the same way (``atomic_bytes``, ``atomic_json``): a run's result.json
rewritten after its pictures, a report, a sweep's and a batch's files as they go."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..result import jsonable

if TYPE_CHECKING:
    from collections.abc import Iterator

    from ..result import Result

RESULT = "result.json"
SOLUTION = "solution.npz"
LAST_ITERATE = "last_iterate.npz"


class OutputError(ValueError):
    """An output directory that cannot be used as asked."""


def holds_run(path: Path) -> bool:
    """Whether ``path`` is a directory with something in it (an earlier run)."""
    return path.is_dir() and any(path.iterdir())


def choose_output(out: str | os.PathLike | None, scene_name: str, *, overwrite: bool) -> Path:
    """The directory a run will be written to, decided before any work is done.

    An explicit directory that already holds files is refused unless overwrite is set; the
    default, runs/<scene>, moves on to runs/<scene>-2, -3, ... instead of replacing anything.
    """
    if out is not None:
        path = Path(out)
        if path.exists() and not path.is_dir():
            raise OutputError(f"--out {path}: exists and is not a directory")
        if holds_run(path) and not overwrite:
            raise OutputError(f"--out {path}: already holds files (an earlier run?); pass --overwrite or choose another directory")
        return path
    base = Path("runs") / _safe(scene_name)
    path, k = base, 1
    while holds_run(path):
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    return path


def _safe(name: str) -> str:
    keep = "".join(c if c.isalnum() or c in "-_." else "-" for c in name).strip(".-")
    return keep or "scene"


def current_umask() -> int:
    """The process umask (the mode bits new files and directories do not get)."""
    mask = os.umask(0o022)  # reading the umask means setting it: put it straight back
    os.umask(mask)
    return mask


def atomic_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` under a temporary name in the same directory and move it into
    place in one step (the file gets the umask's mode): never half-written."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp's 0600 is for the temporary name only
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_json(path: Path, data: object) -> None:
    """``data`` as JSON (arrays as lists, NaN and infinities as null), written atomically."""
    atomic_bytes(path, (json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n").encode())


@contextlib.contextmanager
def staged(path: Path) -> Iterator[Path]:
    """Yield a temporary sibling directory; on success it replaces ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
    os.chmod(stage, 0o777 & ~current_umask())  # mkdtemp's 0700 is for the temporary name: the run gets mkdir's mode
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        os.replace(path, old)
    os.replace(stage, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_json(path: Path, data: dict) -> None:
    """``data`` as indented JSON (no NaN: result.to_dict has turned them into null)."""
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_arrays(path: Path, arrays: dict) -> None:
    """The arrays as one compressed .npz file."""
    with open(path, "wb") as f:
        np.savez_compressed(f, **{k: np.asarray(v) for k, v in arrays.items()})


def write_result(stage: Path, result: Result) -> None:
    """result.json and the node arrays (solution.npz and along.csv, or last_iterate.npz and
    last_iterate_along.csv when it failed)."""
    from .along import write_along

    write_json(stage / RESULT, result.to_dict())
    arrays = result.equilibrium.arrays()
    write_arrays(stage / (SOLUTION if result.converged else LAST_ITERATE), arrays)
    write_along(stage, result)


def read_result(directory: str | os.PathLike) -> dict:
    """result.json of a run directory; OutputError where it cannot be read or is not JSON."""
    path = Path(directory) / RESULT
    try:
        return json.loads(path.read_text())
    except OSError as e:
        raise OutputError(f"{path}: cannot read ({e.strerror or e})") from None
    except json.JSONDecodeError as e:
        raise OutputError(f"{path}: not valid JSON ({e.msg}, line {e.lineno})") from None
