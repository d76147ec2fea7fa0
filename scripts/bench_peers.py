#!/usr/bin/env python
"""rodopt against what users would otherwise pick, on the same scenes, in one run.

Scenes: the large-deflection cantilever (alpha = P L^2/K = 1, 3, 10; error in the tip
deflection against Bisshopp-Drucker) and the clamped-clamped buckled rod (ends at 0.9 L;
error in the compressive force against the elastica). Solvers:
  - rodopt: the variational solve at several N, Richardson (order 4) and Romberg (order 6)
    extrapolations, and variational then Hamiltonian where rodopt.hamiltonian is installed;
    each timed cold (problem cache cleared: CasADi construction and Ipopt set-up included)
    and repeated (built once), in-process after import;
  - scipy solve_bvp on the 3-D Kirchhoff BVP (13 unknowns r, q, m, n, vectorised numpy) and
    on the planar elastica (4 unknowns), tolerance ladder 1e-3 ... 1e-9;
  - PyElastica (damped Cosserat dynamics run to rest; optional: pip install -e '.[bench]'),
    cantilever only, a few element counts, one run each (they take seconds).
Wall times are medians of --repeats runs. For each peer point: the ratio of its time to the
fastest rodopt route (cold) whose error is at most the peer's.

    python scripts/bench_peers.py [--repeats 5] [--quick] [--no-elastica] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import peers  # noqa: E402

TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)


def scenes(quick):
    out = [("cantilever", a) for a in bc.CANTILEVER_ALPHAS]
    out.append(("clamped", bc.CLAMPED_D))
    return out[1:2] + out[3:] if quick else out


def scipy_points(kind, param, repeats):
    rows = []
    for label, fn in (("solve_bvp 3-D", peers.bvp3d_cantilever if kind == "cantilever" else peers.bvp3d_clamped),
                      ("solve_bvp planar", peers.planar_cantilever if kind == "cantilever" else peers.planar_clamped)):
        for tol in TOLS:
            t, (value, sol) = bc.median_time(lambda: fn(param, tol), repeats)
            rows.append({"solver": label, "setting": f"tol {tol:.0e}", "seconds": t, "converged": bool(sol.status == 0),
                         "error": abs(value - bc.exact(kind, param)), "nodes": int(sol.x.size)})
    return rows


def elastica_points(param, sizes, radius):
    rows = []
    peers.elastica_cantilever(param, 4, radius=0.05)  # numba compilation, not the solve's
    for n in sizes:
        t0 = time.perf_counter()
        value, info = peers.elastica_cantilever(param, n, radius=radius)
        t = time.perf_counter() - t0
        rows.append({"solver": "PyElastica", "setting": f"{n} elements, radius {radius:g}", "seconds": t,
                     "converged": bool(info["at_rest"]), "error": abs(value - bc.exact("cantilever", param)),
                     "steps": info["steps"], "dt": info["dt"]})
    return rows


LINES: list[str] = []


def say(text: str = "") -> None:
    print(text, flush=True)
    LINES.append(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="alpha = 3 and the clamped rod only, fewer meshes")
    ap.add_argument("--no-elastica", action="store_true")
    ap.add_argument("--elastica-sizes", default="20,40")
    ap.add_argument("--out", default="runs/bench-peers")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    have_elastica = False
    if not args.no_elastica:
        try:
            import elastica  # noqa: F401

            have_elastica = True
        except ImportError:
            say("PyElastica not installed (pip install -e '.[bench]'): skipped")
    results = {}
    for kind, param in scenes(args.quick):
        name = f"{kind} {'alpha' if kind == 'cantilever' else 'D/L'} = {param:g}"
        say(f"\n== {name}: error in {'tip deflection' if kind == 'cantilever' else 'compressive force'}")
        ours = []
        for route, Ns, solver, fn in bc.rodopt_routes(args.quick):
            try:
                r = bc.time_route(fn, kind, param, args.repeats)
            except RuntimeError as e:
                say(f"  rodopt {route} {Ns}: failed: {e}")
                continue
            r.update(solver=f"rodopt {route}", setting="N=" + "+".join(map(str, Ns)))
            ours.append(r)
        theirs = scipy_points(kind, param, args.repeats)
        if have_elastica and kind == "cantilever":
            theirs += elastica_points(param, [int(x) for x in args.elastica_sizes.split(",")], radius=0.02)
        for p in theirs:
            p["ratio"], best = bc.matched_ratio(p["seconds"], p["error"], ours)
            p["rodopt_match"] = None if best is None else f"{best['solver']} {best['setting']}"
        say(f"  {'solver':<32} {'setting':<22} {'cold ms':>9} {'repeat ms':>9} {'error':>9}")
        for r in ours:
            say(f"  {r['solver']:<32} {r['setting']:<22} {bc.fmt_ms(r['cold']):>9} {bc.fmt_ms(r['repeat']):>9} {r['error']:>9.2e}")
        say(f"  {'peer':<32} {'setting':<22} {'ms':>9} {'error':>9}  time / rodopt's at matched accuracy")
        for p in theirs:
            flag = "" if p["converged"] else " (not converged)"
            ratio = "—" if not np.isfinite(p["ratio"]) else f"{p['ratio']:.3g}x ({p['rodopt_match']})"
            say(f"  {p['solver']:<32} {p['setting']:<22} {bc.fmt_ms(p['seconds']):>9} {p['error']:>9.2e}  {ratio}{flag}")
        results[name] = {"rodopt": ours, "peers": theirs}
    (out / "bench_peers.json").write_text(json.dumps(results, indent=2, default=float) + "\n")
    (out / "bench_peers.md").write_text("```\n" + "\n".join(LINES) + "\n```\n")
    chart(results, out / "bench_peers.png")
    say(f"\nwrote {out / 'bench_peers.json'}, bench_peers.md and {out / 'bench_peers.png'} "
          "(medians; the machine is shared with other workers, so times are noisy)")


def chart(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 4.5), squeeze=False)
    styles = {"rodopt variational": "o-", "rodopt richardson": "s-", "rodopt romberg": "D-",
              "rodopt variational compiled": "o:", "rodopt richardson compiled": "s:", "rodopt romberg compiled": "D:",
              "rodopt variational+hamiltonian": "*", "solve_bvp 3-D": "v--", "solve_bvp planar": "^--", "PyElastica": "x:"}
    for ax, (name, res) in zip(axes[0], results.items()):
        groups: dict = {}
        for r in res["rodopt"]:
            groups.setdefault(r["solver"], []).append((r["cold"], r["error"]))
        for p in res["peers"]:
            if p["converged"]:
                groups.setdefault(p["solver"], []).append((p["seconds"], p["error"]))
        for label, pts in groups.items():
            pts = sorted(pts)
            ax.loglog([t for t, _ in pts], [max(e, 1e-16) for _, e in pts], styles.get(label, "o"), label=label, ms=5)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("wall time (s), median")
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.2)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
