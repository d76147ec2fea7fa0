"""Two saved runs side by side: what differs in their scenes, their numbers, their shapes, and,
when they differ only in the mesh, the observed order of the variational error."""

from __future__ import annotations

import math

import numpy as np

from ..checks.comparison import differences
from . import plots
from .data import Run
from .document import Document, fmt


def _flatten(d, prefix="") -> dict:
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(d, list) and d and all(isinstance(x, (dict, list)) for x in d):
        for i, v in enumerate(d):
            out.update(_flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = d
    return out


def scene_differences(a: Run, b: Run) -> list[tuple[str, object, object]]:
    """The keys whose values differ between two runs' scenes, as (key path, first, second)."""
    fa, fb = _flatten(a.result.get("scene_input", {})), _flatten(b.result.get("scene_input", {}))
    return [(k, fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]


def _get(d: dict, path: str):
    for part in path.split("."):
        if not isinstance(d, dict):
            return None
        d = d.get(part)
    return d


ROWS = [
    ("status", "status"), ("variational.elements", "elements"), ("variational.status", "Ipopt status"),
    ("variational.energy", "elastic energy"), ("variational.force", "force n"),
    ("variational.start_moment", "start moment m(0)"), ("variational.end_moment", "end moment m(L)"),
    ("variational.end_position", "end position r(L)"), ("variational.iterations", "Ipopt iterations"),
    ("variational.seconds", "variational seconds"), ("hamiltonian.status", "shooting status"),
    ("hamiltonian.force", "Hamiltonian force"), ("hamiltonian.segments", "segments"),
    ("hamiltonian.residual", "shooting residual"), ("hamiltonian.seconds", "shooting seconds"),
    ("comparison.max_position_difference", "max |r_var − r_ham|"),
    ("comparison.max_rotation_difference", "max frame angle var−ham"),
    ("comparison.force_difference", "|n_var − n_ham|"), ("cross_check", "cross-check verdict"),
]


def _difference(x, y):
    try:
        d = np.subtract(np.asarray(y, float), np.asarray(x, float))
    except (TypeError, ValueError):
        return "same" if x == y else "differs"
    return float(np.linalg.norm(d)) if d.ndim else float(d)


def observed_orders(a: Run, b: Run) -> list[list]:
    """log(e_a/e_b)/log(h_a/h_b) of the variational-Hamiltonian differences (the Hamiltonian
    solution as the reference), when the runs differ only in their mesh."""
    ha, hb = a.elements, b.elements
    if not ha or not hb or ha == hb:
        return []
    rows = []
    for key, label in [("max_position_difference", "position"), ("max_rotation_difference", "rotation"),
                       ("force_difference", "force")]:
        ea, eb = _get(a.result, f"comparison.{key}"), _get(b.result, f"comparison.{key}")
        if ea and eb and ea > 0 and eb > 0:
            rows.append([label, fmt(ea, 4), fmt(eb, 4), fmt(math.log(ea / eb) / math.log(hb / ha), 4)])
    return rows


def build(a: Run, b: Run, *, figures: bool = True) -> Document:
    """The comparison of two saved runs (two meshes, or one number of the scene changed) as a
    Document: their answers side by side and their differences."""
    doc = Document(f"rodopt comparison: {a.name} ({a.directory}) vs {b.name} ({b.directory})")
    diffs = scene_differences(a, b)
    doc.heading("What differs in the scenes")
    if diffs:
        doc.table(["key", "A", "B"], [[k, fmt(x), fmt(y)] for k, x, y in diffs])
    else:
        doc.text("The two scenes are identical.")
    doc.heading("Numbers")
    doc.table(["quantity", "A", "B", "B − A"],
              [[label, fmt(_get(a.result, key), 8), fmt(_get(b.result, key), 8), fmt(_difference(_get(a.result, key), _get(b.result, key)), 3)]
               for key, label in ROWS])
    only_mesh = diffs and all(k.startswith("discretisation.elements") for k, _, _ in diffs)
    orders = observed_orders(a, b) if only_mesh else []
    if orders:
        doc.heading("Observed order of the variational error")
        doc.text("The Hamiltonian solution is the reference; the declared order of the discretisation is 2.")
        doc.table(["difference", "A", "B", "observed order"], orders)
    if a.variational is not None and b.variational is not None and np.isclose(a.variational.s[-1], b.variational.s[-1]):
        d = differences(a.variational, b.variational)
        doc.heading("The two variational solutions")
        doc.table(["max over s", "value"], [["|r_A − r_B|", fmt(np.max(d["position"]), 4)],
                                            ["frame angle A−B [rad]", fmt(np.max(d["rotation"]), 4)],
                                            ["|m_A − m_B|", fmt(np.max(d["moment"]), 4)]])
        if figures:
            doc.figure("Centre lines of A and B.", plots.shape([("A", a.variational.r), ("B", b.variational.r)]))
            doc.figure("Body moments of A and B.", plots.components([("A", a.variational.s, a.variational.m),
                                                                      ("B", b.variational.s, b.variational.m)], "m"))
            doc.figure("Differences along s (B interpolated onto A's nodes).",
                       plots.log_lines([("position", d["s"], d["position"]), ("frame angle", d["s"], d["rotation"])], "A − B"))
    return doc
