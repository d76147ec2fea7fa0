"""``solve_many``: many solves of one scene, in-process or on Dask workers, as one table."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..scene.errors import SceneError
from ..scene.schema import Scene
from .checks import Checks
from .chunk import SAVE, Outcome, Spec, payload_of, scene_at, solve_chunk
from ..cluster import IN_PROCESS, cluster, map_unordered
from .points import DEFAULT_CHUNK, Points, combine, grid as grid_points, samples as sample_points
from .saved import Results
from .table import ERROR, INVALID, empty_row, frame


@dataclass
class Progress:
    """What a progress display needs, after every point (in-process) or chunk (workers)."""

    done: int  # points with a row, this run and earlier ones
    total: int
    failed: int  # rows that did not converge (status neither converged nor unconfirmed)
    elapsed: float  # seconds since this run started solving
    solved_now: int  # points solved in this run
    remaining: int
    unconfirmed: int = 0  # rows that converged with an answer no independent check backs

    @property
    def eta(self) -> float | None:
        """Seconds left at this run's rate so far (None before the first point)."""
        if self.solved_now == 0:
            return None
        return self.elapsed / self.solved_now * self.remaining


@dataclass
class Batch:
    """The outcome of ``solve_many``: ``table`` (one row per point), ``results`` (the Result
    of each point where kept, loaded lazily from disk where it was written there), ``failed``
    (the rows whose status is not ``converged``)."""

    table: Any  # pandas.DataFrame
    results: Results
    points: Points
    checks: Checks
    seconds: float
    workers: list[str]
    directory: Path | None = None
    resumed: int = 0  # rows found on disk (done by an earlier run)
    completed: bool = True
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> Any:
        """The rows of the table whose status is not ``converged``."""
        return self.table[self.table["status"] != "converged"]

    def counts(self) -> dict[str, int]:
        """How many rows have each status."""
        return {str(k): int(v) for k, v in self.table["status"].value_counts(sort=False).items()}

    def cross_checks(self) -> dict[str, int]:
        """How many rows have each cross-check verdict (the points where it ran)."""
        col = self.table["cross_check"]
        return {str(k): int(v) for k, v in col[col != "not run"].value_counts(sort=False).items()}

    def summary(self) -> dict:
        """summary.json: the status and headline, the counts of statuses and verdicts, what ran where,
        the paths, timings, workers, whether it completed, and notes."""
        return {
            "status": self.status,
            "message": self.headline(),
            "points": len(self.table),
            "statuses": self.counts(),
            "cross_checks": self.cross_checks(),
            "checks": self.checks.describe(),
            "paths": list(self.points.paths),
            "seconds": self.seconds,
            "resumed_points": self.resumed,
            "workers": self.workers,
            "completed": self.completed,
            "notes": self.notes,
        }

    @property
    def status(self) -> str:
        """converged where every point converged, interrupted where the batch stopped early,
        unconfirmed where the only other status is unconfirmed, else failed."""
        if not self.completed:
            return "interrupted"
        counts = self.counts()
        if set(counts) <= {"converged"}:
            return "converged"
        if any(k not in ("converged", "unconfirmed") for k in counts):
            return "failed"
        return "unconfirmed"

    def headline(self) -> str:
        """The first line of the summary: how many points converged, the other statuses and the cross-
        check verdicts."""
        n = len(self.points)
        counts = self.counts()
        ok = counts.get("converged", 0)
        parts = [f"{v} {k}" for k, v in sorted(counts.items()) if k != "converged"]
        head = {"converged": f"all {n} points converged", "interrupted": f"interrupted: {len(self.table)} of {n} points done"}
        text = head.get(self.status, f"{ok} of {n} points converged, " + ", ".join(parts))
        cc = self.cross_checks()
        if cc:
            text += "; cross-check: " + ", ".join(f"{v} {k}" for k, v in sorted(cc.items()))
        if self.status != "converged" and self.status != "interrupted":
            text += " (see the status and message columns)"
        return text

    def __repr__(self) -> str:
        where = f", in {self.directory}" if self.directory is not None else ""
        return f"<Batch of {len(self.points)} points over {', '.join(self.points.paths)}: {self.headline()}{where}>"


