#!/usr/bin/env python
"""Rendering times: the backend probe, each view, the panel, an animation frame, rod.vtp.

Each repeat runs in a fresh process, as `rodopt run` does (so the first image pays for the
OpenGL context); medians over the repeats are printed.

    python scripts/bench_render.py [--repeats 5] [--size 800x600]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
import rodopt
from rodopt.render import animate, render
from rodopt.render.backend import select_backend
from rodopt.scene.schema import Render
W, H = (int(x) for x in sys.argv[1].split("x"))
scene = rodopt.load_scene(sys.argv[2])
eq = rodopt.solve(scene).equilibrium
t = time.perf_counter()
backend = select_backend()
probe = time.perf_counter() - t
options = Render(size=(W, H))
with tempfile.TemporaryDirectory() as tmp:
    report = render(eq, tmp, scene=scene, options=options, title=scene.name)
    eqs = [rodopt.solve(scene.replace("ends.end.rotation.angle", a)).equilibrium for a in (3.0, 3.1, 3.2, 3.3, 3.4, 3.5)]
    t = time.perf_counter()
    animate(eqs, Path(tmp) / "a.gif", scene=scene, options=options)
    frames = (time.perf_counter() - t) / len(eqs)
out = {"backend": backend.label, "probe": probe, **report.seconds, "animation frame": frames}
out.pop("probe", None); out["probe"] = probe
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--size", default="800x600")
    ap.add_argument("--scene", default=str(ROOT / "rodopt" / "data" / "default.yaml"))
    args = ap.parse_args()
    runs = []
    for _ in range(args.repeats):
        done = subprocess.run([sys.executable, "-c", CHILD, args.size, args.scene], capture_output=True, text=True, cwd=ROOT,
                              env={"PYTHONPATH": str(ROOT), **__import__("os").environ})  # fmt: skip
        if done.returncode != 0:
            sys.exit(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"child failed ({done.returncode})")
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"backend {runs[0]['backend']}, {args.size} per view, default scene, medians of {args.repeats} fresh processes:")
    for key in runs[0]:
        if key != "backend":
            print(f"  {key:<18} {statistics.median(r[key] for r in runs):7.3f} s")
    print("  (the first view includes creating the OpenGL context; the panel is the views composed, not rendered again)")


if __name__ == "__main__":
    main()
