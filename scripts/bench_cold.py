#!/usr/bin/env python
"""Single cold solves in fresh processes (issue 5 targets): cantilever alpha = 3.

Each measurement spawns `python -c ...`, which imports rodopt and scipy (not timed), then
times one route end to end: scene, CasADi construction (or the load of a compiled library)
and Ipopt set-up, solves, extrapolation. Medians over --processes fresh processes.

Targets: tip error <= 1e-9 in less time than scipy's solve_bvp (3-D) needs for the same
error, and <= 1e-3 in under 10 ms.

    python scripts/bench_cold.py [--processes 7]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
sys.path.insert(0, {scripts!r})
import bench_common as bc, peers  # rodopt, casadi, numpy and scipy imported here, not timed
import scipy.integrate, scipy.special, scipy.optimize
route = sys.argv[1]
t0 = time.perf_counter()
if route.startswith("variational"):
    _, N, tol, compiled = route.split(":")
    value = bc.solve_value("cantilever", 3.0, int(N), tol=float(tol), compiled=compiled == "1")[0]
elif route.startswith("extrapolated"):
    _, Ns, compiled = route.split(":")
    value = bc.extrapolated("cantilever", 3.0, [int(n) for n in Ns.split("+")], compiled=compiled == "1")
elif route.startswith("hamiltonian"):
    _, N, compiled = route.split(":")
    value = bc.refined("cantilever", 3.0, int(N), compiled=compiled == "1")
elif route.startswith("bvp3d"):
    value = peers.bvp3d_cantilever(3.0, float(route.split(":")[1]))[0]
elif route.startswith("planar"):
    value = peers.planar_cantilever(3.0, float(route.split(":")[1]))[0]
seconds = time.perf_counter() - t0
print(json.dumps({{"seconds": seconds, "error": abs(value - bc.exact("cantilever", 3.0))}}))
"""


def routes(have_hamiltonian: bool) -> list[tuple[str, str]]:
    out = [
        ("variational:10:1e-6:0", "rodopt N=10, tol 1e-6"),
        ("variational:10:1e-6:1", "rodopt N=10, tol 1e-6, compiled"),
        ("variational:12:1e-3:1", "rodopt N=12, tol 1e-3, compiled"),
        ("variational:25:1e-8:0", "rodopt N=25"),
        ("variational:25:1e-8:1", "rodopt N=25, compiled"),
        ("extrapolated:16+32+64:0", "rodopt Romberg 16+32+64"),
        ("extrapolated:16+32+64:1", "rodopt Romberg 16+32+64, compiled"),
        ("extrapolated:64+128:0", "rodopt Richardson 64+128"),
        ("extrapolated:64+128:1", "rodopt Richardson 64+128, compiled"),
        ("extrapolated:100+200:0", "rodopt Richardson 100+200"),
        ("extrapolated:100+200:1", "rodopt Richardson 100+200, compiled"),
    ]
    if have_hamiltonian:
        out += [("hamiltonian:10:0", "rodopt N=10 then Hamiltonian"), ("hamiltonian:25:0", "rodopt N=25 then Hamiltonian")]
    out += [(f"bvp3d:{t:.0e}", f"solve_bvp 3-D tol {t:.0e}") for t in (1e-3, 1e-5, 1e-6, 1e-7, 1e-8)]
    out += [(f"planar:{t:.0e}", f"solve_bvp planar tol {t:.0e}") for t in (1e-3, 1e-6, 1e-7)]
    return out


def run(route: str, env: dict) -> dict:
    code = CHILD.format(scripts=str(ROOT / "scripts"))
    out = subprocess.run([sys.executable, "-c", code, route], capture_output=True, text=True, env=env, cwd=ROOT)
    if out.returncode != 0:
        return {"seconds": float("nan"), "error": float("nan"), "failed": out.stderr.strip().splitlines()[-1]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--processes", type=int, default=7)
    ap.add_argument("--out", default="runs/bench-cold")
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="rodopt-cache-")
    env = dict(os.environ, PYTHONPATH=str(ROOT), RODOPT_CACHE=cache)
    sys.path.insert(0, str(ROOT / "scripts"))
    import bench_common as bc

    rows = []
    print(f"fresh-process cold solves, cantilever alpha = 3, medians of {args.processes} processes "
          "(the machine is shared: times are noisy)")
    print(f"{'route':<40} {'median ms':>10} {'min ms':>8} {'tip error':>10}")
    for route, label in routes(bc.hamiltonian_module() is not None):
        first = None
        if route.endswith(":1"):
            first = run(route, env)  # compiles into the (fresh) cache: reported apart
        samples = [run(route, env) for _ in range(args.processes)]
        times = [s["seconds"] for s in samples]
        row = {"route": route, "label": label, "median": statistics.median(times), "min": min(times),
               "error": samples[-1]["error"], "first_compile_seconds": first and first["seconds"]}
        if "failed" in samples[-1]:
            row["failed"] = samples[-1]["failed"]
        rows.append(row)
        note = f"   (first run, compiling: {first['seconds'] * 1e3:.0f} ms)" if first else ""
        print(f"{label:<40} {row['median'] * 1e3:>10.2f} {row['min'] * 1e3:>8.2f} {row['error']:>10.2e}{note}", flush=True)

    def fastest(prefix_ok, bound):
        ok = [r for r in rows if prefix_ok(r["route"]) and r["error"] <= bound]
        return min(ok, key=lambda r: r["median"]) if ok else None

    ours = lambda r: not r.startswith(("bvp3d", "planar"))  # noqa: E731
    print()
    best3 = fastest(ours, 1e-3)
    if best3:
        verdict = "met" if best3["median"] < 0.010 else "NOT met"
        print(f"target tip error <= 1e-3 in < 10 ms: {best3['label']}, {best3['median'] * 1e3:.2f} ms "
              f"(error {best3['error']:.1e}) -> {verdict}")
    best9 = fastest(ours, 1e-9)
    bvp9 = fastest(lambda r: r.startswith("bvp3d"), 1e-9)
    if best9 and bvp9:
        verdict = "met" if best9["median"] < bvp9["median"] else "NOT met"
        print(f"target tip error <= 1e-9 faster than solve_bvp 3-D: {best9['label']} {best9['median'] * 1e3:.2f} ms "
              f"(error {best9['error']:.1e}) vs {bvp9['label']} {bvp9['median'] * 1e3:.2f} ms (error {bvp9['error']:.1e}) "
              f"-> {verdict} (ratio {bvp9['median'] / best9['median']:.2f})")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_cold.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {out / 'bench_cold.json'}")


if __name__ == "__main__":
    main()
