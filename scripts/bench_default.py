#!/usr/bin/env python
"""The default path against the issue 17 targets, side by side in one run (medians).

  1. alpha = 3 cantilever (configs/cantilever-alpha3.yaml), rodopt.solve(scene) with every
     default check, against scipy's solve_bvp on the 3-D Kirchhoff BVP (tol 1e-7) and on the
     planar elastica (tol 1e-9, no Jacobian), as users write them (scripts/peers.py):
     first call in a fresh process (each timed inside its own new interpreter, after its
     imports: `import rodopt` + load_scene, `from scipy.integrate import solve_bvp`), and a
     repeated call in one process. Targets: first <= 1.0x solve_bvp 3-D, repeated <= 0.5x;
     first and repeated <= 1.0x planar solve_bvp.
  2. The default pipeline at 1,000 elements (<= 0.2 s) and 100,000 elements (<= 3 s, <= 1 GiB:
     hard case 9, the default scene on a fine mesh), each in a fresh process.
  3. `rodopt run` of the default scene, wall time of the command: <= 1.5 s with --no-render,
     <= 2.5 s with pictures.
The sweep target has its own script (scripts/bench_twist_sweep.py). Every figure is measured
on whatever machine runs this; on a shared machine the ratios (peer measured in the same run)
are what to read.

    python scripts/bench_default.py [--repeats 5] [--fresh 5] [--skip-large] [--skip-run] [--small-only]
                                    [--peer WORKTREE]

--small-only is the cantilever alone (--skip-large --skip-run). --peer measures the cantilever's
rodopt.solve of another worktree (e.g. a detached worktree of main, with its own .cache-rodopt)
interleaved with this tree's and the two scipy peers, and prints it beside them with the ratio. rodopt's modules are
byte-compiled first (compileall, as an installed package is), so that a first call imports
compiled modules like the peers' scipy does, whatever PYTHONDONTWRITEBYTECODE says.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = Path(__file__).resolve().parent
ENV = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{SCRIPTS}", "MPLBACKEND": "Agg"}


def peer_env(tree: Path) -> dict:
    """The environment that runs another worktree's rodopt (its code and its compiled cache)."""
    return {**ENV, "PYTHONPATH": f"{tree}{os.pathsep}{SCRIPTS}", "RODOPT_CACHE": str(tree / ".cache-rodopt")}

FRESH_RODOPT = """
import json, time, resource
import rodopt
assert rodopt.__file__.startswith({root!r}), rodopt.__file__
scene = rodopt.load_scene({path!r})
t0 = time.perf_counter()
result = rodopt.solve(scene)
first = time.perf_counter() - t0
repeats = []
for _ in range({repeats}):
    t0 = time.perf_counter(); result = rodopt.solve(scene); repeats.append(time.perf_counter() - t0)
d = result.to_dict()
print(json.dumps({{"first": first, "repeats": repeats, "status": d["status"], "cross_check": d.get("cross_check"),
                  "model": d["variational"]["model"], "stable": d["variational"].get("stability", {{}}).get("stable"),
                  "tip": d["variational"]["end_position"], "tip_h": (d.get("hamiltonian") or {{}}).get("end_position"),
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""

FRESH_PEER = """
import json, time
from scipy.integrate import solve_bvp
import peers
fn = peers.{fn}
t0 = time.perf_counter()
value, sol = fn(3.0, {tol})
first = time.perf_counter() - t0
repeats = []
for _ in range({repeats}):
    t0 = time.perf_counter(); value, sol = fn(3.0, {tol}); repeats.append(time.perf_counter() - t0)
