#!/usr/bin/env python
"""Cost of the stability label (issue 6) against N, beside the solve it labels.

For each N: one converged solve of the scene, then the stability computed several times:
the full label (inertia by the bordered sparse LDL^T, lowest eigenvalues by shift-invert
Lanczos, zero modes) and the inertia alone (what bisection uses). Medians are printed,
with the fitted growth exponents.

    python scripts/bench_stability.py [--sizes 1000,10000,100000] [--repeats 5] [--scene PATH]

The default scene is configs/euler-clamped-clamped.yaml (a buckled clamped rod, with the
counter-spin zero mode); the machine's other load makes single timings noisy.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def measure(scene, repeats: int) -> dict:
    from rodopt.stability import negative_count, stability_of
    from rodopt.variational.solve import problem_for, solve_variational

    t0 = time.perf_counter()
    r = solve_variational(scene)
    solve = time.perf_counter() - t0
    assert r.converged, r.message
    problem, _ = problem_for(r.layout)
    full, count = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        st = stability_of(r)
        full.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        negative_count(problem, r.x, r.p, r.lam_g, r.gauges)
        count.append(time.perf_counter() - t0)
    return {"N": scene.discretisation.elements, "solve": solve, "stability": statistics.median(full),
            "inertia_only": statistics.median(count), "negative": st.negative_eigenvalues,
            "lowest": st.smallest_eigenvalues[:2], "zero_modes": [m["symmetry"] for m in st.zero_modes]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scene", default=str(ROOT / "configs" / "euler-clamped-clamped.yaml"))
    args = ap.parse_args()
    import rodopt

    base = rodopt.load_scene(args.scene)
    rows = []
    for N in (int(s) for s in args.sizes.split(",")):
        scene = base.with_elements(N)
        if N > 5000:
            scene = scene.replace("discretisation.coarse_to_fine", 1000)
        row = measure(scene, args.repeats)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if len(rows) > 1:
        N = np.array([r["N"] for r in rows], float)
        for key in ("stability", "inertia_only", "solve"):
            slope = np.polyfit(np.log(N), np.log([r[key] for r in rows]), 1)[0]
            print(f"{key}: grows as N^{slope:.2f}")


if __name__ == "__main__":
    main()
