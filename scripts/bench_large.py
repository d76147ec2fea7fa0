#!/usr/bin/env python
"""Fine meshes against the issue 17 targets, this tree against another (main) in the same run.

Hard case 9 (configs/hard/09-100k-elements.yaml: the default scene, clamped-clamped, turned
half a turn) on 1,000 / 10,000 / 100,000 elements. Every figure comes from a fresh process
(``import rodopt`` and ``load_scene`` first, not timed), trees interleaved run for run so
that the machine's load hits both alike; medians of ``--repeats`` runs:
  - the variational solve alone (``solve_variational``): its construction (build_seconds:
    the fine mesh's problem; the coarse solve of mesh sequencing counts in the total), the
    time per Newton/Ipopt iteration on the fine mesh, both per element, and its total;
    and the time per iteration of the same solve again in that process ("again": the memory
    of its arrays already touched);
  - the whole default pipeline (``rodopt.solve`` and ``Result.to_dict``): wall time and the
    process's peak RSS;
  - the peer of one iteration: a banded LU (LAPACK gbsv, half-bandwidth 16) of a matrix of
    the KKT system's size, in the same process.
Targets: construction <= 2 us and an iteration <= 3 us per element at 100,000; the pipeline
<= 3 s and <= 1 GiB at 100,000, <= 0.2 s at 1,000.

    python scripts/bench_large.py [--peer /tmp/main-fast-large] [--sizes 1000,10000,100000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = "configs/hard/09-100k-elements.yaml"

CHILD = r"""
import json, resource, statistics, sys, time
import numpy as np
import rodopt
from rodopt.variational import solve_variational
N, what = int(sys.argv[1]), sys.argv[2]
scene = rodopt.load_scene(sys.argv[3]).with_elements(N)
out = {"N": N}
t0 = time.perf_counter()
if what == "variational":
    r = solve_variational(scene)
    out.update(seconds=time.perf_counter() - t0, build=r.build_seconds, solve=r.solve_seconds, iterations=r.iterations,
               status=r.status, converged=r.converged, force=r.equilibrium.force.tolist(), energy=float(r.equilibrium.energy))
    # the same solve again in this process: the iterations without the first touch of their memory
    # (a fresh process's large arrays cost page faults, and on a busy machine huge-page compaction)
    r2 = solve_variational(scene)
    out.update(solve_again=r2.solve_seconds, iterations_again=r2.iterations)
    from scipy.linalg import solve_banded
    n, band = r.layout.n_x + r.layout.n_g, 16
    ab = np.random.default_rng(0).standard_normal((2 * band + 1, n)); ab[band] += 4 * band
    peer = []
    for _ in range(3):
        t1 = time.perf_counter(); solve_banded((band, band), ab, np.ones(n), check_finite=False); peer.append(time.perf_counter() - t1)
    out["banded_lu"] = statistics.median(peer)
else:
    res = rodopt.solve(scene)
    d = res.to_dict()
    out.update(seconds=time.perf_counter() - t0, status=d["status"], variational=d["variational"]["status"])
out["rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def run(tree: Path, N: int, what: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), RODOPT_CACHE=str(tree / ".cache-rodopt"))
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", CHILD, str(N), what, str(tree / SCENE)],
                         capture_output=True, text=True, env=env, cwd=tree)
    if out.returncode != 0:
        return {"N": N, "error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def med(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if key in r]
    return statistics.median(vals) if vals else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer", default="/tmp/main-fast-large", help="a worktree of main (git worktree add ... main)")
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-pipeline", action="store_true")
    args = ap.parse_args()
    trees = {"this": ROOT, "main": Path(args.peer)}
    sizes = [int(x) for x in args.sizes.split(",")]
    print(f"hard case 9 ({SCENE}); medians of {args.repeats} fresh processes, trees interleaved\n")
    print(f"{'N':>8} {'tree':>5} {'route status':>34} {'iters':>5} {'build us/el':>11} {'iter us/el':>10} "
          f"{'again':>6} {'LU us/el':>8} {'variational s':>13} {'pipeline s':>10} {'peak MiB':>8}")
    summary = {}
    for N in sizes:
        rows = {t: {"variational": [], "pipeline": []} for t in trees}
        for _ in range(args.repeats):
            for t, tree in trees.items():
                rows[t]["variational"].append(run(tree, N, "variational"))
                if not args.skip_pipeline:
                    rows[t]["pipeline"].append(run(tree, N, "pipeline"))
        for t in trees:
            v, p = rows[t]["variational"], rows[t]["pipeline"]
            if not v or "error" in v[0]:
                print(f"{N:>8} {t:>5} error: {v[0].get('error') if v else '-'}")
                continue
            it = max(v[0]["iterations"], 1)
            row = {"build_us": 1e6 * med(v, "build") / N, "iter_us": 1e6 * med(v, "solve") / it / N,
                   "iter_again_us": 1e6 * med(v, "solve_again") / max(v[0]["iterations_again"], 1) / N,
                   "lu_us": 1e6 * med(v, "banded_lu") / N, "variational": med(v, "seconds"),
                   "pipeline": med(p, "seconds") if p else float("nan"),
                   "rss": max(r.get("rss_mib", 0) for r in (p or v)), "force": v[0]["force"], "energy": v[0]["energy"]}
            summary[(N, t)] = row
            print(f"{N:>8} {t:>5} {v[0]['status']:>34} {v[0]['iterations']:>5} {row['build_us']:>11.2f} "
                  f"{row['iter_us']:>10.2f} {row['iter_again_us']:>6.2f} {row['lu_us']:>8.3f} {row['variational']:>13.3f} {row['pipeline']:>10.3f} "
                  f"{row['rss']:>8.0f}", flush=True)
        if (N, "this") in summary and (N, "main") in summary:
            a, b = summary[(N, "this")], summary[(N, "main")]
            import numpy as np

            # the counter-spin about the clamp axis (z) is free: compare what it leaves unchanged
            fa, fb = np.asarray(a["force"]), np.asarray(b["force"])
            df = max(abs(np.linalg.norm(fa) - np.linalg.norm(fb)), abs(fa[2] - fb[2])) / np.linalg.norm(fb)
            de = abs(a["energy"] - b["energy"]) / abs(b["energy"])
            print(f"{'':>8} ratio this/main: variational {a['variational'] / b['variational']:.2f}x, pipeline "
                  f"{a['pipeline'] / b['pipeline']:.2f}x, peak memory {a['rss'] / b['rss']:.2f}x; |n| and n_z agree "
                  f"to {df:.1e}, the energy to {de:.1e} (relative)")
    big = summary.get((100000, "this"))
    if big:
        print(f"\nissue 17 at 100,000: construction {big['build_us']:.2f} us/el (<= 2), iteration {big['iter_us']:.2f} "
              f"us/el, {big['iter_again_us']:.2f} in a second solve (<= 3; {big['iter_us'] / big['lu_us']:.1f}x, "
              f"{big['iter_again_us'] / big['lu_us']:.1f}x the banded LU), pipeline {big['pipeline']:.2f} s (<= 3), "
              f"peak {big['rss']:.0f} MiB (<= 1024)")
    small = summary.get((1000, "this"))
    if small:
        print(f"issue 17 at 1,000: pipeline {small['pipeline']:.3f} s (<= 0.2)")


if __name__ == "__main__":
    main()
