"""The points of a batch: scalars of the scene by key path, on a grid, zipped, or sampled.

A point is one value per path. Points are kept in one order (the table's), and that order
is what warm starts follow: a *line* is a run of consecutive points that differ only in the
fastest-varying path (the last one of a grid; every row of a zip or of samples), and lines
are cut into *chunks* of at most ``chunk`` consecutive points. Each chunk is solved in order,
each point from the solution of the one before, the first from the scene's own guess; the
chunks do not depend on how many processes solve them, so a batch gives the same numbers
in-process, on local workers and on a cluster.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..scene.errors import SceneError
from ..scene.paths import parse_path

DEFAULT_CHUNK = 25


@dataclass(frozen=True)
class Points:
    """``paths`` (as given) and ``values`` (n x len(paths)); ``line_of[i]`` the line of point i."""

    paths: tuple[str, ...]
    values: np.ndarray
    line_of: np.ndarray

    def __len__(self) -> int:
        return len(self.values)

    def point(self, i: int) -> dict[str, float]:
        """Point i as {key path: value}."""
        return {p: float(v) for p, v in zip(self.paths, self.values[i])}

    def chunks(self, size: int = DEFAULT_CHUNK) -> list[list[int]]:
        """Point indices in chunks: contiguous along each line, at most ``size`` long, the
        pieces of one line as even as possible."""
        if size < 1:
            raise ValueError(f"chunk size must be at least 1, got {size}")
        out: list[list[int]] = []
        for idx in _runs(self.line_of):
            pieces = math.ceil(len(idx) / size)
            out.extend(a.tolist() for a in np.array_split(np.asarray(idx), pieces))
        return out

    def corners(self) -> list[int]:
        """Indices of points worth validating before any solve: a grid's corners (the
        extremes of every path, combined), or the first and the last point."""
        n = len(self)
        if n == 0:
            return []
        picks = {0, n - 1}
        if len(self.paths) <= 4:
            lo, hi = self.values.min(0), self.values.max(0)
            for combo in itertools.product(*zip(lo, hi)):
                hit = np.flatnonzero(np.all(self.values == np.asarray(combo), axis=1))
                picks.update(hit[:1].tolist())
        return sorted(picks)


def _runs(labels: np.ndarray) -> Iterable[list[int]]:
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            yield list(range(start, i))
            start = i


def _values(path: str, values: Any, where: str) -> np.ndarray:
    arr = np.asarray(values, dtype=object).ravel() if not isinstance(values, np.ndarray) else values.ravel()
    out = []
    for v in arr:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise SceneError(where, f"{path}: expected numbers, got {v!r}")
        if not math.isfinite(float(v)):
            raise SceneError(where, f"{path}: expected finite numbers, got {v!r}")
        out.append(float(v))
    if not out:
        raise SceneError(where, f"{path}: no values")
    return np.asarray(out, float)


def _check_path(path: str, where: str) -> str:
    if not isinstance(path, str):
        raise SceneError(where, f"a key path must be a string, got {path!r}")
    try:
        parse_path(path)
    except SceneError:
        raise SceneError(where, f"{path!r} is not a key path (expected e.g. ends.end.force[0])") from None
    return path


def grid(params: Mapping[str, Sequence[float]], *, grid: bool = True, where: str = "params") -> Points:
    """Points from {path: values}: every combination (``grid=True``, the last path varying
    fastest) or the values taken together (``grid=False``: all the same length)."""
    if not params:
        raise SceneError(where, "no parameters: give at least one key path and its values")
    paths = tuple(_check_path(p, where) for p in params)
    cols = [_values(p, v, where) for p, v in params.items()]
    if grid:
        mesh = np.array(list(itertools.product(*cols)), float).reshape(-1, len(paths))
        inner = len(cols[-1])
        lines = np.arange(len(mesh)) // inner
        return Points(paths, mesh, lines)
    lengths = {len(c) for c in cols}
    if len(lengths) > 1:
        sizes = ", ".join(f"{p}: {len(c)}" for p, c in zip(paths, cols))
        raise SceneError(where, f"grid=False zips the paths, which need as many values each ({sizes})")
    return Points(paths, np.column_stack(cols), np.zeros(len(cols[0]), int))


def samples(table: Any, *, where: str = "samples") -> Points:
    """Points from the rows of a table (a pandas DataFrame, or {path: column}); one line."""
    columns = list(table.keys()) if not hasattr(table, "columns") else list(table.columns)
    if not columns:
        raise SceneError(where, "no columns: each column is a key path, each row a point")
    if len(table[columns[0]]) == 0:
        raise SceneError(where, "no rows")
    paths = tuple(_check_path(str(c), where) for c in columns)
    cols = [_values(str(c), np.asarray(table[c]), where) for c in columns]
    return Points(paths, np.column_stack(cols), np.zeros(len(cols[0]), int))


def combine(outer: Points | None, inner: Points | None) -> Points:
    """Every point of ``outer`` with every point of ``inner`` (inner fastest; lines follow
    inner's lines within each outer point)."""
    if outer is None or inner is None:
        found = outer or inner
        if found is None:
            raise SceneError("params", "no points: give parameters with values, or samples")
        return found
    clash = set(outer.paths) & set(inner.paths)
    if clash:
        raise SceneError("samples", f"{', '.join(sorted(clash))} given both as samples and on the grid")
    n, m = len(outer), len(inner)
    values = np.hstack([np.repeat(outer.values, m, axis=0), np.tile(inner.values, (n, 1))])
    lines = np.repeat(np.arange(n), m) * (int(inner.line_of.max()) + 1) + np.tile(inner.line_of, n)
    return Points(outer.paths + inner.paths, values, lines)


def parse_axis(text: str) -> tuple[str, np.ndarray]:
    """``PATH=START:STOP:NUM`` (NUM values, both ends included) or ``PATH=V1,V2,...``."""
    where = "--grid"
    path, sep, spec = text.partition("=")
    path = path.strip()
    if not sep or not path or not spec.strip():
        raise SceneError(where, f"expected PATH=START:STOP:NUM or PATH=V1,V2,..., got {text!r}")
    _check_path(path, where)
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, num = float(parts[0]), float(parts[1]), parts[2].strip()
            if not num.isdigit() or int(num) < 1:
                raise SceneError(where, f"{path}: NUM must be a whole number >= 1, got {parts[2]!r}")
            values = np.linspace(start, stop, int(num))
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise SceneError(where, f"{path}: expected START:STOP:NUM or V1,V2,... of numbers, got {spec!r}") from None
    if not np.all(np.isfinite(values)):
        raise SceneError(where, f"{path}: expected finite numbers, got {spec!r}")
    return path, values
