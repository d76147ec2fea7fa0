#!/usr/bin/env python
"""The issue 17 sweep target: an arclength sweep twisting a long clamped rod (400 elements)
through 27 turns, in at most a few hundred points and under a minute.

The scene is hard case 3 (configs/hard/03-twisted-loops.yaml: clamped, the far end sliding
along the axis under a small tension) on 400 elements, its end turned from 0 to 27 turns
without switching branch (the straight twisted branch, unstable past 9.135 rad). Prints the
points, the corrector iterations, the largest and smallest step, the wall time and the
verdicts, the CPU time of the process (steadier than the wall time on a shared machine) and
each located bifurcation (value, bracket, probes and method). ``--fixed STEP`` runs the same
sweep with the step held at STEP (the old behaviour: 0.087 rad per point took 1,961 points and
about ten minutes); ``--location bisection`` locates by bisection alone; ``--json FILE`` writes
the rows' (parameter, negative eigenvalues, stable) and the bifurcations, to compare two runs
(main's and a branch's) label for label.

    python scripts/bench_twist_sweep.py [--elements 400] [--turns 27] [--fixed 0.087] [--location bisection] [--json F]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import rodopt  # noqa: E402
from rodopt.continuation.sweep import sweep  # noqa: E402

HERE = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=400)
    ap.add_argument("--turns", type=float, default=27.0)
    ap.add_argument("--fixed", type=float, default=None, help="hold the step at this many radians")
    ap.add_argument("--location", choices=("secant", "bisection"), default=None,
                    help="how the bifurcations are located (default: the sweep's, regula falsi)")
    ap.add_argument("--json", default=None, help="write the rows' (parameter, negative eigenvalues) and the bifurcations here")
    ap.add_argument("--switch", action="store_true", help="switch to the looped branch at the bifurcation")
    args = ap.parse_args()
    scene = rodopt.load_scene(HERE / "configs/hard/03-twisted-loops.yaml").with_elements(args.elements)
    to = 2 * np.pi * args.turns
    opts = dict(param="ends.end.rotation.angle", to=to, method="arclength", switch_branch=args.switch,
                max_points=5000, location=args.location)
    if args.fixed:
        opts.update(max_step=args.fixed, min_step=args.fixed * 0.999, steps=int(np.ceil(to / args.fixed)))
    t0, c0 = time.perf_counter(), time.process_time()
    result = sweep(scene, **opts)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    rows = result.rows
    steps = np.array([r["step"] for r in rows[1:]])
    its = np.array([r["iterations"] for r in rows[1:]])
    points = len(rows)
    print(f"{args.elements} elements, 0 -> {args.turns:g} turns ({to:.4g} rad), arclength{' fixed step' if args.fixed else ''}")
    print(f"  status {result.status}: {result.message}")
    print(f"  points {points}, bifurcations {len(result.bifurcations)}, wall {seconds:.1f} s "
          f"({1e3 * seconds / max(points, 1):.0f} ms per point), CPU {cpu:.1f} s")
    if len(steps):
        print(f"  step min {steps.min():.3g}, median {np.median(steps):.3g}, max {steps.max():.3g} (arclength metric); "
              f"corrector iterations median {np.median(its):.0f}, max {its.max()}")
    for b in result.bifurcations:
        print(f"  {b['kind']} at {b['parameter']:.9f} rad ({b['negative_eigenvalues_before']} -> "
              f"{b['negative_eigenvalues_after']} negative), bracket {b['bracket'][1] - b['bracket'][0]:.2g}, "
              f"{b.get('probes', b.get('bisections'))} probes ({b.get('location', 'bisection')})")
    if args.json:
        import json

        Path(args.json).write_text(json.dumps({
            "rows": [[r["parameter"], r["negative_eigenvalues"], r["stable"]] for r in rows],
            "bifurcations": [[b["parameter"], b["negative_eigenvalues_before"], b["negative_eigenvalues_after"], b["kind"]]
                             for b in result.bifurcations], "points": points, "seconds": seconds, "cpu": cpu}))
    ok_points = points <= 400
    ok_time = seconds <= 60
    print(f"  target: at most a few hundred points (<= 400): {points} -> {'MET' if ok_points else 'NOT MET'}")
    print(f"  target: under a minute: {seconds:.1f} s -> {'MET' if ok_time else 'NOT MET'} (measured on the shared machine)")


if __name__ == "__main__":
    main()
