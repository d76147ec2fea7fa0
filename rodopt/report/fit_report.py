"""The report of a fit directory (rodopt fit): what was fitted to what, how well determined
each number is, and a picture of the data over the fitted shape. Built from the saved files
(fit.json, solution.npz, initial.npz) only."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import html, markdown
from .document import Document, fmt
from .plots import STYLES, _figure, _png

if TYPE_CHECKING:
    import os

REPORT_HTML, REPORT_MD = "report.html", "report.md"
PICTURE = "fit.png"
LEVEL = {"converged": "good", "unidentifiable": "bad"}


def _arrays(path: Path) -> dict | None:
    if not path.is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def picture(fit: dict, fitted: dict | None, initial: dict | None) -> str:
    """Data over the fitted shape in three projections, base64 PNG: the measured points,
    a segment to each one's model point, the fitted centre line and the scene's own shape."""
    fig, axes = _figure(ncols=3, height=3.4)
    pts = fit.get("points") or {}
    X = np.asarray(pts.get("measured") or np.zeros((0, 3)), float).reshape(-1, 3)
    M = np.asarray(pts.get("model") or np.zeros((0, 3)), float).reshape(-1, 3)
    for ax, (i, j), title in zip(axes, [(0, 2), (1, 2), (0, 1)], ["x-z", "y-z", "x-y"]):
        if initial is not None:
            ax.plot(initial["r"][:, i], initial["r"][:, j], label="scene before the fit", color="#999999", lw=1.0, ls="--")
        if fitted is not None:
            ax.plot(fitted["r"][:, i], fitted["r"][:, j], label="fitted", **STYLES[0])
        for a, b in zip(X, M):
            ax.plot([a[i], b[i]], [a[j], b[j]], color="#d2552b", lw=0.8)
        if len(X):
            ax.plot(X[:, i], X[:, j], "o", ms=3.5, color="#d2552b", label="data")
        end = ((fit.get("end_residuals") or {}).get("position") or {}).get("measured")
        if end is not None:
            ax.plot([end[i]], [end[j]], "s", ms=6, mfc="none", color="#7d3c98", label="measured r(L)")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="best")
    return _png(fig)


def build(directory: str | os.PathLike, fit: dict, *, figures: bool = True) -> Document:
    """The report of a fit directory (``fit``: its fit.json) as a Document: the status, the data,
    the fitted numbers with their standard errors and correlations, the residuals and the figures."""
    d = Path(directory)
    doc = Document(f"rodopt fit: {fit.get('scene', d.name)}")
    status = fit.get("status")
    message = str(fit.get("message", ""))
    doc.banner(LEVEL.get(status, "warn"), message if message.startswith(str(status)) else f"{status}: {message}")
    data = fit.get("data") or {}
    doc.text(f"Data: {data.get('source')}: {data.get('points')} points ({data.get('points_with_s')} at a measured s, "
             f"the others by their closest point), end quantities {fmt(data.get('end')) if data.get('end') else 'none'}; "
             f"{data.get('measurements')} measured numbers for {len(fit.get('parameters') or {})} free number(s).")
    doc.heading("Fitted numbers")
    se = fit.get("standard_errors") or {}
    bounds = fit.get("bounds") or {}
    rows = []
    for p, v in (fit.get("parameters") or {}).items():
        e = se.get(p)
        rel = None if e is None or v == 0 else abs(e / v)
        rows.append([p, fmt((fit.get("initial") or {}).get(p), 10), fmt(v, 10), fmt(e, 3) if e is not None else "unbounded",
                     fmt(rel, 2), fmt(bounds.get(p)) if p in bounds else "—"])
    doc.table(["number", "scene", "fitted", "standard error", "relative", "bounds"], rows)
    corr = fit.get("correlation") or {}
    if len(corr) > 1:
        names = list(corr)
        doc.table(["correlation"] + names, [[p] + [fmt(corr[p].get(q), 4) for q in names] for p in names])
    for u in fit.get("unidentifiable") or []:
        doc.banner("bad", f"Not identifiable: {u.get('text')} (direction {fmt(u.get('direction'), 4)})")
    doc.text(f"Standard errors from the Jacobian at the optimum and the residual variance "
             f"{fmt(fit.get('residual_variance'), 4)} ({fit.get('degrees_of_freedom')} degrees of freedom); "
             f"condition of the scaled Jacobian {fmt(fit.get('condition'), 3)}.")
    doc.heading("Residuals")
    pd = fit.get("point_distances") or {}
    rows = [["residual rms", fmt(fit.get("residual_rms"), 4)], ["cost (weighted sum of squares)", fmt(fit.get("cost"), 4)]]
    if pd:
        rows += [["largest point distance", fmt(pd.get("max"), 4)], ["rms point distance", fmt(pd.get("rms"), 4)]]
    for k, v in (fit.get("end_residuals") or {}).items():
        rows.append([f"{k}: measured / fitted", f"{fmt(v.get('measured'), 8)} / {fmt(v.get('fitted'), 8)}"])
    doc.table(["", ""], rows)
    if figures and (d / PICTURE).is_file():
        doc.figure("Data (dots) over the fitted centre line in three projections; segments join each point to its "
                   "model point; dashed: the scene before the fit.", base64.b64encode((d / PICTURE).read_bytes()).decode())
    eq = fit.get("equilibrium") or {}
    if eq:
        doc.heading("The fitted equilibrium")
        st = fit.get("stability") or {}
        rows = [[k, fmt(eq.get(k), 10)] for k in ("force", "start_moment", "end_moment", "end_position", "end_quaternion",
                                                  "energy", "elements")]
        if st:
            rows.append(["stability", "stable" if st.get("stable") else f"UNSTABLE (Morse index {st.get('negative_eigenvalues')})"])
        if fit.get("cross_check"):
            rows.append(["Hamiltonian cross-check", fit["cross_check"]])
        doc.table(["quantity", "value"], rows)
    doc.heading("Method")
    doc.text(str(fit.get("method", "")) + f"; {fit.get('iterations')} iterations in {fmt(fit.get('seconds'), 3)} s.")
    if fit.get("smooth"):
        doc.text(f"Smoothness of the freed tables: weight {fmt(fit['smooth'])} on the sum over their components of "
                 "int (dv/ds)^2 ds (values at the breakpoints, no term across a jump).")
    doc.text("Files: fit.json, fitted.yaml (the scene with the fitted numbers), solution.npz (its equilibrium), "
             "initial.npz (the scene's own), fit.png.")
    return doc


def write_fit_report(directory: str | os.PathLike, *, figures: bool = True) -> list[str]:
    """DIR/fit.png, DIR/report.html and DIR/report.md from the saved fit."""
    d = Path(directory)
    written = []
    fit = json.loads((d / "fit.json").read_text())
    if figures:
        png = picture(fit, _arrays(d / "solution.npz"), _arrays(d / "initial.npz"))
        (d / PICTURE).write_bytes(base64.b64decode(png))
        written.append(PICTURE)
    doc = build(d, fit, figures=figures)
    (d / REPORT_HTML).write_text(html.render(doc))
    (d / REPORT_MD).write_text(markdown.render(doc, html_name=REPORT_HTML))
    return written + [REPORT_HTML, REPORT_MD]
