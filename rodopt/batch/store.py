"""A batch's directory: written as it goes, resumable, never half-written.

    batch.json        what the batch is (scene, paths, points, checks, chunking): written first
    rows.jsonl        the journal: one line per finished chunk, appended and flushed to disk
    results.csv       the table (one row per point, sorted by index), replaced atomically
    results.parquet   the same table with its dtypes
    points/00012/     a saved point: result.json and solution.npz (last_iterate.npz if it failed)
    summary.json      counts and timings (at the end)
    report.html       the table, the plots, the failures (rodopt.report.batch_report)

The journal is the record: a chunk counts as done once its line is on disk (a point's saved
files are written before its line). A killed batch leaves at worst a partial last line,
which is dropped when the batch is opened again, and tables from a moment before; running
the same batch again solves only the points whose rows are missing (and those whose status
is ``error``: a lost worker is worth another try; a point that failed to converge is not,
its failure is deterministic).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.rundir import LAST_ITERATE, RESULT, SOLUTION, OutputError, atomic_bytes, atomic_json, staged
from ..result import jsonable
from .table import ERROR, frame

if TYPE_CHECKING:
    import pandas as pd

DEFINITION = "batch.json"
JOURNAL = "rows.jsonl"
CSV = "results.csv"
PARQUET = "results.parquet"
POINTS = "points"
SUMMARY = "summary.json"
REPORT = "report.html"
FILES = (DEFINITION, JOURNAL, CSV, PARQUET, POINTS, SUMMARY, REPORT, "report.md")
TABLE_EVERY = 2.0  # seconds between rewrites of the tables while a batch runs


def point_name(index: int, n: int) -> str:
    """The directory name of point ``index`` of n under points/ (zero-padded to at least 5 digits, so
    the names sort)."""
    return f"{index:0{max(5, len(str(max(n - 1, 0))))}d}"


def _normal(data):
    """The JSON form of a definition, for comparing one with another."""
    return json.loads(json.dumps(jsonable(data), sort_keys=True))


def _differences(old: dict, new: dict) -> list[str]:
    names = {"scene": "the scene", "paths": "the parameter paths", "values": "the points (grid or samples)",
             "checks": "the checks", "chunk": "the chunk size", "warm": "the warm starts"}
    return [names.get(k, k) for k in names if old.get(k) != new.get(k)]


class Store:
    """The directory of one batch; ``rows`` are the rows already on disk, by point index."""

    def __init__(self, directory, definition: dict, *, overwrite: bool = False):
        self.dir = Path(directory)
        self.definition = _normal(definition)
        self.n = len(self.definition["values"])
        self.resumed = False
        self.rows: dict[int, dict] = {}
        self._last_tables = 0.0
        self._table_seconds = 0.0
        self._overwrite = overwrite
        self.begun = False
        self._check()
        self.rows = self._read_journal(truncate=False)

    def begin(self) -> None:
        """Make the directory ready to take rows: the definition written (a new batch), an
        earlier batch's files cleared (overwrite), a journal line cut short dropped."""
        d = self.dir
        if self._overwrite and not self.resumed and d.is_dir():
            for name in FILES:
                p = d / name
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
        d.mkdir(parents=True, exist_ok=True)
        if not self.resumed:
            atomic_bytes(d / DEFINITION, (json.dumps(self.definition, indent=1) + "\n").encode())
        self.rows = self._read_journal(truncate=True)
        self.begun = True

    # -- opening ------------------------------------------------------------------------------
    def _check(self) -> None:
        """Whether the directory can take this batch (reads only: nothing is written before
        the work can start)."""
        d = self.dir
        if d.exists() and not d.is_dir():
            raise OutputError(f"--out {d}: exists and is not a directory")
        if not (d.is_dir() and any(d.iterdir())) or self._overwrite:
            return
        existing = d / DEFINITION
        if not existing.is_file():
            raise OutputError(f"--out {d}: already holds files that are not a batch; choose another directory "
                              "or pass --overwrite")
        try:
            old = json.loads(existing.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise OutputError(f"--out {d}: {DEFINITION} cannot be read ({e}); pass --overwrite to start afresh") from None
        diff = _differences(old, self.definition)
        if diff:
            raise OutputError(f"--out {d}: holds another batch ({', '.join(diff)} differ); "
                              "run the same batch to resume it, or pass --overwrite or another directory")
        self.resumed = True

    def _read_journal(self, *, truncate: bool) -> dict[int, dict]:
        path = self.dir / JOURNAL
        rows: dict[int, dict] = {}
        if self._overwrite and not self.resumed or not path.exists():
            return rows
        good = 0
        with open(path, "rb") as f:
            data = f.read()
        for line in data.splitlines(keepends=True):
            if not line.endswith(b"\n"):
                break  # a line cut short by a kill
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                break
            for row in entry["rows"]:
                rows[int(row["index"])] = _revive(row)
            good += len(line)
        if truncate and good < len(data):
            with open(path, "r+b") as f:
                f.truncate(good)
        return {i: r for i, r in rows.items() if r.get("status") != ERROR}

    # -- writing ------------------------------------------------------------------------------
    def save_point(self, index: int, payload: tuple[dict, dict]) -> str:
        """points/NNNNN/ (result.json and the arrays), replaced in one step; its relative name."""
        result, arrays = payload
        name = f"{POINTS}/{point_name(index, self.n)}"
        (self.dir / POINTS).mkdir(exist_ok=True)
        converged = bool(result.get("variational", {}).get("converged"))
        with staged(self.dir / name) as stage:
            (stage / RESULT).write_text(json.dumps(jsonable(result), indent=1, allow_nan=False) + "\n")
            with open(stage / (SOLUTION if converged else LAST_ITERATE), "wb") as f:
                np.savez_compressed(f, **{k: np.asarray(v) for k, v in arrays.items()})
        return name

    def add(self, rows: list[dict]) -> None:
        """Append one finished chunk to the journal, on disk before this returns."""
        line = json.dumps({"rows": [_plain(r) for r in rows]}, allow_nan=True) + "\n"
        with open(self.dir / JOURNAL, "ab") as f:
            f.write(line.encode())
            f.flush()
            os.fsync(f.fileno())
        for r in rows:  # an error row stays in this run's table; opened again, its point is retried
            self.rows[int(r["index"])] = r
        # rewriting the tables costs O(rows): at most a tenth of the time goes to it
        if time.monotonic() - self._last_tables > max(TABLE_EVERY, 10 * self._table_seconds):
            self.tables()

    def table(self) -> pd.DataFrame:
        """The rows so far as the batch's DataFrame (rodopt.batch.table.frame)."""
        return frame(list(self.rows.values()), self.definition["paths"])

    def tables(self) -> pd.DataFrame:
        """results.csv and results.parquet from the rows so far, each replaced atomically."""
        t0 = time.perf_counter()
        df = self.table()
        atomic_bytes(self.dir / CSV, df.to_csv(index=False, float_format="%.17g").encode())
        import io

        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        atomic_bytes(self.dir / PARQUET, buf.getvalue())
        self._last_tables = time.monotonic()
        self._table_seconds = time.perf_counter() - t0
        return df

    def summary(self, data: dict) -> None:
        """Write summary.json (atomically)."""
        atomic_json(self.dir / SUMMARY, data)


def _plain(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, (np.floating, float)):
            out[k] = float(v)
        elif isinstance(v, (np.integer,)):
            out[k] = int(v)
        elif isinstance(v, np.bool_):
            out[k] = bool(v)
        else:
            out[k] = v
    return out


def _revive(row: dict) -> dict:
    return {k: (math.nan if v is None and k not in ("stable", "negative_eigenvalues", "iterations") else v)
            for k, v in row.items()}
