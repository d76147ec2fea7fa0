"""The report of a sweep directory (rodopt sweep): what was followed, where stability
changed, how the continuation went, and the diagram."""

from __future__ import annotations

import base64
import json
from pathlib import Path

from .document import Document, energy_text, fmt


def build(directory) -> Document:
    d = Path(directory)
    summary = json.loads((d / "summary.json").read_text())
    bifurcations = json.loads((d / "bifurcations.json").read_text()) if (d / "bifurcations.json").exists() else []
    param = summary.get("parameter")
    doc = Document(f"rodopt sweep: {param}")
    level = {"completed": "good", "interrupted": "warn", "max_points": "warn"}.get(summary.get("status"), "bad")
    doc.banner(level, f"{summary.get('status')}: {summary.get('message')}")
    doc.text(f"{param} followed from {fmt(summary.get('from'))} towards {fmt(summary.get('to'))} by "
             f"{summary.get('method')} continuation: {summary.get('points')} points on {summary.get('branches')} "
             f"branch(es), {summary.get('stable_points')} stable and {summary.get('unstable_points')} unstable, "
             f"in {fmt(summary.get('seconds'), 3)} s.")
    if energy_text(summary.get("constitutive")):
        doc.text(energy_text(summary.get("constitutive")))
    if bifurcations:
        doc.heading("Changes of stability")
        doc.table(["kind", param, "negative eigenvalues", "force", "end moment", "note"], [
            [b.get("kind"), fmt(b.get("parameter"), 10),
             f"{b.get('negative_eigenvalues_before')} → {b.get('negative_eigenvalues_after')}",
             fmt(b.get("force"), 6), fmt(b.get("end_moment"), 6),
             ("switched to branch %s" % b["new_branch"]) if b.get("switched") else b.get("note", "")]
            for b in bifurcations
        ])
        doc.text("A fold is where the parameter turns back along the branch; a bifurcation where it does not "
                 "(another branch crosses). Both are located by bisection on the change of the Morse index.")
    else:
        doc.text("The Morse index did not change along the branch.")
    its = summary.get("iterations_per_step") or {}
    rows = [[solver, it.get("steps"), fmt(it.get("mean"), 3), it.get("max")] for solver, it in its.items() if it]
    if rows:
        doc.heading("Continuation")
        doc.table(["solver", "steps", "mean iterations", "max"], rows)
    diagram = d / ((summary.get("diagram") or {}).get("file") or "diagram.png")
    if diagram.is_file():
        doc.heading("Bifurcation diagram")
        doc.figure(f"{(summary.get('diagram') or {}).get('response', '')} against {param}: stable solid, unstable dashed",
                   base64.b64encode(diagram.read_bytes()).decode("ascii"))
    anim = summary.get("animation") or {}
    if anim.get("file"):
        doc.text(f"Animation of the shapes along the branch: {anim['file']}.")
    elif anim.get("note"):
        doc.text(anim["note"])
    doc.text("Files: branch.csv (one row a point), bifurcations.json, points/NNNN.npz, summary.json, sweep.json.")
    return doc


def write_sweep_report(directory) -> list[str]:
    from .write import write_document

    return write_document(directory, build(directory))
