"""A report as a list of blocks, rendered once to HTML and once to Markdown."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Document:
    """A report as a list of blocks (headings, text, banners, tables, figures, preformatted
    text), rendered once to HTML and once to Markdown."""
    title: str
    blocks: list[tuple] = field(default_factory=list)

    def heading(self, text: str) -> None:
        """A section heading."""
        self.blocks.append(("h2", text))

    def text(self, text: str) -> None:
        """A paragraph."""
        self.blocks.append(("p", text))

    def banner(self, level: str, text: str) -> None:
        """level: "good", "warn" or "bad"."""
        self.blocks.append(("banner", level, text))

    def table(self, headers: list[str], rows: list[list]) -> None:
        """A table: the header row and rows of cells (numbers are shown by ``fmt``)."""
        self.blocks.append(("table", headers, rows))

    def figure(self, caption: str, png_base64: str, mime: str = "image/png") -> None:
        """An embedded image (base64); ``mime`` for other than PNG (an animated GIF)."""
        self.blocks.append(("figure", caption, png_base64, mime))

    def preformatted(self, text: str) -> None:
        """Text kept as it is (the scene's YAML)."""
        self.blocks.append(("pre", text))


def fmt(x: object, digits: int = 6) -> str:
    """Numbers, vectors, None and text in one short form."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if not math.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, dict):
        return ", ".join(f"{k}: {fmt(v, digits)}" for k, v in x.items())
    return str(x)


def energy_text(law: dict | None) -> str | None:
    """'Strain energy: ...' from result.json's (or summary.json's, study.json's) ``constitutive``."""
    if not law:
        return None
    text = f"Strain energy: {law.get('law', law.get('kind'))}"
    if law.get("parameters"):
        text += ", parameters " + ", ".join(f"{k} = {fmt(v)}" for k, v in law["parameters"].items())
    if law.get("stiffness_matrix"):
        text += f"; stiffness matrix {fmt(law['stiffness_matrix'])}"
    return text + "."
