#!/usr/bin/env python
"""The fast loop of the README: 40 loads on a cantilever (alpha = 0.5 to 10, 100 elements),
as a notebook user would write it, from the default call to the fastest public routes.

    rodopt.solve(scene.replace(...))                       everything: cross-check, stability
    rodopt.solve(...) with the checks off                  hamiltonian.enabled, solver.stability false
    rodopt.solve_variational(scene_i)                      the variational solve alone, default guess
    rodopt.solve_variational(scene_i, guess=, lam_g=)      warm-started from the previous load
    ... + ipopt_overrides={"warm_start_init_point": "yes"} Ipopt told the start is warm
    rodopt.continuation.shooting.follow(scene, path, values)   shooting, end values only (no Equilibrium per load)

Every route's tip deflections are checked against the first's (the same equilibria).
Whole-loop wall time, median of --repeats loops, in-process after a first warm-up loop (the
CasADi problem of the layout is built once and cached, as in a notebook).

    python scripts/bench_loop.py [--loads 40] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import rodopt  # noqa: E402

PATH = "ends.end.force[0]"


def scene(**sections) -> rodopt.Scene:
    return rodopt.load_scene({
        "name": "cantilever",
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.5, 0, 0]}},
        "discretisation": {"elements": 100},
        **sections,
    })


def full(loads):
    base = scene()
    return [rodopt.solve(base.replace(PATH, a)).equilibrium.end_position[0] for a in loads]


def checks_off(loads):
    base = scene(hamiltonian={"enabled": False}, solver={"stability": False})
    return [rodopt.solve(base.replace(PATH, a)).equilibrium.end_position[0] for a in loads]


def variational(loads):
    base = scene()
    return [rodopt.solve_variational(base.replace(PATH, a)).equilibrium.end_position[0] for a in loads]


def warm(loads, ipopt=None):
    base = scene()
    out, prev = [], None
    for a in loads:
        kw = {} if prev is None else {"guess": prev.equilibrium.q, "lam_g": prev.lam_g, "ipopt_overrides": ipopt}
        prev = rodopt.solve_variational(base.replace(PATH, a), **kw)
        assert prev.converged, prev.message
        out.append(prev.equilibrium.end_position[0])
    return out


def shooting(loads):
    from rodopt.continuation.shooting import follow

    r = follow(scene(), PATH, loads)
    assert r.completed
    return list(r.end_positions()[:, 0])


ROUTES = [
    ("rodopt.solve (cross-check and stability)", full),
    ("rodopt.solve, checks off", checks_off),
    ("solve_variational, default guess", variational),
    ("solve_variational, warm start (guess, lam_g)", warm),
    ("solve_variational, warm start + warm_start_init_point", lambda loads: warm(loads, {"warm_start_init_point": "yes"})),
    ("continuation.shooting.follow (end values only)", shooting),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--loads", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    loads = [float(a) for a in np.linspace(0.5, 10.0, args.loads)]
    reference = None
    rows = []
    for name, route in ROUTES:
        tips = route(loads)  # warm-up: builds and caches the layout's problem
        reference = tips if reference is None else reference
        worst = float(np.max(np.abs(np.subtract(tips, reference))))
        times, cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            route(loads)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        rows.append((name, statistics.median(times), statistics.median(cpu), worst))
    base = rows[0][2]
    print(f"{args.loads} loads, 100 elements, median of {args.repeats} loops (measured on this machine; on a "
          "busy one the CPU time is the steadier figure)")
    print(f"{'route':56s} {'wall [s]':>9s} {'CPU [s]':>8s} {'CPU per load [ms]':>18s} {'speed-up':>9s} {'max |tip - first|':>18s}")
    for name, seconds, cpu_seconds, worst in rows:
        print(f"{name:56s} {seconds:9.3f} {cpu_seconds:8.3f} {1e3 * cpu_seconds / args.loads:18.2f} "
              f"{base / cpu_seconds:8.1f}x {worst:18.2e}")
    print("speed-up: CPU time of the first route over this one's; max |tip - first|: the largest difference of the "
          "tip deflection from the first route's (the shooting solves the continuous equations, the others the "
          "100-element discretisation: their difference is its O(h^2) error)")


if __name__ == "__main__":
    main()
