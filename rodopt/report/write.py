"""Writing reports next to the runs they describe."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from . import html, markdown
from .data import read_run

if TYPE_CHECKING:
    import os

    from .ahead import PlotsAhead
    from .document import Document

REPORT_HTML, REPORT_MD = "report.html", "report.md"
COMPARE_HTML, COMPARE_MD = "compare.html", "compare.md"


def write_report(directory: str | os.PathLike, *, figures: bool = True, ahead: PlotsAhead | None = None) -> list[str]:
    """DIR/report.html and DIR/report.md from the files saved in DIR; returns the names.
    ``ahead``: its plots, started earlier (rodopt.report.ahead.plots_ahead)."""
    from .run_report import build

    d = Path(directory)
    doc = build(read_run(d), figures=figures, drawn=ahead.drawn() if ahead is not None and figures else None)
    (d / REPORT_HTML).write_text(html.render(doc))
    (d / REPORT_MD).write_text(markdown.render(doc, html_name=REPORT_HTML))
    return [REPORT_HTML, REPORT_MD]


def write_document(directory: str | os.PathLike, doc: Document) -> list[str]:
    """DIR/report.html and DIR/report.md of a document, each replaced atomically."""
    from ..io.rundir import atomic_bytes

    d = Path(directory)
    atomic_bytes(d / REPORT_HTML, html.render(doc).encode())
    atomic_bytes(d / REPORT_MD, markdown.render(doc, html_name=REPORT_HTML).encode())
    return [REPORT_HTML, REPORT_MD]


def comparison_document(dir_a: str | os.PathLike, dir_b: str | os.PathLike, *, figures: bool = True) -> Document:
    """The comparison of two run directories as a Document (rodopt compare)."""
    from .compare_report import build

    return build(read_run(dir_a), read_run(dir_b), figures=figures)


def write_comparison(dir_a: str | os.PathLike, dir_b: str | os.PathLike, out: str | os.PathLike | None, *, figures: bool = True) -> tuple[str, list[Path]]:
    """The comparison of two runs as Markdown (returned) and, in out, compare.html/.md."""
    doc = comparison_document(dir_a, dir_b, figures=figures)
    md = markdown.render(doc, html_name=COMPARE_HTML)
    written = []
    if out is not None:
        o = Path(out)
        o.mkdir(parents=True, exist_ok=True)
        (o / COMPARE_HTML).write_text(html.render(doc))
        (o / COMPARE_MD).write_text(md)
        written = [o / COMPARE_HTML, o / COMPARE_MD]
    return md, written
