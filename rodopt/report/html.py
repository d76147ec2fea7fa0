"""Document -> one self-contained HTML file (inline CSS, PNGs as data URIs, no scripts)."""

from __future__ import annotations

import html

from .document import Document, fmt

CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; max-width: 1000px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.8em;
     border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td { font-family: Menlo, Consolas, monospace; font-size: 0.92em; }
.banner { padding: 0.8em 1em; border-radius: 4px; font-weight: 600; margin: 1em 0; }
.good { background: #e5f4e5; border-left: 6px solid #2f8f2f; }
.warn { background: #fff4dc; border-left: 6px solid #d49a00; }
.bad { background: #fbe4e4; border-left: 6px solid #c0392b; }
figure { margin: 1em 0; } figcaption { font-size: 0.88em; color: #555; }
img { max-width: 100%; } pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""


def _cell(v) -> str:
    return html.escape(v if isinstance(v, str) else fmt(v))


def render(doc: Document) -> str:
    """The document as one self-contained HTML page: inline CSS, figures as data URIs, no scripts."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(doc.title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{html.escape(doc.title)}</h1>"]
    for block in doc.blocks:
        kind = block[0]
        if kind == "h2":
            out.append(f"<h2>{html.escape(block[1])}</h2>")
        elif kind == "p":
            out.append(f"<p>{html.escape(block[1])}</p>")
        elif kind == "banner":
            out.append(f'<div class="banner {block[1]}">{html.escape(block[2])}</div>')
        elif kind == "table":
            head = "".join(f"<th>{html.escape(h)}</th>" for h in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>" for row in block[2])
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "figure":
            mime = block[3] if len(block) > 3 else "image/png"
            out.append(f'<figure><img alt="{html.escape(block[1])}" src="data:{mime};base64,{block[2]}">'
                       f"<figcaption>{html.escape(block[1])}</figcaption></figure>")
        elif kind == "pre":
            out.append(f"<pre>{html.escape(block[1])}</pre>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
