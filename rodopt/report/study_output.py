"""A study written out: tables (Markdown, CSV, JSON), the charts (PNG) and report fragments.

matplotlib is imported here lazily, only when a chart is drawn.
"""

from __future__ import annotations

import base64
import csv
import html
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.rundir import write_json
from ..result import jsonable

if TYPE_CHECKING:  # a run's report reads the names here: the study's solvers (and scipy.special) stay unloaded
    from ..study.run import Study

JSON, CSV, MARKDOWN = "study.json", "study.csv", "study.md"
SPEED_CHART, ORDER_CHART = "speed_error.png", "error_vs_elements.png"
FRAGMENT_MD, FRAGMENT_HTML = "report_section.md", "report_section.html"

ROUTE_STYLE = {
    "variational": ("o", "C0", "variational (build + solve)"),
    "variational-repeat": ("o", "C9", "variational, problem built once"),
    "richardson": ("s", "C1", "Richardson, order 4"),
    "romberg": ("D", "C2", "Romberg, order 6"),
    "hamiltonian": ("*", "C3", "variational then Hamiltonian"),
}


def _fmt(x, spec=".2e") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x, spec)


def rows(study: Study) -> list[dict]:
    """study.csv's rows: per point the route, meshes, order, timings, iterations and errors."""
    out = []
    for p in study.points:
        row = {
            "route": p.route,
            "elements": "+".join(map(str, p.elements)),
            "order": p.order if p.order is not None else "",
            "seconds": p.seconds,
            "build_seconds": p.detail.get("build_seconds", ""),
            "solve_seconds": p.detail.get("solve_seconds", p.detail.get("hamiltonian_seconds", "")),
            "iterations": p.detail.get("iterations", ""),
            "converged": p.converged,
        }
        for m in study.reference.measures:
            row[f"error_{m}"] = p.errors.get(m, "")
        out.append(row)
    return out


def write_csv(path: Path, study: Study) -> None:
    """Write study.csv."""
    data = rows(study)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(data[0]))
        w.writeheader()
        w.writerows(data)


UNITS = {"force": "|n - n*|", "moment": "|m(0) - m*(0)|", "position": "|r(L) - r*(L)|", "frame": "end frame angle (rad)",
         "energy": "|E - E*|"}


