"""Measured data to fit an equilibrium to: points along the rod and quantities at its ends.

Points: a CSV with the columns ``s, x, y, z`` (``s`` the arc length where the point was
measured) or ``x, y, z`` (then the closest point of the rod counts), optionally a ``weight``
column; a header row names the columns, without one 3 columns are x, y, z and 4 are s, x,
y, z. End quantities, and the points by file or inline, in a small YAML:

    points: shape.csv                 # relative to this file; or inline rows [[s, x, y, z], ...]
    end:                              # any of these, each optional
      position: [0.49, 0.0, 0.81]     # r(L)
      frame: {quaternion: [0, 0.42, 0, 0.91]}   # q(L); or {axis, angle}, or identity
      force: [2.0, 0.0, 0.0]          # n
      start_moment: [0, 0.8, 0]       # m(0), fixed frame
      end_moment: [0, 0, 0]           # m(L)
    weights: {points: 1.0, position: 1.0, frame: 1.0, force: 1.0, start_moment: 1.0, end_moment: 1.0}

The least squares minimises sum_i weight_i |residual_i|^2 (points: the distance to the
model's point, lengths; frame: the rotation vector between the frames, radians; the rest in
their own units), so a weight is one over a measurement's variance where those are known.
Every problem is one line naming the file, row or key (DataError), found before any solve.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scene.errors import SceneError

END_KEYS = ("position", "frame", "force", "start_moment", "end_moment")
WEIGHT_KEYS = ("points",) + END_KEYS
COLUMNS = ("s", "x", "y", "z", "weight")


class DataError(SceneError):
    """Bad fit data: one line, exit status 2 on the command line."""


@dataclass(frozen=True)
class FitData:
    """Points (n, 3), their arc lengths (n,) with NaN where not measured, point weights, and
    measured end quantities (3-vectors; ``frame`` a unit quaternion) with their weights."""

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    point_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    end: dict = field(default_factory=dict)
    weights: dict = field(default_factory=dict)
    source: str = "<data>"

    @property
    def with_s(self) -> np.ndarray:
        """Which points were measured at a given s (the others are matched to their closest point)."""
        return np.isfinite(self.s)

    @property
    def measurements(self) -> int:
        """Independent measured numbers: 3 per point at a known s, 2 per closest-point one (its
        distance along the rod is not a measurement), 3 per end quantity."""
        return int(3 * np.count_nonzero(self.with_s) + 2 * np.count_nonzero(~self.with_s) + 3 * len(self.end))

    def summary(self) -> dict:
        """The data in fit.json: its source, the points (how many at a measured s), the end
        quantities, the weights and the number of measured numbers."""
        return {"source": self.source, "points": int(len(self.points)),
                "points_with_s": int(np.count_nonzero(self.with_s)), "end": sorted(self.end),
                "weights": {"points": "per point" if len(set(self.point_weights.tolist())) > 1 else
                            (float(self.point_weights[0]) if len(self.point_weights) else None),
                            **{k: float(self.weights.get(k, 1.0)) for k in self.end}},
                "measurements": self.measurements}

    def check(self, length: float, free: int, *, key: str = "--data") -> None:
        """Refuse data that cannot determine ``free`` numbers of a rod of this length."""
        if len(self.points) == 0 and not self.end:
            raise DataError(key, f"{self.source}: no points and no end quantities: nothing to fit")
        tol = 1e-12 * length
        bad = np.flatnonzero(self.with_s & ((self.s < -tol) | (self.s > length + tol)))
        if bad.size:
            i = int(bad[0])
            raise DataError(key, f"{self.source}: point {i + 1} has s = {self.s[i]:g}, outside the rod [0, {length:g}]")
        if self.measurements < free:
            raise DataError(key, f"{self.source}: {self.measurements} measured numbers ({len(self.points)} points, "
                                 f"{len(self.end)} end quantities) cannot determine {free} free numbers")


def _number(v, where: str, source: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        try:
            v = float(str(v).strip())
        except ValueError:
            raise DataError("--data", f"{source}: {where}: expected a number, got {str(v)!r}") from None
    v = float(v)
    if not math.isfinite(v):
        raise DataError("--data", f"{source}: {where}: expected a finite number, got {v}")
    return v


def _rows_to_points(rows: list[list], names: list[str] | None, source: str):
    """Validated columns from table rows (strings or numbers)."""
    if names is None:
        width = len(rows[0]) if rows else 0
        if width not in (3, 4):
            raise DataError("--data", f"{source}: expected 3 columns (x, y, z) or 4 (s, x, y, z) without a header, "
                                      f"got {width}")
        names = ["x", "y", "z"] if width == 3 else ["s", "x", "y", "z"]
    unknown = [n for n in names if n not in COLUMNS]
    if unknown:
        raise DataError("--data", f"{source}: unknown column {unknown[0]!r}: expected s, x, y, z (s and weight optional)")
    if len(set(names)) != len(names):
        raise DataError("--data", f"{source}: a column is named twice")
    missing = [n for n in "xyz" if n not in names]
    if missing:
        raise DataError("--data", f"{source}: column {missing[0]!r} is missing")
    table = np.empty((len(rows), len(names)))
    for i, row in enumerate(rows):
        if len(row) != len(names):
            raise DataError("--data", f"{source}: row {i + 1}: expected {len(names)} values, got {len(row)}")
        for j, v in enumerate(row):
            table[i, j] = _number(v, f"row {i + 1}, column {names[j]}", source)
    col = {n: table[:, j] for j, n in enumerate(names)}
    s = col.get("s", np.full(len(rows), np.nan))
    w = col.get("weight", np.ones(len(rows)))
    if np.any(w < 0):
        raise DataError("--data", f"{source}: row {int(np.flatnonzero(w < 0)[0]) + 1}: a weight must not be negative")
    return np.column_stack([col["x"], col["y"], col["z"]]), s, w


def read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, points, weights) of a CSV file of points (columns s, x, y, z or x, y, z, an optional
    weight; s NaN where not given); DataError naming the file and row otherwise."""
    source = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise DataError("--data", f"{source}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise DataError("--data", f"{source}: not a text file") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.reader(lines, skipinitialspace=True))
    if not rows:
        raise DataError("--data", f"{source}: no rows")
    names = None
    try:
        [float(v) for v in rows[0]]
    except ValueError:
        names = [v.strip().lower() for v in rows[0]]
        rows = rows[1:]
    if not rows:
        raise DataError("--data", f"{source}: a header but no rows")
    return _rows_to_points(rows, names, source)


def _vector(v, where: str, source: str, n: int = 3) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise DataError("--data", f"{source}: {where}: expected a list of {n} numbers, got {v!r}")
    return np.array([_number(x, f"{where}[{i}]", source) for i, x in enumerate(v)])


def _frame(v, source: str) -> np.ndarray:
    from ..scene.schema import _rotation

    try:
        spec = _rotation(v)
    except ValueError as e:
        raise DataError("--data", f"{source}: end.frame: {e}") from None
    if spec is None:
        raise DataError("--data", f"{source}: end.frame: expected identity, {{axis, angle}} or {{quaternion}}")
    return np.asarray(spec["quaternion"], float)


def from_mapping(data: dict, *, source: str = "<data>", base: Path | None = None) -> FitData:
    """FitData from the YAML structure (points as a file name or inline rows)."""
    if not isinstance(data, dict):
        raise DataError("--data", f"{source}: expected a mapping with points, end and weights")
    unknown = sorted(set(data) - {"points", "end", "weights"})
    if unknown:
        raise DataError("--data", f"{source}: unknown key {unknown[0]!r}: expected points, end, weights")
    points, s, w = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    spec = data.get("points")
    if isinstance(spec, str):
        path = Path(spec)
        if base is not None and not path.is_absolute():
            path = base / path
        points, s, w = read_csv(path)
    elif isinstance(spec, (list, tuple)):
        if not spec:
            raise DataError("--data", f"{source}: points: an empty list")
        rows = [r if isinstance(r, (list, tuple)) else [r] for r in spec]
        points, s, w = _rows_to_points(rows, None, f"{source}: points")
    elif spec is not None:
        raise DataError("--data", f"{source}: points: expected a CSV file name or a list of rows")
    end = {}
    ends = data.get("end") or {}
    if not isinstance(ends, dict):
        raise DataError("--data", f"{source}: end: expected a mapping of {', '.join(END_KEYS)}")
    for k, v in ends.items():
        if k not in END_KEYS:
            raise DataError("--data", f"{source}: end.{k}: unknown quantity; expected one of {', '.join(END_KEYS)}")
        end[k] = _frame(v, source) if k == "frame" else _vector(v, f"end.{k}", source)
    weights = data.get("weights") or {}
    if not isinstance(weights, dict):
        raise DataError("--data", f"{source}: weights: expected a mapping of {', '.join(WEIGHT_KEYS)}")
    clean = {}
    for k, v in weights.items():
        if k not in WEIGHT_KEYS:
            raise DataError("--data", f"{source}: weights.{k}: unknown; expected one of {', '.join(WEIGHT_KEYS)}")
        clean[k] = _number(v, f"weights.{k}", source)
        if clean[k] < 0:
            raise DataError("--data", f"{source}: weights.{k}: must not be negative")
    w = w * clean.get("points", 1.0)
    return FitData(points=points, s=s, point_weights=w, end=end, weights=clean, source=source)


def load_data(source: FitData | str | os.PathLike | dict | np.ndarray) -> FitData:
    """FitData from a CSV or YAML path, a mapping, an array of points ((n, 3): x, y, z;
    (n, 4): s, x, y, z), or FitData itself."""
    if isinstance(source, FitData):
        return source
    if isinstance(source, dict):
        return from_mapping(source)
    if isinstance(source, np.ndarray) or (isinstance(source, (list, tuple)) and source and
                                          isinstance(source[0], (list, tuple, np.ndarray))):
        rows = np.asarray(source, float).tolist()
        points, s, w = _rows_to_points(rows, None, "<points>")
        return FitData(points=points, s=s, point_weights=w, source="<points>")
    if not isinstance(source, (str, os.PathLike)):
        raise DataError("--data", f"expected a CSV or YAML file, a mapping or an array of points, got {type(source).__name__}")
    path = Path(source)
    if path.suffix.lower() in (".yaml", ".yml"):
        from ..scene.loader import read_yaml

        try:
            text = path.read_text()
        except OSError as e:
            raise DataError("--data", f"{path}: cannot read ({e.strerror or e})") from None
        try:
            data, _ = read_yaml(text, str(path))
        except SceneError as e:
            raise DataError("--data", str(e)) from None
        return from_mapping(data, source=str(path), base=path.parent)
    points, s, w = read_csv(path)
    return FitData(points=points, s=s, point_weights=w, source=str(path))
