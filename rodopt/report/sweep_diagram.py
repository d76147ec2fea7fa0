"""The bifurcation diagram of a sweep (matplotlib, imported only here and only when drawn)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..continuation.point import AXES, VECTORS
from ..scene.paths import unit_of

_SPEC = re.compile(r"^(?P<name>[a-z_]+)(\[(?P<i>[0-2])\])?$")


def response_column(spec: str | None, rows: list[dict]) -> str:
    """The branch.csv column a response spec names ('force[2]' -> 'force_z'); the default is
    the force or end-moment component that varies most along the branch."""
    if spec:
        m = _SPEC.match(spec.strip())
        if m and m.group("name") in VECTORS and m.group("i") is not None:
            return f"{m.group('name')}_{AXES[int(m.group('i'))]}"
        if m and m.group("i") is None and rows and m.group("name") in rows[0]:
            return m.group("name")
        return ""
    candidates = [f"{n}_{a}" for n in ("force", "end_moment", "start_moment") for a in AXES]
    spread = {c: np.ptp([r[c] for r in rows]) if rows else 0.0 for c in candidates}
    best = max(spread, key=spread.get)
    return best if spread[best] > 0 else "energy"


def _segments(rows: list[dict]):
    """(stable, rows) runs along each branch, split where the label changes; each run takes
    the first row of the next so that the curve is continuous."""
    branches: dict[int, list[dict]] = {}
    for r in rows:
        branches.setdefault(r["branch"], []).append(r)
    for rs in branches.values():
        start = 0
        for i in range(1, len(rs) + 1):
            if i == len(rs) or rs[i]["stable"] != rs[start]["stable"]:
                yield bool(rs[start]["stable"]), rs[start:i + 1]
                start = i


def _value_at(record: dict, column: str, rows: list[dict]) -> float:
    """The response at a located fold or bifurcation: from the record where it has it, else
    from the row nearest along the branch (a branch can take several values at one parameter)."""
    name, _, axis = column.rpartition("_")
    if name in ("force", "end_moment") and axis in AXES and name in record:
        return float(record[name][AXES.index(axis)])
    if column == "energy" and "energy" in record:
        return float(record["energy"])
    same = [r for r in rows if r["branch"] == record["branch"]] or rows
    return float(min(same, key=lambda r: abs(r["arclength"] - record["arclength"]))[column])


def diagram(rows: list[dict], bifurcations: list[dict], param: str, path: Path, *, response: str | None = None) -> str:
    """Write the diagram; returns the column plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    column = response_column(response, rows) or "energy"
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for stable, seg in _segments(rows):
        colour = colours[seg[0]["branch"] % len(colours)]
        style = "-" if stable else "--"
        v = [r["parameter"] for r in seg]
        ax.plot(v, [r[column] for r in seg], style, color=colour, lw=1.8)
        bx.plot(v, [r["lowest_eigenvalue"] for r in seg], style, color=colour, lw=1.4)
    through = [r for r in rows if r.get("self_intersects")]
    if through:
        ax.plot([r["parameter"] for r in through], [r[column] for r in through], "x", color="#c0392b", ms=5,
                mew=1.2, label="passes through itself", zorder=3)
        ax.legend(fontsize=8, loc="best")
    for b in bifurcations:
        marker = "v" if b["kind"] == "fold" else "o"
        y = _value_at(b, column, rows)
        ax.plot([b["parameter"]], [y], marker, color="k", ms=7, mfc="none")
        label = b["kind"] + {"mirror": " (mirror image)", "turned": " (again)"}.get(b.get("image"), "")
        ax.annotate(label, (b["parameter"], y), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_ylabel(column)
    # two short lines: a long key path on one line ran off the figure
    ax.set_title(f"{column} against {param}\nstable solid, unstable dashed", fontsize=10)
    bx.axhline(0.0, color="0.6", lw=0.8)
    bx.set_ylabel("lowest eigenvalue")
    unit = unit_of(param)
    bx.set_xlabel(f"{param} [{unit}]" if unit else param)
    for a in (ax, bx):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return column
