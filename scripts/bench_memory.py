#!/usr/bin/env python
"""Peak resident memory of rodopt.solve (solve, stability, Hamiltonian cross-check) against N:
the figures behind rodopt.scene.memory's estimate (16 KiB per element above 512 MiB).

Each N runs in a fresh process on the clamped-clamped buckling scene; the slope of peak RSS
against N is the memory per element.

    python scripts/bench_memory.py [--sizes 10000,40000]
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
import json, resource, sys, time
import rodopt
N = int(sys.argv[1])
scene = rodopt.load_scene(sys.argv[2]).with_elements(N)
t0 = time.perf_counter()
r = rodopt.solve(scene)
print(json.dumps({"N": N, "status": r.variational.status, "seconds": time.perf_counter() - t0,
                  "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,40000")
    ap.add_argument("--scene", default=str(ROOT / "configs" / "euler-clamped-clamped.yaml"))
    args = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    rows = []
    for N in (int(x) for x in args.sizes.split(",")):
        out = subprocess.run([sys.executable, "-c", CHILD, str(N), args.scene], capture_output=True, text=True,
                             env=env, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"N = {N:>7}: peak RSS {row['peak_rss_mib']:8.1f} MiB, {row['seconds']:.1f} s ({row['status']})", flush=True)
    if len(rows) >= 2:
        a, b = rows[0], rows[-1]
        per = (b["peak_rss_mib"] - a["peak_rss_mib"]) * 1024 / (b["N"] - a["N"])
        base = a["peak_rss_mib"] - per * a["N"] / 1024
        print(f"{per:.1f} KiB per element above {base:.0f} MiB (rodopt.scene.memory assumes 16 KiB above 512 MiB)")


if __name__ == "__main__":
    main()