def _tally(status: str) -> str:
    """Which count of the progress a row adds to: converged, unconfirmed, or failed (any other status)."""
    return status if status in ("converged", "unconfirmed") else "failed"


def _points(scene: Scene, params, samples, grid: bool) -> Points:
    from ..continuation.parameter import parameter_value

    g = grid_points(params, grid=grid) if params else None
    s = sample_points(samples) if samples is not None else None
    points = combine(s, g)
    for path in points.paths:
        parameter_value(scene, path, key="samples" if s is not None and path in s.paths else "params")
    return points


def validate_corners(scene: Scene, points: Points) -> None:
    """Refuse a batch whose range leaves the valid scenes, before any solve: the scene at the
    grid's corners (or the first and last point) must validate."""
    for i in points.corners():
        try:
            scene_at(scene.raw, points.paths, points.values[i])
        except SceneError as e:
            at = ", ".join(f"{p} = {v:.12g}" for p, v in points.point(i).items())
            hint = "; a batch that varies what reference: pins needs the scene without it" if e.path.startswith(
                "reference") else ""
            raise SceneError(e.path, f"{e.message} (at point {i}: {at}){hint}") from None


def definition(scene: Scene, points: Points, checks: Checks, chunk: int, warm: bool) -> dict:
    """batch.json: the scene, the paths and every point's values, the checks, the chunk size and warm
    starts (what a resumed batch must match)."""
    return {"scene": scene.raw, "paths": list(points.paths), "values": points.values.tolist(),
            "checks": checks.to_dict(), "chunk": int(chunk), "warm": bool(warm)}


def _pending(chunks: list[list[int]], done) -> list[list[int]]:
    """The chunks still to solve: the points of each without a row, in contiguous runs."""
    out = []
    for c in chunks:
        run: list[int] = []
        for i in c:
            if i in done:
                if run:
                    out.append(run)
                run = []
            else:
                run.append(i)
        if run:
            out.append(run)
    return out


def _error_rows(points: Points, indices, exc: BaseException, worker: str = "") -> list[Outcome]:
    out = []
    for i in indices:
        row = empty_row(int(i), points.point(int(i)))
        row.update(status=ERROR, message=f"the chunk was lost: {type(exc).__name__}: {exc}".splitlines()[0],
                   worker=worker)
        out.append(Outcome(int(i), row))
    return out


