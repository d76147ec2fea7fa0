#!/usr/bin/env python
"""The default scene through the paths a refactoring touches, on two source trees in one run.

Each round runs a fresh interpreter per tree (alternating, so both see the same load):
rodopt.solve of the built-in default scene (first call after the imports, then repeated),
the same scene with ``solver.method: newton`` (Newton on the KKT system), and a 4-step
continuation sweep of the far clamp's angle (the KKT system as corrector). It prints the
medians per tree, their ratio, and whether the answers agree (they must, to rounding).

    git archive <commit> rodopt | tar -x -C /tmp/before
    python scripts/bench_before_after.py --before /tmp/before [--rounds 5]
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

CHILD = """
import json, time
t0 = time.perf_counter()
import rodopt
from rodopt.continuation import sweep
imports = time.perf_counter() - t0
from pathlib import Path
scene = rodopt.load_scene(str(Path(rodopt.__file__).parent / "data" / "default.yaml"))
t0 = time.perf_counter(); r = rodopt.solve(scene); first = time.perf_counter() - t0
rep = []
for _ in range(3):
    t0 = time.perf_counter(); r = rodopt.solve(scene); rep.append(time.perf_counter() - t0)
d = r.to_dict()["variational"]
t0 = time.perf_counter(); n = rodopt.solve(scene.replace("solver.method", "newton")); newton = time.perf_counter() - t0
dn = n.to_dict()["variational"]
t0 = time.perf_counter()
sw = sweep(scene, param="ends.end.rotation.angle", to=3.3, steps=4)
swept = time.perf_counter() - t0
print(json.dumps({"imports": imports, "first": first, "repeated": sorted(rep)[1], "newton": newton, "sweep": swept,
                  "tip": d["end_position"], "force": d["force"], "newton_tip": dn["end_position"],
                  "newton_status": dn["status"], "sweep_status": sw.status, "sweep_rows": len(sw.rows),
                  "sweep_last": [sw.rows[-1][k] for k in ("parameter", "force_x", "force_y", "force_z", "negative_eigenvalues")]}))
"""

KEYS = ("imports", "first", "repeated", "newton", "sweep")


def run(tree: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, cwd="/tmp")
    if p.returncode:
        raise SystemExit(f"{tree}: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", type=Path, required=True, help="a source tree holding rodopt/ (the peer)")
    ap.add_argument("--after", type=Path, default=ROOT)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    trees = {"before": a.before, "after": a.after}
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(a.rounds):
        for k, tree in trees.items():
            runs[k].append(run(tree))
    print(f"medians of {a.rounds} fresh processes per tree, alternating (seconds; measured on the shared machine)")
    print(f"{'':10s}" + "".join(f"{k:>11s}" for k in KEYS))
    med = {k: {m: statistics.median(r[m] for r in runs[k]) for m in KEYS} for k in trees}
    for k in trees:
        print(f"{k:10s}" + "".join(f"{med[k][m]:11.4f}" for m in KEYS))
    print(f"{'after/bef':10s}" + "".join(f"{med['after'][m] / med['before'][m]:11.3f}" for m in KEYS))
    b, c = runs["before"][0], runs["after"][0]
    same = {key: b[key] == c[key] for key in ("tip", "force", "newton_tip", "newton_status", "sweep_status",
                                                "sweep_rows", "sweep_last")}
    print("answers identical:", all(same.values()), {k: v for k, v in same.items() if not v})


if __name__ == "__main__":
    main()
