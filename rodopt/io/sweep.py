"""A sweep's directory: written as it goes, so that a lost or interrupted sweep keeps its points.

    sweep.json          the scene and the settings (what --resume needs), written first
    points/0000.npz     every point: the equilibrium's arrays and the continuation state
    critical/00.npz     the shape at each located fold or bifurcation (numbered as in bifurcations.json)
    branch.csv          one row a point (rewritten after every point)
    bifurcations.json   a list of {parameter, kind, ...} (rewritten after every point)
    summary.json        status, message, counts, iterations per step (at the end)
    diagram.png         the bifurcation diagram (at the end)
    animation.*         the shapes along the branch, when the renderer is available

Each file is written under a temporary name and moved into place in one step (by
rodopt.io.rundir's atomic_bytes and atomic_json), so no file is ever half-written.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..result import jsonable
from .rundir import OutputError, atomic_bytes, atomic_json

if TYPE_CHECKING:
    from ..continuation.point import Point

STATE = "sweep.json"
POINTS = "points"
CRITICAL = "critical"
BRANCH = "branch.csv"
BIFURCATIONS = "bifurcations.json"
SUMMARY = "summary.json"
DIAGRAM = "diagram.png"


def csv_text(rows: list[dict]) -> str:
    """branch.csv's text: the header of ``columns()`` and one line a row (floats to 15 digits)."""
    from ..continuation.point import columns

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns(), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.15g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def read_rows(path: Path) -> list[dict]:
    """The rows of a saved branch.csv, with its integer columns as ints (empty where an older
    version did not write the column) and the rest as floats (NaN where empty)."""
    out = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            parsed = {}
            for k, v in row.items():
                if k == "solver":
                    parsed[k] = v
                elif k in ("index", "branch", "stable", "negative_eigenvalues", "zero_modes", "iterations",
                           "self_intersects"):
                    parsed[k] = int(v) if v != "" else None  # a column the sweep's version did not write
                else:
                    parsed[k] = float(v) if v not in ("", "nan") else float("nan")
            out.append(parsed)
    return out


class SweepWriter:
    """The sweep directory, written as the sweep goes: sweep.json first (unless resuming), then
    every point, the tables after every point, the critical shapes as they are located, and
    summary.json at the end."""
    def __init__(self, directory: Path, scene_raw: dict, settings, *, resume: bool = False):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / POINTS).mkdir(exist_ok=True)
        if not resume:
            atomic_json(self.dir / STATE, {"scene": scene_raw, "settings": asdict(settings)})

    def point(self, point: Point) -> None:
        """points/NNNN.npz of a point: its equilibrium's arrays, the NLP state (x, lam_g, p), the
        parameter, branch, arclength, step, iterations, stability and tangent."""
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

    def critical(self, index: int, point: Point) -> None:
        """The shape at the index-th located fold or bifurcation."""
        (self.dir / CRITICAL).mkdir(exist_ok=True)
        arrays = dict(point.result.equilibrium.arrays(), parameter=point.value, arclength=point.arclength,
                      negative_eigenvalues=point.negative)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
        atomic_bytes(self.dir / CRITICAL / f"{index:02d}.npz", buf.getvalue())

    def tables(self, rows: list[dict], bifurcations: list[dict]) -> None:
        """Rewrite branch.csv and bifurcations.json."""
        atomic_bytes(self.dir / BRANCH, csv_text(rows).encode())
        atomic_json(self.dir / BIFURCATIONS, bifurcations)

    def summary(self, data: dict) -> None:
        """Write summary.json."""
        atomic_json(self.dir / SUMMARY, data)


@dataclass
class SavedSweep:
    """A sweep directory read back for --resume: the scene and settings of sweep.json, the rows
    of branch.csv, the located points and the arrays of the last point."""
    scene: dict
    settings: dict
    rows: list[dict]
    bifurcations: list[dict]
    last: dict  # arrays of the last point


def read_sweep(directory: str | os.PathLike) -> SavedSweep:
    """The saved sweep in ``directory`` (raises OutputError where it is not one, or is damaged,
    or has no point to resume from)."""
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
