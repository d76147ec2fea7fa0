"""A Result rebuilt from what was saved of it (result.json and the arrays), and the lazily
loaded sequence of a batch's results."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from ..io.rundir import LAST_ITERATE, SOLUTION, OutputError, read_result
from ..result import Result

if TYPE_CHECKING:
    from ..answer import Answer

_TOP = ("status", "scene", "rodopt_version", "variational", "scene_input", "answer", "message")


def result_from(data: dict, arrays: dict) -> Result:
    """The Result of a saved point: the scene, the variational answer with its equilibrium,
    its stability (without the eigenvectors), and the other sections as saved (plain dicts).
    ``x`` and ``lam_g`` come back where they were saved (``nlp_x``, ``nlp_lam_g``), so a
    loaded result can start another solve; the problem's layout and parameters do not."""
    from ..scene.build import build_scene
    from ..stability import Stability
    from ..variational.solve import VariationalResult

    scene = build_scene(data["scene_input"])
    v = data["variational"]
    arrays = dict(arrays)
    x, lam = arrays.pop("nlp_x", None), arrays.pop("nlp_lam_g", None)
    eq = Equilibrium.from_arrays(arrays, "variational", _num(v.get("energy")))
    if "total_energy" in v:
        eq.extras["total_energy"] = _num(v.get("total_energy"))
    st = v.get("stability")
    stability = None
    if isinstance(st, dict):
        stability = Stability(stable=bool(st["stable"]), negative_eigenvalues=int(st["negative_eigenvalues"]),
                              zero_modes=list(st.get("zero_modes") or []),
                              smallest_eigenvalues=[_num(e) for e in st.get("smallest_eigenvalues") or []],
                              zero_tolerance=_num(st.get("zero_tolerance")), seconds=_num(st.get("seconds")),
                              method=str(st.get("method", "")), notes=list(st.get("notes") or []),
                              conjugate=st.get("conjugate_points"))
    variational = VariationalResult(
        scene_name=str(data.get("scene", scene.name)), status=str(v.get("status")), converged=bool(v.get("converged")),
        message=str(v.get("message", "")), equilibrium=eq, elements=int(v.get("elements", len(eq.s) - 1)),
        iterations=int(v.get("iterations", -1)), build_seconds=_num(v.get("build_seconds")),
        solve_seconds=_num(v.get("solve_seconds")), total_seconds=_num(v.get("seconds")),
        gauges=list(v.get("gauges") or []), notes=list(v.get("notes") or []), residuals=dict(v.get("residuals") or {}),
        guess=dict(v.get("initial_guess") or {}), x=x, lam_g=lam, stability=stability)
    if "solver_status" in v:
        variational.solver_status = str(v["solver_status"])
    sections = {k: val for k, val in data.items() if k not in _TOP}
    result = Result(scene=scene, variational=variational, sections=sections)
    if isinstance(data.get("answer"), dict):
        result.answer = answer_from(data["answer"])
    return result


def answer_from(d: dict) -> Answer:
    """rodopt.answer.Answer from result.json's ``answer`` (its vectors as arrays), so that a
    loaded point has the status, error bars and reason it was saved with."""
    from ..answer import Answer
    from ..answer.values import MEASURES

    values = {m: (float(d[m]) if m == "energy" else np.asarray(d[m], float)) for m in MEASURES}
    return Answer(source=str(d["source"]), values=values, error_estimate=d.get("error_estimate"),
                  basis=str(d.get("error_basis", "")), confirmed=bool(d["confirmed"]), reason=str(d.get("reason", "")),
                  elements=tuple(d.get("elements") or ()), route=dict(d.get("route") or {}), accuracy=d.get("accuracy"),
                  targets=d.get("targets"), meets_accuracy=d.get("meets_accuracy"), orders=d.get("observed_orders"),
                  seconds=_num(d.get("seconds", 0.0)), notes=list(d.get("notes") or []))


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def load_point(directory: str | os.PathLike) -> Result:
    """The Result saved in a point's directory (or any run directory)."""
    d = Path(directory)
    data = read_result(d)
    for name in (SOLUTION, LAST_ITERATE):
        if (d / name).is_file():
            with np.load(d / name) as f:
                arrays = {k: f[k] for k in f.files}
            return result_from(data, arrays)
    raise OutputError(f"{d}: no {SOLUTION} or {LAST_ITERATE}")


class Results(Sequence):
    """``results[i]``: the Result of point i, or None where it was not kept (``save``).

    Results kept in memory are returned as they are (those that came from workers as saved
    data are rebuilt on first use); those written to a batch directory are read from disk
    when asked for (and not held), so a batch of many points costs memory only for the
    results in use."""

    def __init__(self, n: int, memory: dict | None = None, directory: Path | None = None, saved=None):
        self._n = n
        self._memory = memory or {}
        self._dir = Path(directory) if directory is not None else None
        self._saved = saved or {}  # index -> relative directory

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        i = int(i)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"point {i} of {self._n}")
        if i in self._memory:
            kept = self._memory[i]
            if isinstance(kept, tuple):  # (result.json, arrays) from a worker
                kept = self._memory[i] = result_from(*kept)
            return kept
        name = self._saved.get(i)
        if name and self._dir is not None:
            return load_point(self._dir / name)
        return None

    def __repr__(self) -> str:
        kept = len(set(self._memory) | set(self._saved))
        where = f", on disk under {self._dir}" if self._dir is not None and self._saved else ""
        return f"<Results: {kept} of {self._n} points kept{where}>"
