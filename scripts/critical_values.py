#!/usr/bin/env python
"""Critical loads and twists located by rodopt sweep, against theory, on three meshes.

For each case: a pseudo-arclength sweep of the load (or twist) from zero, the first change
of the Morse index located by bisection; its relative error on N = 16, 32, 64 (or --meshes),
the observed order, and Richardson's (4 a_2h - a_h)/3 from the two finest.

    python scripts/critical_values.py [--meshes 16,32,64]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="16,32,64")
    args = ap.parse_args()
    from analytic import euler_load, twisted_rod_critical_moment
    from test_stability import compressed, twisted

    from rodopt.continuation.sweep import sweep
    from rodopt.scene import build_scene

    Ns = [int(n) for n in args.meshes.split(",")]
    cases = [(f"Euler {ends}", euler_load(ends), lambda N, e=ends, P=euler_load(ends): (
        compressed(e, 0.0, N), "ends.end.force[2]", -1.3 * P, lambda b: -b["parameter"]))
        for ends in ("clamped-clamped", "pinned-pinned", "clamped-free", "clamped-pinned")]
    M = twisted_rod_critical_moment("clamped")
    cases.append(("twisted clamped M L/K", M, lambda N: (twisted("clamped", 0.0, N), "ends.end.rotation.angle", 1.2 * M,
                                                        lambda b: b["end_moment"][2])))
    print(f"{'case':28s} {'theory':>10s} " + " ".join(f"{'N=' + str(n):>12s}" for n in Ns) + f" {'order':>6s} {'Richardson':>12s}")
    for name, exact, make in cases:
        values, its = [], []
        for N in Ns:
            mapping, param, to, read = make(N)
            r = sweep(build_scene(mapping), param=param, to=to, steps=4, method="arclength")
            values.append(read(r.bifurcations[0]))
            its += [row["iterations"] for row in r.rows[1:]]
        err = np.abs(np.array(values) - exact) / exact
        order = -np.polyfit(np.log(Ns), np.log(err), 1)[0]
        rich = (4 * values[-1] - values[-2]) / 3
        print(f"{name:28s} {exact:10.6f} " + " ".join(f"{v:12.6f}" for v in values)
              + f" {order:6.2f} {rich:12.7f}   (rel. errors {', '.join(f'{e:.1e}' for e in err)};"
              f" Newton iterations per step {np.mean(its):.2f})")


if __name__ == "__main__":
    main()
