#!/usr/bin/env python
"""Everything after the variational solve at large N (issue 17), against another tree (main)
in the same run: the stability label, the Hamiltonian cross-check, the engineering summary
and Result.to_dict, on hard case 9 (configs/hard/09-100k-elements.yaml: the default scene,
clamped-clamped, turned half a turn) at 1,000 / 30,000 / 100,000 elements.

Each (tree, N) runs in a fresh process: ``import rodopt`` + load_scene, one rodopt.solve (its
first-call time and the process's peak RSS: the whole default pipeline), then each stage again
on that result --repeats times (median wall time, inside rodopt's one-BLAS-thread context as
rodopt.solve runs them), and once more under tracemalloc for the stage's own peak of
allocations (numpy's and Python's; CasADi's own buffers are not seen). The trees alternate
run by run so that the shared machine's load hits both alike; read the ratios.

    python scripts/bench_checks.py [--peer /tmp/main-tree] [--sizes 1000,30000,100000] [--repeats 3] [--fresh 1]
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
import json, resource, statistics, sys, time, tracemalloc
t0 = time.perf_counter()
import rodopt
scene = rodopt.load_scene({scene!r}).with_elements({N})
t1 = time.perf_counter()
result = rodopt.solve(scene)
first = time.perf_counter() - t1
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
from rodopt.checks.crosscheck import cross_check
from rodopt.stability import stability_of
from rodopt.summary import engineering_summary
from rodopt.threads import blas_threads
v = result.variational
summary = result.summary  # the first, cached; the stage below recomputes it
stages = {{
    "label": lambda: stability_of(v),
    "cross-check": lambda: cross_check(result.scene, v),
    "summary": lambda: engineering_summary(result.scene, result.equilibrium),
    "to_dict": lambda: result.to_dict(),
}}
out = {{"first": first, "import_and_load": t1 - t0, "rss_mb": rss, "status": result.status,
        "label": v.stability.label, "negative": v.stability.negative_eigenvalues,
        "lowest": v.stability.smallest_eigenvalues[:2], "cross_check": result.sections.get("cross_check"),
        "min_distance": summary["self_intersection"]["min_distance"], "seconds": {{}}, "peak_mb": {{}}}}
with blas_threads():
    for name, f in stages.items():
        ts = []
        for _ in range({repeats}):
            t = time.perf_counter(); f(); ts.append(time.perf_counter() - t)
        out["seconds"][name] = statistics.median(ts)
        tracemalloc.start(); f(); out["peak_mb"][name] = tracemalloc.get_traced_memory()[1] / 2**20; tracemalloc.stop()
print(json.dumps(out))
"""


def run(tree: Path, N: int, repeats: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg",
           "RODOPT_CACHE": os.environ.get("RODOPT_CACHE", str(tree / ".cache-rodopt"))}
    code = CHILD.format(scene=str(tree / SCENE), N=N, repeats=repeats)
    p = subprocess.run([sys.executable, "-c", code], env=env, cwd=tree, capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"{tree} N={N}: exit {p.returncode}\n{p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer", type=Path, default=None, help="a second worktree (main) measured in the same run")
    ap.add_argument("--sizes", default="1000,30000,100000")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each stage per process")
    ap.add_argument("--fresh", type=int, default=1, help="fresh processes per tree and size")
    args = ap.parse_args()
    trees = {"this": ROOT, **({"peer": args.peer.resolve()} if args.peer else {})}
    sizes = [int(x) for x in args.sizes.split(",")]
    print(f"trees: {', '.join(f'{k} = {v}' for k, v in trees.items())}; load average {os.getloadavg()[0]:.1f}\n")
    for N in sizes:
        runs: dict[str, list[dict]] = {k: [] for k in trees}
        for _ in range(args.fresh):
            for name, tree in trees.items():  # interleaved
                runs[name].append(run(tree, N, args.repeats))
        med = {k: {s: statistics.median(r["seconds"][s] for r in v) for s in v[0]["seconds"]} for k, v in runs.items()}
        print(f"## {N:,} elements (load average {os.getloadavg()[0]:.1f})\n")
        print("| stage | " + " | ".join(f"{k} s (peak MiB)" for k in trees) + (" | this / peer |" if "peer" in trees else " |"))
        print("|---" * (len(trees) + 1 + ("peer" in trees)) + "|")
        for s in med["this"]:
            cells = [f"{med[k][s]:.3f} ({statistics.median(r['peak_mb'][s] for r in runs[k]):.0f})" for k in trees]
            ratio = f" | {med['this'][s] / med['peer'][s]:.2f}x" if "peer" in trees else ""
            print(f"| {s} | " + " | ".join(cells) + ratio + " |")
        first = {k: statistics.median(r["first"] for r in v) for k, v in runs.items()}
        rss = {k: statistics.median(r["rss_mb"] for r in v) for k, v in runs.items()}
        cells = [f"{first[k]:.2f} s, {rss[k]:.0f} MiB" for k in trees]
        ratio = f" | {first['this'] / first['peer']:.2f}x" if "peer" in trees else ""
        print("| whole pipeline, first call (peak RSS) | " + " | ".join(cells) + ratio + " |\n")
        for k, v in runs.items():
            r = v[0]
            print(f"- {k}: {r['status']}, {r['label']} (Morse index {r['negative']}, lowest {r['lowest']}), "
                  f"cross-check {r['cross_check']}, closest approach {r['min_distance']}")
        print()


if __name__ == "__main__":
    main()