def solve_many(
    scene: Scene | str | os.PathLike,
    params: Mapping[str, Any] | None = None,
    *,
    samples: Any = None,
    grid: bool = True,
    checks: str | dict | Checks = "auto",
    client: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | os.PathLike | None = None,
    save: str = "all",
    chunk: int = DEFAULT_CHUNK,
    warm: bool = True,
    overwrite: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> Batch:
    """Solve a scene at many points and gather one row per point.

    ``params``: ``{key path: values}``; several paths make a grid (every combination, the
    last path varying fastest; ``grid=False`` zips them). ``samples``: a DataFrame (or
    ``{path: column}``) whose rows are points; with ``params`` too, every sample is combined
    with every grid point. Points are solved in chunks of at most ``chunk`` consecutive
    points along the fastest path, each from the solution of the one before (``warm``), the
    problem built once per layout and process; a warm start that fails is retried from the
    scene's own guess.

    ``checks``: what runs per point (``rodopt.batch.checks``): ``"all"``, ``"label"``
    (answer and stability label by inertia), ``"none"``, ``"auto"`` (label everywhere, all
    checks at five points spread over the batch), or ``{"level": ..., "cross_check": k or
    indices}``.

    Where: in this process (the default; Dask is not imported), ``workers=N`` (a
    LocalCluster of N single-threaded processes, shut down at the end), ``scheduler=
    "tcp://HOST:PORT"`` or ``client=`` (an existing cluster). The numbers do not depend on
    which: chunks are the same everywhere.

    ``out``: a directory for the batch (``rodopt.batch.store``): the table as results.csv
    and results.parquet, each kept point under points/, resumable (the same call again
    solves only the points without a row; ``overwrite=True`` starts afresh). ``save``:
    which points keep their Result (``all``, ``failed``, ``none``): in memory without
    ``out``, on disk with it. A point that fails is a row with its status (``failed``:
    not converged; ``invalid``: the schema refuses its values; ``error``: an exception or a
    lost worker), never the end of the batch. Raises SceneError for bad input, before any
    solve.
    """
    from ..scene.loader import load_scene

    t_start = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if save not in SAVE:
        raise SceneError("save", f"expected one of {', '.join(SAVE)}, got {save!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise SceneError("chunk", f"expected a whole number >= 1, got {chunk!r}")
    points = _points(scene, params, samples, grid)
    checks = Checks.of(checks)
    full = frozenset(checks.full_points(len(points)))
    validate_corners(scene, points)
    spec = Spec(scene=scene.raw, paths=points.paths, checks=checks, full=full, save=save, warm=warm)
    chunks = points.chunks(int(chunk))

    store = None
    if out is not None:
        from .store import Store

        store = Store(out, definition(scene, points, checks, int(chunk), warm), overwrite=overwrite)
    rows: dict[int, dict] = dict(store.rows) if store is not None else {}
    resumed = len(rows)
    memory: dict[int, object] = {}
    saved: dict[int, str] = {}
    if store is not None:
        saved = {i: r["saved"] for i, r in rows.items() if r.get("saved")}
    todo = _pending(chunks, rows)
    remaining = sum(len(c) for c in todo)
    state = {"solved": 0, "t": time.perf_counter(), "failed": 0, "unconfirmed": 0, "converged": 0}
    for r in rows.values():
        state[_tally(r["status"])] += 1
    notes = []
    if not warm:
        notes.append("every point solved from the scene's own guess (warm starts off)")
    elif scene.solver.method == "newton":
        notes.append("every point solved from the scene's own guess (solver.method: newton)")

    def accept(outcome: Outcome) -> None:
        i = outcome.index
        if store is not None and (outcome.result is not None or outcome.payload is not None):
            outcome.row["saved"] = store.save_point(i, outcome.payload or payload_of(outcome.result))
            saved[i] = outcome.row["saved"]
        elif outcome.result is not None:
            memory[i] = outcome.result
        elif outcome.payload is not None:
            memory[i] = outcome.payload  # a Result is rebuilt from it when asked for
        rows[i] = outcome.row
        state["solved"] += 1
        state[_tally(outcome.row["status"])] += 1
        if progress is not None:
            progress(Progress(len(rows), len(points), state["failed"], time.perf_counter() - state["t"],
                              state["solved"], remaining - state["solved"], state["unconfirmed"]))

    completed = False
    names: set[str] = set()
    try:
        with cluster(workers=workers, scheduler=scheduler, client=client) as c:
            if store is not None:
                store.begin()
                rows.update(store.rows)
            state["t"] = time.perf_counter()  # the rate (and the time left) from here: not the cluster's start
            if c is None:
                names.add(IN_PROCESS)
                for idx in todo:
                    outcomes = solve_chunk(spec, idx, points.values[idx], keep="objects", on_point=accept)
                    if store is not None:
                        store.add([o.row for o in outcomes])
            else:
                items = [(spec, idx, points.values[idx]) for idx in todo]
                for k, outcomes in map_unordered(_remote, items, client=c, pass_worker=True, key="rodopt-batch"):
                    if isinstance(outcomes, BaseException):
                        outcomes = _error_rows(points, todo[k], outcomes)
                    for o in outcomes:
                        names.add(o.row["worker"])
                        accept(o)
                    if store is not None:
                        store.add([o.row for o in outcomes])
        completed = True
    finally:
        table = frame(list(rows.values()), points.paths)
        batch = Batch(table=table, results=Results(len(points), memory, store.dir if store else None, saved),
                      points=points, checks=checks, seconds=time.perf_counter() - t_start,
                      workers=sorted(n for n in names if n), directory=store.dir if store else None,
                      resumed=resumed, completed=completed, notes=notes)
        if store is not None and store.begun:
            store.tables()
            store.summary(batch.summary())
    return batch


def _remote(spec: Spec, indices, values, *, worker: str) -> list[Outcome]:
    """A chunk on a worker: results travel back as result.json and arrays."""
    return solve_chunk(spec, indices, values, worker=worker, keep="payload")


__all__ = ["Batch", "Progress", "solve_many", "INVALID", "ERROR"]
