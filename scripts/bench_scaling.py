#!/usr/bin/env python
"""Build and solve time against N on the clamped-clamped buckling scene (issue 2 targets).

Each N runs in a fresh process (so that peak memory is its own), repeating a cold solve
(problem cache cleared: CasADi construction included) several times; medians are printed,
with the fitted growth exponents of build, solve and total time.

    python scripts/bench_scaling.py [--sizes 100,1000,...] [--repeats 5]

Targets: N = 1,000 built and solved in < 0.5 s; N = 100,000 in < 20 s and < 4 GiB; both
times growing no faster than N^1.2. Issue 17: construction <= 2 us per element, an Ipopt
iteration <= 3 us per element; the peer is a banded LU of a matrix of the KKT system's size
(half-bandwidth 16), measured in the same process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, statistics, sys, time
import rodopt
from rodopt.variational import solve as vs
N, repeats = int(sys.argv[1]), int(sys.argv[2])
scene = rodopt.load_scene(sys.argv[3]).with_elements(N)
rows = []
for _ in range(repeats):
    vs._PROBLEMS.clear()
    t0 = time.perf_counter()
    r = vs.solve_variational(scene)
    total = time.perf_counter() - t0
    assert r.converged, r.message
    rows.append((r.build_seconds, r.solve_seconds, total, r.iterations))
med = lambda i: statistics.median(x[i] for x in rows)
# the peer of one Ipopt iteration: a banded LU (LAPACK gbsv) of a matrix of the KKT system's size
# and a half-bandwidth of two element blocks, the structure-exploiting factorisation issue 17 names
import numpy as np
from scipy.linalg import solve_banded
n, band = r.layout.n_x + r.layout.n_g, 16
ab = np.random.default_rng(0).standard_normal((2 * band + 1, n)); ab[band] += 4 * band
rhs = np.ones(n)
peer = []
for _ in range(3):
    t0 = time.perf_counter(); solve_banded((band, band), ab, rhs, check_finite=False); peer.append(time.perf_counter() - t0)
print(json.dumps({"N": N, "build": med(0), "solve": med(1), "total": med(2), "iterations": rows[0][3],
                  "banded_lu": statistics.median(peer), "kkt_size": n,
                  "force": r.equilibrium.force.tolist(),
                  "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,300,1000,3000,10000,30000,100000")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scene", default=str(ROOT / "configs" / "euler-clamped-clamped.yaml"))
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    rows = []
    print(f"{'N':>8} {'build s':>9} {'solve s':>9} {'total s':>9} {'iters':>6} {'peak GiB':>9} {'build us/el':>11} "
          f"{'iter us/el':>10} {'banded LU us/el':>15}  (medians of {args.repeats})")
    for N in sizes:
        reps = args.repeats if N <= 30000 else max(1, min(args.repeats, 3))
        out = subprocess.run([sys.executable, "-c", CHILD, str(N), str(reps), args.scene],
                             capture_output=True, text=True, env=env, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        row["build_us"] = 1e6 * row["build"] / N
        row["iteration_us"] = 1e6 * row["solve"] / max(row["iterations"], 1) / N
        print(f"{N:>8} {row['build']:>9.4f} {row['solve']:>9.4f} {row['total']:>9.4f} {row['iterations']:>6} "
              f"{row['peak_rss_gib']:>9.3f} {row['build_us']:>11.2f} {row['iteration_us']:>10.2f} "
              f"{1e6 * row['banded_lu'] / N:>15.3f}", flush=True)
    import numpy as np

    big = [r for r in rows if r["N"] >= 1000]
    if len(big) >= 2:
        logN = np.log([r["N"] for r in big])
        for key in ("build", "solve", "total"):
            slope = np.polyfit(logN, np.log([r[key] for r in big]), 1)[0]
            print(f"growth exponent of {key} time for N >= 1000: N^{slope:.2f}")
    by_n = {r["N"]: r for r in rows}
    if 1000 in by_n:
        t = by_n[1000]["total"]
        print(f"target N=1,000 total < 0.5 s: {t:.3f} s -> {'met' if t < 0.5 else 'NOT met'}")
    if by_n:
        r = by_n[max(by_n)]
        print(f"issue 17 at N = {r['N']:,}: construction {r['build_us']:.2f} us per element (target <= 2) -> "
              f"{'met' if r['build_us'] <= 2 else 'NOT met'}; per Ipopt iteration {r['iteration_us']:.2f} us per element "
              f"(target <= 3) -> {'met' if r['iteration_us'] <= 3 else 'NOT met'}, "
              f"{r['iteration_us'] / (1e6 * r['banded_lu'] / r['N']):.1f}x a banded LU of the same size")
    if 100000 in by_n:
        r = by_n[100000]
        ok = r["total"] < 20 and r["peak_rss_gib"] < 4
        print(f"target N=100,000 < 20 s and < 4 GiB: {r['total']:.2f} s, {r['peak_rss_gib']:.2f} GiB -> {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
