"""The report of a sweep directory (rodopt sweep): what was followed and how it ended, the
diagram, the shapes along the branch and at its folds and bifurcations, where stability
changed, and how the continuation went."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.sweep import BIFURCATIONS, CRITICAL, DIAGRAM, SUMMARY
from .document import Document, energy_text, fmt

if TYPE_CHECKING:
    import os

# status in summary.json: (banner level, what happened)
STATUS = {
    "completed": ("good", "completed"),
    "closed": ("good", "completed: the branch is a closed loop, followed once round"),
    "interrupted": ("warn", "interrupted"),
    "max_points": ("warn", "stopped at its point limit"),
    "lost": ("bad", "LOST THE BRANCH"),
}
SHAPES_PER_FIGURE = 4


def _embedded(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _where(b: dict, bifurcations: list[dict], param: str) -> str:
    note = f"switched to branch {b['new_branch']}" if b.get("switched") else b.get("note", "")
    if "image_of" in b:
        from ..continuation.summary import IMAGE

        m = bifurcations[b["image_of"]]
        note = "; ".join(x for x in (note, f"{IMAGE[b['image']]} the {m['kind']} at {param} = {fmt(m['parameter'], 8)}") if x)
    return note


def _critical_shapes(doc: Document, d: Path, bifurcations: list[dict], param: str) -> None:
    """The saved shapes at the located points (critical/NN.npz), a mirror image standing for its pair."""
    from . import plots

    curves = []
    for k, b in enumerate(bifurcations):
        path = d / CRITICAL / f"{k:02d}.npz"
        if "image_of" in b or not path.is_file():
            continue
        with np.load(path) as data:
            curves.append((f"{b['kind']} at {fmt(b['parameter'], 6)}", data["r"]))
    if not curves:
        return
    doc.heading("Shapes at the folds and bifurcations")
    for start in range(0, len(curves), SHAPES_PER_FIGURE):
        group = curves[start:start + SHAPES_PER_FIGURE]
        doc.figure(f"Centre line at {', '.join(label for label, _ in group)} ({param}), in three projections; "
                   "dots mark the ends.", plots.shape(group))
    if any("image_of" in b for b in bifurcations):
        doc.text("The images of a located point (its mirror image, or the same state turned about the axis) are not "
                 "drawn again.")


def build(directory: str | os.PathLike) -> Document:
    """The sweep report as a Document, from the files of a sweep directory."""
    d = Path(directory)
    summary = json.loads((d / SUMMARY).read_text())
    bifurcations = json.loads((d / BIFURCATIONS).read_text()) if (d / BIFURCATIONS).exists() else []
    param = summary.get("parameter")
    doc = Document(f"rodopt sweep: {param}")
    level, what = STATUS.get(summary.get("status"), ("bad", str(summary.get("status"))))
    message = summary.get("message")
    doc.banner(level, f"Sweep {what}" + (f": {message}" if message else "."))
    contact = summary.get("self_intersection") or {}
    if contact.get("warning"):
        ranges = ", ".join(fmt(a, 6) if a == b else f"{fmt(a, 6)} to {fmt(b, 6)}"
                           for a, b in contact.get("parameter_ranges") or [])
        doc.banner("warn", f"{contact['warning'][0].upper()}{contact['warning'][1:]} ({param} = {ranges}); "
                           "branch.csv marks them (self_intersects = 1).")
    doc.text(f"{param} followed from {fmt(summary.get('from'))} towards {fmt(summary.get('to'))} by "
             f"{summary.get('method')} continuation: {summary.get('points')} points on {summary.get('branches')} "
             f"branch(es), {summary.get('stable_points')} stable and {summary.get('unstable_points')} unstable, "
             f"in {fmt(summary.get('seconds'), 3)} s.")
    if energy_text(summary.get("constitutive")):
        doc.text(energy_text(summary.get("constitutive")))
    diagram = d / ((summary.get("diagram") or {}).get("file") or DIAGRAM)
    if diagram.is_file():
        doc.heading("Bifurcation diagram")
        doc.figure(f"{(summary.get('diagram') or {}).get('response', '')} against {param}: stable solid, unstable dashed"
                   + ("; crosses: the rod passes through itself" if contact.get("points") else ""), _embedded(diagram))
    anim = summary.get("animation") or {}
    if anim.get("file") and (d / anim["file"]).is_file():
        doc.heading("The shapes along the branch")
        mime = "image/gif" if anim["file"].lower().endswith(".gif") else "image/png"
        doc.figure(f"{anim.get('frames', '')} shapes along the branch ({anim['file']})", _embedded(d / anim["file"]), mime=mime)
    elif anim.get("note"):
        doc.text(anim["note"])
    _critical_shapes(doc, d, bifurcations, param)
    if bifurcations:
        from ..continuation.summary import counted

        doc.heading("Changes of stability")
        doc.text(f"Located: {counted(bifurcations)}.")
        doc.table(["kind", param, "negative eigenvalues", "force", "end moment", "note"], [
            [b.get("kind"), fmt(b.get("parameter"), 10),
             f"{b.get('negative_eigenvalues_before')} → {b.get('negative_eigenvalues_after')}",
             fmt(b.get("force"), 6), fmt(b.get("end_moment"), 6), _where(b, bifurcations, param)]
            for b in bifurcations
        ])
        doc.text("A fold is where the parameter turns back along the branch; a bifurcation where it does not "
                 "(another branch crosses). Both are located by bisection on the change of the Morse index. "
                 "A located point is an image of an earlier one when they share the energy and the magnitudes of "
                 "the force and end moments (a reflection or a rotation keeps them): at another parameter value it "
                 "is its mirror image (a symmetric branch meets each fold twice), at the same value the same state "
                 "turned about the axis.")
    else:
        doc.text("The Morse index did not change along the branch.")
    its = summary.get("iterations_per_step") or {}
    rows = [[solver, it.get("steps"), fmt(it.get("mean"), 3), it.get("max")] for solver, it in its.items() if it]
    if rows:
        doc.heading("Continuation")
        doc.table(["solver", "steps", "mean iterations", "max"], rows)
    doc.text("Files: branch.csv (one row a point), bifurcations.json, points/NNNN.npz, critical/NN.npz (the shapes at "
             "the located points), summary.json, sweep.json.")
    return doc


def write_sweep_report(directory: str | os.PathLike) -> list[str]:
    """DIR/report.html and DIR/report.md of a sweep directory; returns the names."""
    from .write import write_document

    return write_document(directory, build(directory))
