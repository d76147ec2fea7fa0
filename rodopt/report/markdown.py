"""Document -> Markdown (tables and text; the figures live in the HTML report)."""

from __future__ import annotations

from .document import Document, fmt

MARK = {"good": "✅", "warn": "⚠️", "bad": "❌"}


def _cell(v) -> str:
    return (v if isinstance(v, str) else fmt(v)).replace("|", "\\|").replace("\n", " ")


def render(doc: Document, *, html_name: str | None = None) -> str:
    """The document as Markdown: tables and text, figures named (they live in ``html_name``)."""
    out = [f"# {doc.title}", ""]
    figures = 0
    for block in doc.blocks:
        kind = block[0]
        if kind == "h2":
            out += [f"## {block[1]}", ""]
        elif kind == "p":
            out += [block[1], ""]
        elif kind == "banner":
            out += [f"> {MARK[block[1]]} **{block[2]}**", ""]
        elif kind == "table":
            out.append("| " + " | ".join(_cell(h) for h in block[1]) + " |")
            out.append("|" + "---|" * len(block[1]))
            out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in block[2]]
            out.append("")
        elif kind == "figure":
            figures += 1
            out += [f"_Figure {figures}: {block[1]}_", ""]
        elif kind == "pre":
            out += ["```", block[1], "```", ""]
    if figures and html_name:
        out += [f"_The {figures} figures are embedded in {html_name}._", ""]
    return "\n".join(out)
