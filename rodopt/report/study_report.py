"""A study as a section of a rodopt report (rodopt.report's Document), from its saved files.

``rodopt study --report`` writes the study's own report.html/report.md; ``rodopt run --study``
saves the study under DIR/study/ and the run report gains this section.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from .study_output import JSON, ORDER_CHART, SPEED_CHART

if TYPE_CHECKING:
    import os

    from ..report.document import Document

STUDY_DIR = "study"


def _ms(x) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x * 1e3:.3g}"


def _e(x) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.2e}"


def add_study_section(doc: Document, directory: str | os.PathLike) -> bool:
    """Append the study saved in ``directory`` to the document; False if there is none."""
    d = Path(directory)
    path = d / JSON
    if not path.is_file():
        return False
    data = json.loads(path.read_text())
    ref = data["reference"]
    m = data["measure"]
    doc.heading("Speed against error")
    doc.text(f"Reference: {ref['description']} ({ref['source']}). Errors in {m}; times in ms are medians of up to "
             f"{data['repeats']} runs in one process (the machine may have been shared).")
    from .document import energy_text

    if energy_text(data.get("constitutive")):
        doc.text(energy_text(data.get("constitutive")))
    for r in data["recommendations"]:
        doc.text(r["text"])
    front = set(data["pareto"])
    measures = ref["measures"]
    rows = []
    for p in data["points"]:
        label = f"{p['route']} N={'+'.join(map(str, p['elements']))}"
        rows.append([p["route"] + (" ★" if label in front else ""), "+".join(map(str, p["elements"])),
                     p["order"] if p["order"] is not None else "—", _ms(p["seconds"]),
                     p.get("iterations", "—") if p.get("iterations") is not None else "—",
                     *(_e(p["errors"].get(k)) for k in measures)])
    doc.table(["route", "N", "order", "time (ms)", "iterations", *(f"{k} error" for k in measures)], rows)
    doc.text("★ on the Pareto front: no other route is both faster and more accurate.")
    orders = []
    for name, entry in data["orders"].items():
        orders.append([name, *(("—" if entry.get(r) is None else f"{entry[r]['fitted']:.2f} ({entry[r]['declared']})")
                               for r in ("variational", "richardson", "romberg"))])
    doc.table(["observed order (declared)", "variational", "richardson", "romberg"], orders)
    for name, caption in ((SPEED_CHART, "Error against wall time for each route (log-log), Pareto front marked."),
                          (ORDER_CHART, "Error against N on the ladder, with the fitted orders.")):
        png = d / name
        if png.is_file():
            doc.figure(caption, base64.b64encode(png.read_bytes()).decode("ascii"))
    return True


def write_study_report(directory: str | os.PathLike, title: str) -> list[str]:
    """report.html and report.md of a study directory, in the run report's style."""
    from . import html, markdown
    from .document import Document

    d = Path(directory)
    doc = Document(title)
    add_study_section(doc, d)
    (d / "report.html").write_text(html.render(doc))
    (d / "report.md").write_text(markdown.render(doc, html_name="report.html"))
    return ["report.html", "report.md"]
