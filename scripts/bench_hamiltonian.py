#!/usr/bin/env python
"""Hamiltonian shooting: time and accuracy against the closed forms, the h^2 slope of the
variational-Hamiltonian differences, and single against multiple shooting at L sqrt(T/K) = 50.

    python scripts/bench_hamiltonian.py [--repeats 5]

Times are medians of warm repeats (the shooting problem is cached per structure; the first
build is printed separately). Errors are absolute, in units K = L = 1.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from analytic import (bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned,  # noqa: E402
                      helix_frames, tension_boundary_layer)
from conftest import cantilever, clamped_clamped, natural_helix, pinned_pinned, tension_cantilever  # noqa: E402

import rodopt  # noqa: E402
from rodopt.hamiltonian import diagnose, solve_hamiltonian  # noqa: E402
from rodopt.scene import build_scene  # noqa: E402
from rodopt.variational.solve import solve_variational  # noqa: E402


def errors_cc(D):
    ex = elastica_clamped_clamped(D)

    def err(e):
        radial = np.linalg.norm(e.r[:, :2], axis=1)
        ref = ex["shape"](e.s)
        return {"force": abs(-e.force[2] - ex["P"]), "moment": abs(np.linalg.norm(e.start_moment) - ex["end_moment"]),
                "shape": max(np.max(np.abs(radial - np.abs(ref[:, 0]))), np.max(np.abs(e.r[:, 2] - ref[:, 2])))}
    return err


def errors_pp(D):
    ex = elastica_pinned_pinned(D)

    def err(e):
        ref = ex["shape"](e.s)
        ref[:, 0] *= np.sign(e.r[len(e.s) // 2, 0])
        return {"force": abs(-e.force[2] - ex["P"]), "moment": float(np.max(np.abs(e.m[[0, -1]]))),
                "shape": float(np.max(np.abs(e.r - ref)))}
    return err


def errors_bd(alpha):
    ex = bisshopp_drucker(alpha)

    def err(e):
        return {"force": 0.0, "moment": float(np.linalg.norm(e.end_moment)), "shape": abs(e.end_position[0] - ex["delta_over_L"])}
    return err


def errors_helix(uhat):
    def err(e):
        ex = helix_frames(e.s, np.asarray(uhat))
        return {"force": 0.0, "moment": float(np.max(np.abs(e.m))), "shape": float(np.max(np.abs(e.r - ex["r"])))}
    return err


def errors_tension():
    ex = tension_boundary_layer(2500.0, 1.0)

    def err(e):
        return {"force": 0.0, "moment": abs(np.linalg.norm(e.start_moment) - ex["start_moment"]),
                "shape": float(np.max(np.abs(e.end_position - ex["tip"])))}
    return err


CASES = [
    ("clamped-clamped elastica D=0.5", clamped_clamped(0.5, elements=100), errors_cc(0.5)),
    ("clamped-clamped elastica D=-0.2", clamped_clamped(-0.2, elements=100), errors_cc(-0.2)),
    ("pinned-pinned elastica D=0.6", pinned_pinned(0.6, elements=100), errors_pp(0.6)),
    ("Bisshopp-Drucker alpha=2", cantilever(2.0, elements=100), errors_bd(2.0)),
    ("natural helix", natural_helix(elements=100), errors_helix((2.0, 0.0, 1.5))),
    ("tension boundary layer L sqrt(T/K)=50", tension_cantilever(elements=400), errors_tension()),
]


def accuracy(repeats: int) -> None:
    print("shooting against the closed forms (start: variational solution; errors absolute)")
    print(f"{'scene':40s} {'segm':>5s} {'iters':>5s} {'force err':>10s} {'moment err':>10s} {'shape err':>10s}"
          f" {'var shape err':>13s} {'first s':>8s} {'median s':>8s}")
    for name, mapping, err in CASES:
        scene = build_scene(mapping)
        v = solve_variational(scene)
        for segments in ([1, "auto"] if "tension" not in name else ["auto"]):
            first = solve_hamiltonian(scene, v.equilibrium, segments=segments)
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                h = solve_hamiltonian(scene, v.equilibrium, segments=segments)
                times.append(time.perf_counter() - t)
            e = err(h.equilibrium)
            ev = err(v.equilibrium)
            status = "" if h.converged else f"  [{h.status}]"
            print(f"{name:40s} {h.segments:5d} {h.iterations:5d} {e['force']:10.1e} {e['moment']:10.1e} {e['shape']:10.1e}"
                  f" {ev['shape']:13.1e} {first.seconds:8.3f} {statistics.median(times):8.3f}{status}")


def slope() -> None:
    print("\nvariational - Hamiltonian differences against N (clamped-clamped D = 0.7)")
    Ns = np.array([50, 100, 200, 400, 800])
    rows = []
    for N in Ns:
        d = rodopt.solve(build_scene(clamped_clamped(0.7, elements=int(N)))).to_dict()["comparison"]
        rows.append([d["max_position_difference"], d["max_rotation_difference"], d["force_difference"],
                     d["balance_residual"]["variational"]])
        print(f"  N = {N:4d}: position {rows[-1][0]:.3e}  rotation {rows[-1][1]:.3e}  force {rows[-1][2]:.3e}"
              f"  balance residual {rows[-1][3]:.3e}")
    rows = np.array(rows)
    for j, label in enumerate(["position", "rotation", "force", "balance residual"]):
        fit = -np.polyfit(np.log(Ns[1:]), np.log(rows[1:, j]), 1)[0]
        print(f"  fitted order ({label}, N >= 100): {fit:.4f}")


def single_vs_multiple() -> None:
    print("\nsingle against multiple shooting, cantilever in tension L sqrt(T/K) = 50")
    scene = build_scene(tension_cantilever(elements=400))
    v = solve_variational(scene)
    m = solve_hamiltonian(scene, v.equilibrium)
    ex = tension_boundary_layer(2500.0, 1.0)
    print(f"  multiple ({m.segments} segments): {m.status}, {m.iterations} Newton iterations, residual {m.residual:.1e},"
          f" tip error {np.max(np.abs(m.equilibrium.end_position - ex['tip'])):.1e}, {m.seconds:.3f} s")
    for segments in (1, 2, 4, 8):
        d = diagnose(scene, m.equilibrium, segments=segments) if segments == 1 else None
        s = solve_hamiltonian(scene, v.equilibrium, segments=segments)
        tip = np.max(np.abs(s.equilibrium.end_position - ex["tip"])) if s.equilibrium is not None else float("nan")
        extra = f"; residual at the exact solution {d['residual']:.1e} (tol {scene.hamiltonian.tol:g})" if d else ""
        print(f"  {segments} segment(s): {s.status}, residual {s.residual:.1e}, tip error {tip:.2e}{extra}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    accuracy(args.repeats)
    slope()
    single_vs_multiple()


if __name__ == "__main__":
    main()