def markdown(study: Study, *, images: bool = True) -> str:
    """study.md: the reference, the table of routes, the fitted orders, the recommendations
    (and the charts, with ``images``)."""
    ref = study.reference
    m = study.measure
    lines = [f"## Speed against error: {study.scene.name}", ""]
    lines.append(f"Reference: {ref.description} ({study.reference_source}). Ranked by the error in **{m}** "
                 f"({UNITS[m]}). Times are medians of up to {study.repeats} runs in one process"
                 " (the machine may have been shared).")
    from ..constitutive import constitutive_of
    from .document import energy_text

    lines += ["", energy_text(constitutive_of(study.scene.rod).describe())]
    lines += ["", "**Recommendation**", ""]
    lines += [f"- {r['text']}" for r in study.recommendations]
    lines += ["", "| route | N | order | time (ms) | build (ms) | solve (ms) | iterations | "
              + " | ".join(f"{k} error" for k in ref.measures) + " |",
              "|" + "---|" * (7 + len(ref.measures))]
    front = {study.points[i].label for i in study.pareto}
    for p, row in zip(study.points, rows(study)):
        ms = lambda v: _fmt(v * 1e3, ".3g") if isinstance(v, float) else "—"  # noqa: E731
        name = p.route + (" ★" if p.label in front else "") + ("" if p.converged else " (not converged)")
        errs = " | ".join(_fmt(p.errors.get(k)) for k in ref.measures)
        lines.append(f"| {name} | {row['elements']} | {row['order']} | {ms(p.seconds)} | {ms(row['build_seconds'])} | "
                     f"{ms(row['solve_seconds'])} | {row['iterations']} | {errs} |")
    lines += ["", "★ on the Pareto front (no other route is both faster and more accurate).", "",
              "**Observed orders** (log-log slope of the error against N on the finest meshes clear of rounding)", "",
              "| measure | " + " | ".join(f"{r} (declared)" for r in ("variational", "richardson", "romberg")) + " |",
              "|---|---|---|---|"]
    for name, entry in study.orders.items():
        cells = []
        for r in ("variational", "richardson", "romberg"):
            e = entry.get(r)
            cells.append("—" if e is None else f"{_fmt(e['fitted'], '.2f')} ({e['declared']})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    h = study.hamiltonian
    lines.append("")
    if not h.get("available"):
        lines.append("Hamiltonian refinement: not available in this installation (rodopt.hamiltonian).")
    elif h.get("converged"):
        lines.append(f"Hamiltonian refinement: converged from N = {h['from_elements']} in {h['seconds'] * 1e3:.3g} ms "
                     f"(status {h['status']}, residual {h['residual']:.1e}).")
    else:
        lines.append("Hamiltonian refinement: did not converge from any mesh of the ladder: "
                     + "; ".join(f"N = {a['elements']}: {a['status']}" for a in h.get("attempts", [])))
    if images:
        lines += ["", f"![speed against error]({SPEED_CHART})", "", f"![error against N]({ORDER_CHART})"]
    return "\n".join(lines) + "\n"


def speed_chart(study: Study, path: Path) -> None:
    """speed_error.png: each route's error against its wall time, the Pareto front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = study.measure
    fig, ax = plt.subplots(figsize=(7, 5))
    for route, (marker, color, label) in ROUTE_STYLE.items():
        pts = [p for p in study.route_points(route) if p.converged and p.errors.get(m, 0) > 0]
        if not pts:
            continue
        t = [p.seconds for p in pts]
        e = [p.errors[m] for p in pts]
        ax.loglog(t, e, marker=marker, color=color, label=label, linestyle="-" if route != "hamiltonian" else "none",
                  markersize=9 if route == "hamiltonian" else 5, alpha=0.9)
        for p, ti, ei in zip(pts, t, e):
            ax.annotate("+".join(map(str, p.elements)), (ti, ei), fontsize=6, xytext=(3, 3), textcoords="offset points")
    front = [study.points[i] for i in study.pareto if study.points[i].errors.get(m, 0) > 0]
    if front:
        ax.step([p.seconds for p in front], [p.errors[m] for p in front], where="post", color="k", lw=1.2,
                alpha=0.5, label="Pareto front")
    for r in study.recommendations:
        ax.axhline(r["target"], color="grey", lw=0.5, ls=":")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(f"error in {m}: {UNITS[m]}")
    ax.set_title(f"{study.scene.name}: speed against error ({study.reference_source} reference)", fontsize=10)
    ax.grid(True, which="both", alpha=0.2)
    _finish(fig, ax, path)


def _finish(fig, ax, path: Path) -> None:
    import matplotlib.pyplot as plt

    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:  # every error is zero to rounding: nothing to draw on log axes
        ax.text(0.5, 0.5, "all errors are zero to rounding", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def order_chart(study: Study, path: Path) -> None:
    """error_vs_elements.png: the errors against N, with the fitted and declared orders."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for j, name in enumerate(study.reference.measures):
        pts = [p for p in study.route_points("variational") if p.converged and p.errors.get(name, 0) > 0]
        if not pts:
            continue
        N = np.array([p.elements[0] for p in pts], float)
        e = np.array([p.errors[name] for p in pts])
        fit = study.orders.get(name, {}).get("variational", {})
        slope = fit.get("fitted", float("nan"))
        ax.loglog(N, e, "o-", color=f"C{j}", label=f"{name}: order {_fmt(slope, '.2f')}")
        used = fit.get("elements", [])
        if len(used) >= 2 and math.isfinite(slope):
            sel = np.isin(N, used)
            c = np.exp(np.mean(np.log(e[sel]) + slope * np.log(N[sel])))
            ax.loglog(N[sel], c * N[sel] ** -slope, "--", color=f"C{j}", lw=0.8)
    for route, marker in (("richardson", "s"), ("romberg", "D")):
        m = study.measure
        pts = [p for p in study.route_points(route) if p.errors.get(m, 0) > 0]
        if pts:
            ax.loglog([p.elements[0] for p in pts], [p.errors[m] for p in pts], marker, color="k", mfc="none",
                      label=f"{route} ({m}), by coarsest N")
    ax.set_xlabel("elements N")
    ax.set_ylabel("error")
    ax.set_title(f"{study.scene.name}: error against N (declared order 2)", fontsize=10)
    ax.grid(True, which="both", alpha=0.2)
    _finish(fig, ax, path)


def _embedded(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}" style="max-width:100%">'


def html_fragment(study: Study, directory: Path) -> str:
    """A self-contained HTML section (charts embedded) for the run report."""
    import re

    md = markdown(study, images=False)
    out = []
    table: list[str] = []

    def flush():
        if table:
            head, *body = [r.strip("|").split("|") for r in table if not set(r) <= set("|-")]
            out.append("<table><tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>" for r in body)
                       + "</table>")
            table.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.startswith("## "):
            out.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("- "):
            out.append(f"<p>&bull; {html.escape(line[2:])}</p>")
        elif line.strip():
            text = html.escape(line)
            out.append("<p>" + re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text) + "</p>")
    flush()
    out.append(_embedded(directory / SPEED_CHART))
    out.append(_embedded(directory / ORDER_CHART))
    return '<section class="rodopt-study">\n' + "\n".join(out) + "\n</section>\n"


def write_study(directory: Path, study: Study) -> list[str]:
    """Every file of a study into ``directory``; returns their names."""
    directory = Path(directory)
    write_json(directory / JSON, jsonable(study.to_dict()))
    write_csv(directory / CSV, study)
    (directory / MARKDOWN).write_text(markdown(study))
    speed_chart(study, directory / SPEED_CHART)
    order_chart(study, directory / ORDER_CHART)
    (directory / FRAGMENT_MD).write_text(markdown(study))
    (directory / FRAGMENT_HTML).write_text(html_fragment(study, directory))
    return [JSON, CSV, MARKDOWN, SPEED_CHART, ORDER_CHART, FRAGMENT_MD, FRAGMENT_HTML]
