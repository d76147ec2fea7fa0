"""What a sweep found, as data (summary.json, the report) and in plain words (the CLI)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import os

    from .sweep import SweepResult


def _iterations(rows: list[dict], solver: str) -> dict:
    its = [r["iterations"] for r in rows[1:] if r["solver"] == solver]
    if not its:
        return {}
    return {"steps": len(its), "mean": float(np.mean(its)), "median": float(np.median(its)), "max": int(np.max(its))}


def _runs(rows: list[dict]) -> list[list[float]]:
    """[first, last] parameter of each run of consecutive rows (same branch) that pass through themselves."""
    runs: list[list[float]] = []
    previous = None
    for r in rows:
        if r.get("self_intersects"):
            if previous is not None and previous.get("self_intersects") and previous["branch"] == r["branch"]:
                runs[-1][1] = r["parameter"]
            else:
                runs.append([r["parameter"], r["parameter"]])
        previous = r
    return runs


def self_intersection(rows: list[dict], radius: float | None) -> dict:
    """Where along the branch the rod passes through itself (branch.csv's self_intersects)."""
    hit = [r for r in rows if r.get("self_intersects")]
    distances = [r["min_distance"] for r in rows if np.isfinite(r.get("min_distance", np.nan))]
    out = {
        "radius": radius,
        "points": len(hit),
        "stable_points": sum(1 for r in hit if r["stable"]),
        "parameter_ranges": _runs(rows),
        "min_distance": min(distances) if distances else None,
        "warning": None,
    }
    if hit:
        who = f"the rod (radius {radius:g}) passes through itself" if radius is not None else "the rod's centre line crosses itself"
        out["warning"] = (f"{who} at {len(hit)} of {len(rows)} points "
                          f"({out['stable_points']} of them labelled stable): rodopt does not model contact, "
                          "those shapes are not physical")
    return out


def summary(result: SweepResult, *, radius: float | None = None, extras: dict | None = None) -> dict:
    """summary.json of a sweep (``radius``: the rod's, as used for the self-intersection test)."""
    s = result.settings
    rows = result.rows
    values = [r["parameter"] for r in rows]
    stable = [r for r in rows if r["stable"]]
    out = {
        "status": result.status,
        "message": result.message,
        "parameter": s.param,
        "from": s.start,
        "to": s.to,
        "method": s.method,
        "points": len(rows),
        "branches": len({r["branch"] for r in rows}),
        "range_covered": [min(values), max(values)] if values else None,
        "last_parameter": values[-1] if values else None,
        "stable_points": len(stable),
        "unstable_points": len(rows) - len(stable),
        "bifurcations": [{k: b[k] for k in ("parameter", "kind", "negative_eigenvalues_before",
                                            "negative_eigenvalues_after", "image_of", "image") if k in b}
                         for b in result.bifurcations],
        "iterations_per_step": {"newton": _iterations(rows, "newton"), "ipopt": _iterations(rows, "ipopt")},
        "self_intersection": self_intersection(rows, radius),
        "seconds": result.seconds,
    }
    out.update(extras or {})
    return out


def kind_at(bifurcations: list[dict], k: int, param: str) -> str:
    """'fold at PARAM = v' of the k-th located point."""
    return f"{bifurcations[k]['kind']} at {param} = {bifurcations[k]['parameter']:.10g}"


IMAGE = {"mirror": "the mirror image of", "turned": "turned about the axis, the same state as"}


def counted(bifurcations: list[dict]) -> str:
    """'1 bifurcation, 2 folds with 2 mirror images': what was located, images of the same
    fold (rodopt.continuation.mirror) counted apart from it."""
    parts = []
    for kind in ("bifurcation", "fold"):
        own = sum(1 for b in bifurcations if b["kind"] == kind and "image_of" not in b)
        if not own:
            continue
        text = f"{own} {kind}{'s' if own > 1 else ''}"
        images = []
        for image, one, many in (("mirror", "mirror image", "mirror images"),
                                 ("turned", "copy turned about the axis", "copies turned about the axis")):
            n = sum(1 for b in bifurcations if b["kind"] == kind and b.get("image") == image)
            if n:
                images.append(f"{n} {one if n == 1 else many}")
        parts.append(text + (" with " + " and ".join(images) if images else ""))
    return ", ".join(parts)


def summary_lines(result: SweepResult, out_dir: str | os.PathLike, *, radius: float | None = None) -> list[str]:
    """What the CLI prints at the end of a sweep."""
    d = summary(result, radius=radius)
    s = result.settings
    head = {
        "completed": f"sweep of {s.param} from {s.start:.8g} to {s.to:.8g}: completed",
        "closed": f"sweep of {s.param} from {s.start:.8g}: completed, the branch is a closed loop",
        "lost": "sweep LOST THE BRANCH",
        "interrupted": "sweep interrupted",
        "max_points": "sweep stopped at its point limit",
    }[result.status]
    lines = [head, f"  {result.message}"] if result.message else [head]
    lines.append(f"  {d['points']} points ({d['stable_points']} stable, {d['unstable_points']} unstable) on "
                 f"{d['branches']} branch{'es' if d['branches'] > 1 else ''}, {s.method} continuation, {d['seconds']:.1f} s")
    for solver, it in d["iterations_per_step"].items():
        if it:
            lines.append(f"  {solver} iterations per step: mean {it['mean']:.2f}, max {it['max']}")
    if result.bifurcations:
        lines.append(f"  located: {counted(result.bifurcations)}")
    for b in result.bifurcations:
        change = f"negative eigenvalues {b['negative_eigenvalues_before']} -> {b['negative_eigenvalues_after']}"
        extra = f", switched to branch {b['new_branch']}" if b.get("switched") else ""
        if "image_of" in b:
            extra += f"; {IMAGE[b['image']]} the {kind_at(result.bifurcations, b['image_of'], s.param)}"
        lines.append(f"  {b['kind']} at {s.param} = {b['parameter']:.10g} ({change}{extra})")
    if not result.bifurcations:
        lines.append("  no change of stability along the branch")
    contact = d["self_intersection"]
    if contact["warning"]:
        where = ", ".join(f"{a:.6g}" if a == b else f"{a:.6g} to {b:.6g}" for a, b in contact["parameter_ranges"])
        lines.append(f"  WARNING: {contact['warning']} ({s.param} = {where})")
    lines.append(f"  wrote {out_dir} (report: {out_dir}/report.html)")
    return lines