print(json.dumps({{"first": first, "repeats": repeats, "status": int(sol.status), "tip": float(value)}}))
"""


def fresh(code: str, env: dict | None = None, cwd: Path = ROOT) -> dict:
    """Run ``code`` in a new interpreter (in ``cwd``: `python -c` puts it first on sys.path)."""
    out = subprocess.run([sys.executable, "-c", code], env=ENV if env is None else env, cwd=cwd, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def median(xs):
    return statistics.median(xs)


def verdict(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def cantilever(args) -> list[str]:
    path = str(ROOT / "configs" / "cantilever-alpha3.yaml")
    runs = {"rodopt": [], "bvp3d": [], "planar": []}
    peer = Path(args.peer).resolve() if args.peer else None
    if peer is not None:
        import compileall

        compileall.compile_dir(str(peer / "rodopt"), quiet=1)
        runs["peer"] = []
    for _ in range(args.fresh):  # interleaved, so that the machine's load hits all alike
        runs["rodopt"].append(fresh(FRESH_RODOPT.format(path=path, repeats=args.repeats, root=str(ROOT))))
        if peer is not None:
            runs["peer"].append(fresh(FRESH_RODOPT.format(path=path, repeats=args.repeats, root=str(peer)), peer_env(peer), peer))
        runs["bvp3d"].append(fresh(FRESH_PEER.format(fn="bvp3d_cantilever", tol=1e-7, repeats=args.repeats)))
        runs["planar"].append(fresh(FRESH_PEER.format(fn="planar_cantilever", tol=1e-9, repeats=args.repeats)))
    first = {k: median([r["first"] for r in v]) for k, v in runs.items()}
    again = {k: median([x for r in v for x in r["repeats"]]) for k, v in runs.items()}
    from rodopt.references import bisshopp_drucker

    exact = bisshopp_drucker(3.0)["delta_over_L"]
    r0 = runs["rodopt"][0]
    lines = ["## alpha = 3 cantilever, every default check (medians; fresh processes: %d)" % args.fresh, "",
             "| | rodopt.solve | solve_bvp 3-D, tol 1e-7 | planar solve_bvp, tol 1e-9 |", "|---|---|---|---|",
             f"| first call in a fresh process | {1e3 * first['rodopt']:.1f} ms | {1e3 * first['bvp3d']:.1f} ms | "
             f"{1e3 * first['planar']:.1f} ms |",
             f"| repeated call | {1e3 * again['rodopt']:.1f} ms | {1e3 * again['bvp3d']:.1f} ms | {1e3 * again['planar']:.1f} ms |",
             f"| tip error against Bisshopp-Drucker | {abs(r0['tip'][0] - exact):.1e} (variational N = 200), "
             f"{abs(r0['tip_h'][0] - exact) if r0['tip_h'] else float('nan'):.1e} (the cross-check's shooting) | "
             f"{abs(runs['bvp3d'][0]['tip'] - exact):.1e} | {abs(runs['planar'][0]['tip'] - exact):.1e} |", "",
             f"rodopt: {r0['status']}, model {r0['model']}, cross-check {r0['cross_check']}, stable {r0['stable']}", ""]
    checks = [("first call <= 1.0x solve_bvp 3-D", first["rodopt"] / first["bvp3d"], 1.0),
              ("repeated call <= 0.5x solve_bvp 3-D", again["rodopt"] / again["bvp3d"], 0.5),
              ("first call <= 1.0x planar solve_bvp", first["rodopt"] / first["planar"], 1.0),
              ("repeated call <= 1.0x planar solve_bvp", again["rodopt"] / again["planar"], 1.0)]
    for name, ratio, limit in checks:
        lines.append(f"- {name}: {ratio:.2f}x -> {verdict(ratio <= limit)}")
    spread = {k: (1e3 * min(x for r in v for x in r["repeats"]), 1e3 * max(x for r in v for x in r["repeats"]))
              for k, v in runs.items()}
    lines.append("- repeated calls, fastest-slowest: " + ", ".join(f"{k} {a:.1f}-{b:.1f} ms" for k, (a, b) in spread.items()))
    if peer is not None:
        p0 = runs["peer"][0]
        same = all(p0[key] == r0[key] for key in ("status", "cross_check", "model", "stable", "tip", "tip_h"))
        lines += ["", f"peer rodopt ({peer}): first call {1e3 * first['peer']:.1f} ms, repeated {1e3 * again['peer']:.1f} ms; "
                      f"this tree / peer: first {first['rodopt'] / first['peer']:.2f}x, repeated "
                      f"{again['rodopt'] / again['peer']:.2f}x; repeated against the planar solve_bvp: this tree "
                      f"{again['rodopt'] / again['planar']:.2f}x, peer {again['peer'] / again['planar']:.2f}x; "
                      f"the same status, model, label and tips: {same}"]
    return lines


def large(args) -> list[str]:
    lines = ["", f"## The default pipeline on fine meshes (first call, median of {args.fresh} fresh processes)", ""]
    for N, limit in ((1000, 0.2), (100000, 3.0)):
        path = ROOT / "configs" / "hard" / "09-100k-elements.yaml"
        code = FRESH_RODOPT.format(path=str(path), repeats=0, root=str(ROOT)).replace(
            "scene = rodopt.load_scene(", "scene = rodopt.load_scene(").replace(
            "t0 = time.perf_counter()\nresult", f"scene = scene.with_elements({N})\nt0 = time.perf_counter()\nresult", 1)
        runs = [fresh(code) for _ in range(args.fresh)]
        r = runs[-1]
        first, rss = median([x["first"] for x in runs]), median([x["rss_mb"] for x in runs])
        spread = f" (runs {min(x['first'] for x in runs):.2f}-{max(x['first'] for x in runs):.2f} s)"
        lines.append(f"- {N:,} elements ({r['model']}, {r['status']}, cross-check {r['cross_check']}): "
                     f"{first:.2f} s{spread} (target <= {limit:g} s) -> {verdict(first <= limit)}; "
                     f"peak memory {rss:.0f} MiB" + (f" (target <= 1024) -> {verdict(rss <= 1024)}"
                                                     if N == 100000 else ""))
    return lines


def run_command(args) -> list[str]:
    lines = ["", "## rodopt run of the default scene (wall time of the command, median of %d)" % args.fresh, ""]
    for flags, limit in ((["--no-render"], 1.5), ([], 2.5)):
        times = []
        for _ in range(args.fresh):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                out = subprocess.run([sys.executable, "-m", "rodopt", "run", "--out", str(Path(tmp) / "r"), "--quiet",
                                      *flags], env=ENV, cwd=ROOT, capture_output=True, text=True)
                times.append(time.perf_counter() - t0)
                if out.returncode != 0:
                    lines.append(f"  (exit {out.returncode}: {out.stderr.strip()[:200]})")
        t = median(times)
        name = " ".join(flags) or "with pictures"
        lines.append(f"- rodopt run {name}: {t:.2f} s (target <= {limit:g} s) -> {verdict(t <= limit)}")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="repeated calls per process")
    ap.add_argument("--fresh", type=int, default=5, help="fresh processes per route")
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--skip-run", action="store_true")
    ap.add_argument("--small-only", action="store_true", help="the alpha = 3 cantilever alone")
    ap.add_argument("--peer", help="another worktree whose rodopt.solve of the cantilever is measured beside this one")
    args = ap.parse_args()
    if args.small_only:
        args.skip_large = args.skip_run = True
    import compileall

    compileall.compile_dir(str(ROOT / "rodopt"), quiet=1)
    sys.path.insert(0, str(ROOT))
    lines = cantilever(args)
    if not args.skip_large:
        lines += large(args)
    if not args.skip_run:
        lines += run_command(args)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
