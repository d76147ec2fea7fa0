"""The report of a batch directory (rodopt batch): what was solved, every output against
every parameter, the failures, and the table."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .document import Document, fmt

OUTPUTS = ("energy", "end_x", "end_y", "end_z", "force_x", "force_y", "force_z",
           "start_moment_x", "start_moment_y", "start_moment_z")
MAX_TABLE_ROWS = 500
MAX_FAILURES = 200
MAX_CURVES = 12  # beyond this many values of the other parameters, points only
CURVES = ["#9bb4d6", "#e3a68a", "#a5cfa0", "#c9a7d8", "#e6cf8a", "#aaaaaa"]


def _read_table(d: Path):
    import pandas as pd

    if (d / "results.parquet").is_file():
        return pd.read_parquet(d / "results.parquet")
    return pd.read_csv(d / "results.csv", keep_default_na=False, na_values=[""])


def _plot(df, param: str, others: list[str], outputs: list[str]) -> str:
    """Each output against one parameter: stable points filled, unstable open red, unlabelled
    grey, points that did not converge as crosses at their last iterate; lines join the points
    of each value of the other parameters."""
    from matplotlib.figure import Figure

    from .plots import _png

    ncols = 5
    nrows = int(np.ceil(len(outputs) / ncols))
    fig = Figure(figsize=(11.0, 2.3 * nrows), dpi=90)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.12 if nrows > 1 else 0.22, top=0.92, wspace=0.45, hspace=0.7)
    ok = (df["status"] == "converged") | (df["status"] == "unconfirmed")
    groups = [("", df.index.to_numpy())]
    if others:
        keyed = list(df.groupby(others, sort=True).groups.items())
        groups = [(_label(others, k), np.asarray(g)) for k, g in keyed] if len(keyed) <= MAX_CURVES else []
    stable = df["stable"].astype("boolean")
    for ax, name in zip(axes, outputs):
        x, y = df[param].to_numpy(float), df[name].to_numpy(float)
        for k, (text, g) in enumerate(groups):
            sel = [i for i in g if ok[i]]
            if len(sel) > 1:
                order = np.argsort(x[sel])
                ax.plot(x[sel][order], y[sel][order], lw=0.9, zorder=1, label=text or None,
                        color=CURVES[k % len(CURVES)] if len(groups) > 1 else "#9bb4d6")
        good = ok.to_numpy()
        st = stable.fillna(False).to_numpy(bool)
        un = (~stable.fillna(True)).to_numpy(bool)
        ax.plot(x[good & st], y[good & st], "o", ms=3, color="#1f5fa8", zorder=2)
        ax.plot(x[good & un], y[good & un], "o", ms=3.5, mfc="none", color="#c0392b", zorder=2)
        ax.plot(x[good & ~st & ~un], y[good & ~st & ~un], "o", ms=3, color="#888888", zorder=2)
        ax.plot(x[~good], y[~good], "x", ms=4, color="#c0392b", zorder=3)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(param, fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[len(outputs):]:
        ax.set_visible(False)
    if len(groups) > 1:
        axes[0].legend(fontsize=6)
    return _png(fig)


def _label(names: list[str], key) -> str:
    key = key if isinstance(key, tuple) else (key,)
    return ", ".join(f"{n} = {fmt(float(v), 4)}" for n, v in zip(names, key))


def build(directory: str | os.PathLike) -> Document:
    """The batch report's Document from a batch directory (summary.json, batch.json, results.csv): the
    status, the points, the answers over the paths, the failures."""
    d = Path(directory)
    summary = json.loads((d / "summary.json").read_text())
    definition = json.loads((d / "batch.json").read_text())
    df = _read_table(d)
    paths = list(definition["paths"])
    scene = definition["scene"].get("name", "scene")
    doc = Document(f"rodopt batch: {scene}")
    level = {"converged": "good", "interrupted": "warn", "unconfirmed": "warn"}.get(summary.get("status"), "bad")
    doc.banner(level, str(summary.get("message", "")))
    n = len(definition["values"])
    values = np.asarray(definition["values"], float).reshape(n, len(paths))
    ranges = "; ".join(f"{p} from {fmt(values[:, j].min())} to {fmt(values[:, j].max())} "
                       f"({len(np.unique(values[:, j]))} values)" for j, p in enumerate(paths))
    doc.text(f"{n} points of the scene {scene}: {ranges}. Checks: {summary.get('checks')}. "
             f"Solved by {', '.join(summary.get('workers') or []) or 'nobody yet'} in {fmt(summary.get('seconds'), 3)} s"
             + (f" ({summary['resumed_points']} points were done by an earlier run)" if summary.get("resumed_points") else "")
             + ".")
    counts = summary.get("statuses") or {}
    doc.table(["status", "points"], [[k, v] for k, v in sorted(counts.items())])
    if summary.get("cross_checks"):
        doc.table(["cross-check verdict", "points"], [[k, v] for k, v in sorted(summary["cross_checks"].items())])

    if len(df):
        varying = [o for o in OUTPUTS if o in df and np.ptp(np.nan_to_num(df[o].to_numpy(float))) > 0]
        constant = [o for o in OUTPUTS if o in df and o not in varying]
        doc.heading("Outputs against the parameters")
        if constant:
            doc.text("Constant over the batch (not plotted): "
                     + ", ".join(f"{o} = {fmt(float(df[o].iloc[0]))}" for o in constant) + ".")
        for p in paths:
            if varying and df[p].nunique() > 1:
                doc.figure(f"outputs against {p}: stable filled blue, unstable open red, unlabelled grey, "
                           f"not converged x (last iterate)", _plot(df, p, [q for q in paths if q != p], varying))

    bad = df[~df["status"].isin(["converged"])] if len(df) else df
    doc.heading("Failures")
    if len(bad):
        rows = [[int(r["index"]), *[r[p] for p in paths], r["status"], r["message"]]
                for _, r in bad.head(MAX_FAILURES).iterrows()]
        doc.table(["index", *paths, "status", "message"], rows)
        if len(bad) > MAX_FAILURES:
            doc.text(f"The first {MAX_FAILURES} of {len(bad)}; all are in results.csv.")
    else:
        doc.text("None: every point converged.")

    doc.heading("Table")
    shown = ["index", *paths, "status", "energy", "force_x", "force_y", "force_z", "end_x", "end_y", "end_z",
             "start_moment_x", "start_moment_y", "start_moment_z", "stable", "cross_check", "seconds", "worker"]
    shown = [c for c in shown if c in df]
    doc.table(shown, [[_value(r[c]) for c in shown] for _, r in df.head(MAX_TABLE_ROWS).iterrows()])
    if len(df) > MAX_TABLE_ROWS:
        doc.text(f"The first {MAX_TABLE_ROWS} of {len(df)} rows; the full table is results.csv and results.parquet.")
    doc.text("Files: results.csv and results.parquet (one row per point), points/NNNNN/ (each saved point: "
             "result.json and solution.npz), batch.json (what was solved), rows.jsonl (the journal), summary.json.")
    return doc


def _value(v):
    import pandas as pd

    if v is None or (not isinstance(v, str) and pd.isna(v)):
        return None
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    return v


def write_batch_report(directory: str | os.PathLike) -> list[str]:
    """DIR/report.html and DIR/report.md of a batch directory; the names written."""
    from .write import write_document

    return write_document(directory, build(directory))
