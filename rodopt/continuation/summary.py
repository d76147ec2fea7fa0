"""What a sweep found, as data (summary.json, the report) and in plain words (the CLI)."""

from __future__ import annotations

import numpy as np


def _iterations(rows: list[dict], solver: str) -> dict:
    its = [r["iterations"] for r in rows[1:] if r["solver"] == solver]
    if not its:
        return {}
    return {"steps": len(its), "mean": float(np.mean(its)), "median": float(np.median(its)), "max": int(np.max(its))}


def summary(result, *, extras: dict | None = None) -> dict:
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
                                            "negative_eigenvalues_after") if k in b} for b in result.bifurcations],
        "iterations_per_step": {"newton": _iterations(rows, "newton"), "ipopt": _iterations(rows, "ipopt")},
        "seconds": result.seconds,
    }
    out.update(extras or {})
    return out


def summary_lines(result, out_dir) -> list[str]:
    d = summary(result)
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
    for b in result.bifurcations:
        change = f"negative eigenvalues {b['negative_eigenvalues_before']} -> {b['negative_eigenvalues_after']}"
        extra = f", switched to branch {b['new_branch']}" if b.get("switched") else ""
        lines.append(f"  {b['kind']} at {s.param} = {b['parameter']:.10g} ({change}{extra})")
    if not result.bifurcations:
        lines.append("  no change of stability along the branch")
    lines.append(f"  wrote {out_dir} (report: {out_dir}/report.html)")
    return lines
