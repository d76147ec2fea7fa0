"""The sensitivities of a run in its report (rodopt run --sensitivities): per scalar, the
derivatives of the end quantities by both routes and how far apart they are."""

from __future__ import annotations

from .document import Document, fmt

END = ("force", "start_moment", "end_moment", "end_position", "end_quaternion", "energy")


def add(doc: Document, sensitivities: dict | None) -> None:
    """The sensitivities section of a run's report: per swept path the derivatives of the
    answers and the Hamiltonian route's agreement, or why they were not computed."""
    if not sensitivities:
        return
    doc.heading("Sensitivities")
    first = next(iter(sensitivities.values()))
    doc.text("Derivatives of the answers with respect to scalars of the scene, in the scene's units (the output's "
             f"unit per unit of the scalar). Method: {first.get('method', '')}. The Hamiltonian column comes from the "
             "shooting's Newton matrix, an independent route; they differ by the variational discretisation error.")
    for path, entry in sensitivities.items():
        status = entry.get("status")
        if status != "computed":
            doc.banner("bad" if status == "singular" else "warn", f"d/d {path}: {status}: {entry.get('message', '')}")
            continue
        ham = entry.get("hamiltonian") or {}
        comp = entry.get("comparison") or {}
        rel = comp.get("relative_difference") or {}
        rows = [[k, fmt(entry.get(k), 8), fmt(ham.get(k), 8), fmt(rel.get(k), 2)] for k in END]
        rows += [[f"{k}(s), largest over s", "in result.json", "—", fmt(rel.get(k), 2)] for k in ("r", "q")]
        doc.text(f"d/d {path} at {path} = {fmt(entry.get('value'), 10)} ({entry.get('stencil', '')} stencil)"
                 + (f"; the Hamiltonian route: {ham.get('status')}: {ham.get('message')}" if ham.get("status") != "computed"
                    else f"; routes {comp.get('verdict', '—')} (largest relative difference "
                         f"{fmt(comp.get('max_relative_difference'), 3)}, threshold {fmt(comp.get('threshold'), 3)})"))
        doc.table(["output", "variational", "hamiltonian", "relative difference"], rows)
        for note in entry.get("notes") or []:
            doc.text(note)
