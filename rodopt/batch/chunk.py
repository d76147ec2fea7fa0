"""Solving one chunk of points in order, each from the solution of the one before.

This is what runs in-process or on a worker: plain functions of plain data (the scene's
mapping, the paths, the values), so that a worker needs nothing from the client but the
chunk. The problem of a layout is built once per process and kept
(``rodopt.variational.solve.problem_for``), so a worker builds it on its first chunk and
every later point costs a solve.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..scene.errors import SceneError
from ..scene.paths import get_path, set_path
from .checks import Checks
from .table import ERROR, INVALID, empty_row, row_of

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ..result import Result
    from ..scene.schema import Scene

SAVE = ("none", "failed", "all")
# Ipopt from the previous point: its multipliers as the start (warm_start_init_point) and a
# small barrier parameter (there are no bounds, so mu only damps the first steps).
WARM_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-9}
PREDICTOR = 3  # points of the polynomial predictor along a line (quadratic)


@dataclass(frozen=True)
class Spec:
    """What every chunk of a batch shares."""

    scene: dict  # the base scene, as the mapping it was validated from
    paths: tuple[str, ...]
    checks: Checks
    full: frozenset = frozenset()  # point indices where every check runs
    save: str = "all"  # which points keep their Result: none, failed, all
    warm: bool = True  # start each point from the one before (False: every point from the scene's guess)


@dataclass
class Outcome:
    """One solved point: its index, its row of the table, and its Result (in-process) or its saved
    payload (result.json and arrays, from a worker), where it is kept."""
    index: int
    row: dict
    result: object | None = None  # the Result, in-process, where kept
    payload: tuple[dict, dict] | None = field(default=None, repr=False)  # (result.json, arrays), from a worker


def scene_at(base: dict, paths: Sequence[str], values: Sequence[float] | np.ndarray, level: str = "all") -> Scene:
    """The validated scene of a point: the base mapping with each path set (one validation)."""
    from ..scene.build import build_scene

    raw = copy.deepcopy(base)
    for path, v in zip(paths, values):
        v = float(v)
        # a whole number where the scene holds one (elements, max_iter) stays one
        if v.is_integer() and isinstance(get_path(base, path), int):
            v = int(v)
        set_path(raw, path, v)
    if level != "all":
        set_path(raw, "hamiltonian.enabled", False)
        set_path(raw, "solver.stability", False)
    return build_scene(raw)


def label(result: Result) -> None:
    """The stability label by inertia alone (checks: label): the Morse index of the second
    variation (a banded Cholesky where it is positive definite, else one sparse LDL^T of the
    bordered matrix), no eigenvalues, no conjugate points."""
    from ..stability import Stability, morse_index

    v = result.variational
    t0 = time.perf_counter()
    k = morse_index(v)  # spatial or planar: a planar solution's on the full 3-D second variation
    v.stability = Stability(stable=k == 0, negative_eigenvalues=int(k), zero_modes=[], smallest_eigenvalues=[],
                            zero_tolerance=float("nan"), seconds=time.perf_counter() - t0,
                            method="inertia of the second variation only (batch checks: label); "
                                   "no eigenvalues, zero modes not listed, no conjugate points",
                            notes=[])


def keeps(save: str, status: str) -> bool:
    """Whether a point of this status keeps its Result under ``save`` (all, failed or none)."""
    return save == "all" or (save == "failed" and status != "converged")


def payload_of(result: Result) -> tuple[dict, dict]:
    """What is saved of a point: result.json and the arrays (solution.npz or last_iterate.npz,
    with the NLP's x and multipliers for warm starts)."""
    arrays = dict(result.equilibrium.arrays())
    v = result.variational
    if v.x is not None:
        arrays["nlp_x"] = np.asarray(v.x, float)
    if v.lam_g is not None:
        arrays["nlp_lam_g"] = np.asarray(v.lam_g, float)
    return result.to_dict(), arrays


def _predicted(values, history):
    """The start for a point from the converged points before it in its chunk: the last one,
    or, where the point continues their line (a step along it at most twice the last one),
    the polynomial through the last two or three (secant, then quadratic) evaluated at it,
    for the node frames and the multipliers alike."""
    v_new = np.asarray(values, float)
    v_last, r_last = history[-1]
    q, lam = r_last.equilibrium.q, r_last.lam_g
    if len(history) < 2:
        return q, lam
    d = v_last - history[-2][0]
    n = float(np.linalg.norm(d))
    if n == 0:
        return q, lam
    d = d / n

    def along(v):
        """The coordinate of v on the line, or None if v is off it."""
        t = float((v - v_last) @ d)
        return t if np.linalg.norm(v - v_last - t * d) <= 1e-9 * max(n, abs(t)) else None

    t_new = along(v_new)
    if t_new is None or not 0 < t_new <= 2 * n:
        return q, lam
    usable = []
    for v, r in reversed(history):
        t = along(v)
        if t is None or r.equilibrium.q.shape != q.shape or r.lam_g is None or lam is None or r.lam_g.shape != lam.shape:
            break
        usable.append((t, r))
    ts = np.array([t for t, _ in usable])
    # Lagrange weights of the points at t_new
    w = np.array([np.prod([(t_new - tj) / (ti - tj) for tj in ts if tj != ti]) for ti in ts])
    q = sum(wi * r.equilibrium.q for wi, (_, r) in zip(w, usable))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    lam = sum(wi * r.lam_g for wi, (_, r) in zip(w, usable))
    return q, lam


def _solver(level: str):
    """``rodopt.solve`` for every check; below that, the one-mesh pipeline (rodopt.run._pipeline):
    an answer settled over further meshes is what ``all`` buys, not what the label of every
    point should cost."""
    from .. import run

    return run.solve if level == "all" else run._pipeline


def _solve(scene, values, history, warm: bool, level: str = "all"):
    """A point from the scene's guess (cold), or from the prediction of the points before it
    (warm): after a planar model's solution (rodopt.planar), its frames alone, for the planar
    Newton (which hands over to the spatial model where it does not converge); else Ipopt
    from the frames and multipliers, in the units of the solution they came from
    (rodopt.scene.scales), so that a chunk keeps the unit system of its first point as a
    sweep keeps its path's, even where the points vary the smallest stiffness."""
    solve = _solver(level)
    if not (warm and history) or scene.solver.method == "newton":
        return solve(scene), "cold"
    q, lam = _predicted(values, history)
    last = history[-1][1]
    if getattr(last, "model", "spatial") == "planar":
        return solve(scene, guess=q), "warm"
    units = {"scales": last.scales} if getattr(last, "scales", None) is not None else {}
    return solve(scene, guess=q, lam_g=lam, ipopt_overrides=dict(WARM_OPTIONS), **units), "warm"


def solve_point(spec: Spec, index: int, values: Sequence[float] | np.ndarray, history: list) -> tuple[dict, Result | None]:
    """(row, Result or None) of one point; ``history``: the (values, variational result) of
    the converged points before it in its chunk, appended to when this one converges."""
    point = {p: float(v) for p, v in zip(spec.paths, values)}
    level = spec.checks.level_at(index, spec.full)
    t0 = time.perf_counter()
    try:
        scene = scene_at(spec.scene, spec.paths, values, level)
    except SceneError as e:
        row = empty_row(index, point)
        row.update(status=INVALID, message=str(e), checks=level, seconds=time.perf_counter() - t0)
        return row, None
    try:
        result, start = _solve(scene, values, history, spec.warm, level)
        if start == "warm" and not result.converged:
            first = result.variational.status
            result, _ = _solve(scene, values, [], False, level)
            start = f"cold (the warm start ended {first})"
        if level == "label" and result.converged:
            label(result)
    except Exception as e:  # noqa: BLE001 - one point's trouble is its row, never the batch's end
        row = empty_row(index, point)
        row.update(status=ERROR, message=f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}",
                   checks=level, seconds=time.perf_counter() - t0)
        return row, None
    row = row_of(index, point, result, checks=level, start=start)
    row["seconds"] = time.perf_counter() - t0
    if result.converged:
        history[:] = history[-(PREDICTOR - 1):] + [(np.array(values, float), result.variational)]
    return row, result


def solve_chunk(spec: Spec, indices: Sequence[int], values: Sequence[Sequence[float]] | np.ndarray, *, worker: str = "in-process", keep: str = "objects",
                on_point: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """Solve the points ``indices`` (values: one row each) in order; ``keep``: ``objects``
    (Result objects, in-process) or ``payload`` (result.json and arrays, to ship back)."""
    values = np.asarray(values, float).reshape(len(indices), len(spec.paths))
    out = []
    history: list = []
    for index, vals in zip(indices, values):
        row, result = solve_point(spec, int(index), vals, history)
        row["worker"] = worker
        outcome = Outcome(int(index), row)
        if result is not None and keeps(spec.save, row["status"]):
            if keep == "objects":
                outcome.result = result
            else:
                outcome.payload = payload_of(result)
        out.append(outcome)
        if on_point is not None:
            on_point(outcome)
    return out
