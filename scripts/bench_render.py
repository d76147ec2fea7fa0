#!/usr/bin/env python
"""Rendering times: the backend probe, each view, the panel, an animation frame, rod.vtp.

Each repeat runs in a fresh process, as `rodopt run` does (so the first image pays for the
OpenGL context); medians over the repeats are printed.

    python scripts/bench_render.py [--repeats 5] [--size 800x600]

With ``--peer DIR`` (another checkout of rodopt, e.g. ``git worktree add /tmp/main-pictures
main``): the wall time of ``rodopt run`` of the default scene (the README's quick start) with
pictures (as a user runs it, RODOPT_PLOTS_PROCESS unset, then with the report's plots forced
into a second process and into the run's own) and with ``--no-render``, this tree and the peer
interleaved run for run in fresh processes, medians and ratios; both trees byte-compiled first
(compileall, as an installed package is, whatever PYTHONDONTWRITEBYTECODE says); then the split of a run's picture part in one fresh process per
repeat (importing pyvista, or vtk's rendering where the tree draws with vtk alone, the backend probe, the drawing and its PNGs, the report with its
plots), each tree's own code:

    python scripts/bench_render.py --peer /tmp/main-pictures [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import os
import subprocess
import sys
import tempfile
import time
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


# One `rodopt run` split into its stages, timed in one fresh process (the run's own functions
# in the run's order; select_backend timed alone, so render_run finds it chosen).
SPLIT = r"""
import json, sys, tempfile, time
from pathlib import Path
c = time.perf_counter
t = c()
import rodopt
from rodopt.io.hamiltonian import write_hamiltonian
from rodopt.io.rundir import write_result
from rodopt.run import solve
scene = rodopt.load_scene(sys.argv[1])
out = {"import rodopt": c() - t}
t = c(); result = solve(scene, progress=False); out["solve"] = c() - t
stage = Path(tempfile.mkdtemp())
t = c(); write_result(stage, result); out["result.json, arrays"] = c() - t
t = c()
try:  # a tree that draws with vtk alone (rodopt.render.meshes) imports vtk's rendering, not pyvista
    import rodopt.render.meshes
    import vtkmodules.vtkRenderingOpenGL2, vtkmodules.vtkRenderingFreeType, vtkmodules.vtkRenderingAnnotation, vtkmodules.vtkFiltersSources
except ImportError:
    import pyvista; pyvista.Plotter
out["import pyvista / vtk"] = c() - t
from rodopt.render.backend import select_backend
t = c(); select_backend(); out["probe"] = c() - t
from rodopt.render.outputs import render_run
t = c(); render_run(stage, result); out["draw + PNGs"] = c() - t
t = c(); write_hamiltonian(stage, result); out["hamiltonian.npz"] = c() - t
from rodopt.report import write_report
t = c(); write_report(stage); out["report + plots"] = c() - t
import resource
cpu = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
out["CPU, whole process"] = sum(r.ru_utime + r.ru_stime for r in cpu)  # the probe's child included
print(json.dumps(out))
"""


def timed_run(tree: Path, flags: list[str], extra: dict | None = None, base: dict | None = None) -> float:
    """Wall seconds of one `rodopt run` of the default scene with ``tree``'s code (environment ``base``,
    default this one's, and ``extra``)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**(os.environ if base is None else base), "PYTHONPATH": str(tree), "MPLBACKEND": "Agg", **(extra or {})}
        t = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "rodopt", "run", "--out", str(Path(tmp) / "r"), "--quiet", *flags],
                              cwd=tree, env=env, capture_output=True, text=True)  # fmt: skip
        seconds = time.perf_counter() - t
    if done.returncode != 0:
        sys.exit(f"rodopt run {' '.join(flags)} in {tree} failed ({done.returncode}): {done.stderr.strip()[-300:]}")
    return seconds


def split(tree: Path, scene: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg", "RODOPT_PLOTS_PROCESS": "0"}
    done = subprocess.run([sys.executable, "-c", SPLIT, scene], cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"split in {tree} failed: {done.stderr.strip()[-300:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def against(peer: Path, repeats: int, scene: str) -> None:
    """`rodopt run` wall times, this tree against ``peer``, interleaved; then the split."""
    trees = {"this tree": ROOT, "peer": peer}
    import compileall

    for tree in trees.values():  # as an installed package is (and bench_default.py does), whatever PYTHONDONTWRITEBYTECODE says
        compileall.compile_dir(str(tree / "rodopt"), quiet=1)
    # as a user runs it (RODOPT_PLOTS_PROCESS unset: auto, a second process for the report's plots where a
    # core is free), then forced either way (rodopt.report.ahead); the peer as a user runs it
    unset = {k: v for k, v in os.environ.items() if k != "RODOPT_PLOTS_PROCESS"}
    variants = {"this tree (auto)": (ROOT, {}), "this tree, plots in a 2nd process": (ROOT, {"RODOPT_PLOTS_PROCESS": "1"}),
                "this tree, plots in-process": (ROOT, {"RODOPT_PLOTS_PROCESS": "0"}), "peer": (peer, {})}
    print(f"load average at the start: {' '.join(f'{x:.1f}' for x in os.getloadavg())} ({os.cpu_count()} cores)")
    for flags, target in (([], 2.5), (["--no-render"], 1.5)):
        runs = variants if not flags else {k: v for k, v in variants.items() if "plots" not in k}
        times = {name: [] for name in runs}
        for _ in range(repeats):
            for name, (tree, extra) in runs.items():
                times[name].append(timed_run(tree, flags, extra, base=unset))
        med = {name: statistics.median(v) for name, v in times.items()}
        label = " ".join(flags) or "with pictures"
        print(f"rodopt run {label}, median of {repeats} fresh runs (target <= {target:g} s), interleaved:")
        for name in runs:
            print(f"  {name:<34} {med[name]:6.2f} s  ratio to peer {med[name] / med['peer']:.2f}   runs: "
                  + " ".join(f"{x:.2f}" for x in times[name]))
    splits = {name: [] for name in trees}
    for _ in range(repeats):
        for name, tree in trees.items():
            splits[name].append(split(tree, scene))  # the report's plots in-process: the stages one after the other
    print(f"split of one run in a fresh process, medians of {repeats} (s):")
    print(f"  {'stage':<22} {'this tree':>9} {'peer':>9}")
    for key in splits["this tree"][0]:
        a, b = (statistics.median(r[key] for r in splits[name]) for name in trees)
        print(f"  {key:<22} {a:9.3f} {b:9.3f}")
    pictures = ("import pyvista / vtk", "probe", "draw + PNGs", "report + plots")
    a, b = (statistics.median(sum(r[k] for k in pictures) for r in splits[name]) for name in trees)
    print(f"  {'pictures (the 4 above)':<22} {a:9.3f} {b:9.3f}  ratio {a / b:.2f}")
    print(f"load average at the end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--size", default="800x600")
    ap.add_argument("--scene", default=str(ROOT / "rodopt" / "data" / "default.yaml"))
    ap.add_argument("--peer", type=Path, help="another rodopt checkout: time `rodopt run` against it (see above)")
    args = ap.parse_args()
    if args.peer is not None:
        against(args.peer.resolve(), args.repeats, args.scene)
        return
    runs = []
    for _ in range(args.repeats):
        done = subprocess.run([sys.executable, "-c", CHILD, args.size, args.scene], capture_output=True, text=True, cwd=ROOT,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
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
