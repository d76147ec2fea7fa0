"""How cases 1, 5 and 6 of issue 10 end now: verdict, status, exit code, error estimates
against true errors. Prints its figures (measured on whatever machine runs it).

  1. aliasing: a straight rod under unit tension, three literal turns on 5 elements;
  5. the localized helix: clamped-clamped, D = 0.97 L, 16 turns, L sqrt(T/K) = 54,
     1,600 elements (reached by a continuation in the twist on 200 elements);
  6. error bars: the Bisshopp-Drucker cantilever at alpha = 1 and 2, answer against the
     closed form, from the Hamiltonian (default) and from Richardson (shooting disabled).

    python scripts/issue10_cases.py [--case 1|5|6]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.references import bisshopp_drucker
from rodopt.variational.solve import solve_variational

EXIT = {"converged": 0, "unconfirmed": 5, "failed": 3}


def twisted(elements, **discretisation):
    return rodopt.load_scene({"name": "three-turns", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
                              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                       "end": {"force": [0, 0, 1.0], "rotation": {"axis": [0, 0, 1], "angle": 6 * math.pi}}},
                              "discretisation": {"elements": elements, **discretisation}, "solver": {"stability": False}})


def case1():
    print("case 1: three literal turns (exact m3 = K3 6 pi / L = 18.8496)")
    for N, extra in ((5, {}), (5, {"refine": False}), (24, {"refine": False}), (24, {})):
        r = rodopt.solve(twisted(N, **extra))
        v = r.variational
        print(f"  {N} elements {extra or '(defaults)'}: status {r.status}, exit {EXIT[r.status]}, "
              f"solved on {v.elements} elements, verdict {r.sections['cross_check']}")
        if not v.converged:
            print(f"    {v.message}")
            continue
        a = r.answer
        e = (a.error_estimate or {}).get("start_moment")
        print(f"    variational m3 = {v.equilibrium.m[0, 2]:.4f}; answer ({a.source}) m3 = {a.start_moment[2]:.10f}, "
              f"true error {abs(a.start_moment[2] - 6 * math.pi):.1e}, estimate {'none' if e is None else f'{e:.1e}'}")
        print(f"    {r.why[:200]}")


def localized_helix(turns, elements, D=0.97):
    return rodopt.load_scene({
        "name": "localized-helix", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, D], "rotation": {"axis": [0, 0, 1], "angle": 2 * math.pi * turns}}},
        "discretisation": {"elements": elements}})


def case5(elements=1600):
    t0 = time.perf_counter()
    guess = None
    for turns in range(2, 17):
        v = solve_variational(localized_helix(turns, 200), guess=guess)
        assert v.converged, (turns, v.message)
        guess = quat.multiply(v.equilibrium.q, quat.from_rotation_vector(np.outer(v.equilibrium.s, [0, 0, 2 * math.pi])))
    t1 = time.perf_counter()
    r = rodopt.solve(localized_helix(16, elements), guess=v.equilibrium.q)
    t2 = time.perf_counter()
    h = r.sections["hamiltonian"]
    c = r.to_dict()["comparison"]
    st = r.variational.stability
    print(f"case 5: localized helix, {elements} elements (continuation {t1 - t0:.1f} s, solve {t2 - t1:.1f} s)")
    print(f"  L sqrt(T/K) = {h.tension_parameter:.2f}, segments {h.segments}, shooting {h.status} in {h.iterations} "
          f"iterations ({h.levenberg_marquardt} Levenberg-Marquardt), residual {h.residual:.2e}, "
          f"condition {h.condition:.1e}, {h.seconds:.1f} s; tol {r.scene.hamiltonian.tol:.0e} plus the integrator's "
          f"noise floor {h.noise_floor:.1e} per row")
    print(f"  verdict {c['agreement']['verdict']}, status {r.status}, exit {EXIT[r.status]}; "
          f"max |r_var - r_ham| = {c['max_position_difference']:.2e}, |n_var - n_ham| = {c['force_difference']:.2e}")
    print(f"  stability: {st.label}; lowest eigenvalue {st.smallest_eigenvalues[0]:.3g}, zero tolerance {st.zero_tolerance:.3g}")
    if st.marginal:
        print(f"  mode {st.marginal['mode']}, overlap {st.marginal['sliding_overlap']:.3f}, s in {st.marginal['mode_extent']}")
    print(f"  answer from {r.answer.source}: error estimates {r.answer.error_estimate}")


def case6():
    print("case 6: error bars against the closed form (Bisshopp-Drucker cantilever, 100 elements)")
    for alpha in (1.0, 2.0):
        exact = bisshopp_drucker(alpha)
        tip = np.array([exact["delta_over_L"], 0.0, exact["along_over_L"]])
        energy = alpha * exact["energy_over_PL"]
        for extra in ({}, {"hamiltonian": {"enabled": False}}):
            scene = rodopt.load_scene({"name": "cantilever", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
                                       "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                                "end": {"force": [alpha, 0, 0]}},
                                       "discretisation": {"elements": 100}, "solver": {"stability": False}, **extra})
            r = rodopt.solve(scene)
            a = r.answer
            true_r = float(np.linalg.norm(a.end_position - tip))
            true_e = abs(a.energy - energy)
            print(f"  alpha {alpha:g}, {a.source:11s} status {r.status} (exit {EXIT[r.status]}): "
                  f"r(L) error {true_r:.2e} <= estimate {a.error_estimate['end_position']:.2e}; "
                  f"energy error {true_e:.2e} <= {a.error_estimate['energy']:.2e}; "
                  f"variational r(L) error {np.linalg.norm(r.variational.equilibrium.end_position - tip):.2e}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--case", choices=["1", "5", "6"], action="append")
    parser.add_argument("--elements", type=int, default=1600, help="case 5's mesh")
    args = parser.parse_args()
    for case in args.case or ["1", "5", "6"]:
        {"1": case1, "5": lambda: case5(args.elements), "6": case6}[case]()


if __name__ == "__main__":
    main()
