"""A sweep's directory: written as it goes, so that a lost or interrupted sweep keeps its points.

    sweep.json          the scene and the settings (what --resume needs), written first
    points/0000.npz     every point: the equilibrium's arrays and the continuation state
    branch.csv          one row a point (rewritten after every point)
    bifurcations.json   a list of {parameter, kind, ...} (rewritten after every point)
    summary.json        status, message, counts, iterations per step (at the end)
    diagram.png         the bifurcation diagram (at the end)
    animation.*         the shapes along the branch, when the renderer is available

Each file is written under a temporary name and moved into place in one step (the
convention of rodopt.io.rundir), so no file is ever half-written.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..continuation.point import Point, columns
from ..result import jsonable
from .rundir import OutputError

STATE = "sweep.json"
POINTS = "points"
BRANCH = "branch.csv"
BIFURCATIONS = "bifurcations.json"
SUMMARY = "summary.json"
DIAGRAM = "diagram.png"


def atomic_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)  # mkstemp's 0600 is for the temporary name only
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_json(path: Path, data) -> None:
    atomic_bytes(path, (json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n").encode())


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns(), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.15g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def read_rows(path: Path) -> list[dict]:
    out = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            parsed = {}
            for k, v in row.items():
                if k == "solver":
                    parsed[k] = v
                elif k in ("index", "branch", "stable", "negative_eigenvalues", "zero_modes", "iterations"):
                    parsed[k] = int(v)
                else:
                    parsed[k] = float(v) if v not in ("", "nan") else float("nan")
            out.append(parsed)
    return out


class SweepWriter:
    def __init__(self, directory: Path, scene_raw: dict, settings, *, resume: bool = False):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / POINTS).mkdir(exist_ok=True)
        if not resume:
            atomic_json(self.dir / STATE, {"scene": scene_raw, "settings": asdict(settings)})

    def point(self, point: Point) -> None:
        arrays = dict(point.result.equilibrium.arrays())
        arrays.update(x=point.x, lam_g=point.lam, p=point.result.p, parameter=point.value, branch=point.branch,
                      index=point.index, arclength=point.arclength, step=point.step, iterations=point.iterations,
                      negative_eigenvalues=point.negative,
                      stability=json.dumps(jsonable(point.result.stability.to_dict())))
        if point.tangent is not None:
            arrays.update(tangent_x=point.tangent.x, tangent_lam=point.tangent.lam, tangent_v=point.tangent.v)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
        atomic_bytes(self.dir / POINTS / f"{point.index:04d}.npz", buf.getvalue())

    def tables(self, rows: list[dict], bifurcations: list[dict]) -> None:
        atomic_bytes(self.dir / BRANCH, csv_text(rows).encode())
        atomic_json(self.dir / BIFURCATIONS, bifurcations)

    def summary(self, data: dict) -> None:
        atomic_json(self.dir / SUMMARY, data)


@dataclass
class SavedSweep:
    scene: dict
    settings: dict
    rows: list[dict]
    bifurcations: list[dict]
    last: dict  # arrays of the last point


def read_sweep(directory) -> SavedSweep:
    d = Path(directory)
    try:
        state = json.loads((d / STATE).read_text())
        rows = read_rows(d / BRANCH)
        bifurcations = json.loads((d / BIFURCATIONS).read_text()) if (d / BIFURCATIONS).exists() else []
    except (OSError, json.JSONDecodeError, ValueError, KeyError) as e:
        raise OutputError(f"--resume {d}: not a sweep directory, or damaged ({e})") from None
    if not rows:
        raise OutputError(f"--resume {d}: the sweep has no points to resume from")
    last_file = d / POINTS / f"{rows[-1]['index']:04d}.npz"
    try:
        with np.load(last_file) as data:
            last = {k: data[k] for k in data.files}
    except OSError as e:
        raise OutputError(f"--resume {d}: cannot read {last_file.name} ({e})") from None
    return SavedSweep(state["scene"], state["settings"], rows, bifurcations, last)
