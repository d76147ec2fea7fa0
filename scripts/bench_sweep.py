#!/usr/bin/env python
"""A 100-step load sweep of the alpha = 3 cantilever (issue 5 target): every step a converged
equilibrium with tip error <= 1e-9 against Bisshopp-Drucker, rodopt against scipy's
solve_bvp (3-D Kirchhoff BVP) warm-started step by step.

rodopt routes: Romberg (order 6) over N = 16, 32, 64 and Richardson (order 4) over
N = 64, 128 or 100, 200, each mesh's problem built once and every step started from the previous
step's solution (primal q and the multipliers lam_g); variational then Hamiltonian where
rodopt.hamiltonian is installed. solve_bvp: each step from the previous solution, at the
loosest tolerance of the ladder for which every step meets 1e-9. Whole-sweep wall time,
median of --repeats sweeps, in-process after import; the closed forms are not timed.

    python scripts/bench_sweep.py [--steps 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import peers  # noqa: E402

from rodopt.references import bisshopp_drucker  # noqa: E402
from rodopt.study.extrapolate import extrapolate  # noqa: E402
from rodopt.variational import solve as vs  # noqa: E402

TARGET = 1e-9


def rodopt_sweep(alphas, Ns, warm_options: dict, *, secant: bool = False, **solver) -> tuple[np.ndarray, dict]:
    """Tip deflections along the sweep; each mesh warm-started from its previous step (with
    ``secant``, from the line through its previous two steps: a first-order predictor)."""
    scenes = {N: bc.cantilever(alphas[0], N, **solver) for N in Ns}
    last: dict = {}
    before: dict = {}
    tips, iterations = [], []
    for a in alphas:
        vals = []
        for N in Ns:
            scene = scenes[N].replace("ends.end.force[0]", float(a))
            prev, older = last.get(N), before.get(N)
            guess = lam = None
            if prev is not None:
                guess, lam = prev.equilibrium.q, prev.lam_g
                if secant and older is not None:
                    guess, lam = 2 * guess - older.equilibrium.q, 2 * lam - older.lam_g
            r = vs.solve_variational(scene, guess=guess, lam_g=lam,
                                     ipopt_overrides=warm_options if prev is not None else None)
            if not r.converged:
                raise RuntimeError(f"alpha {a} N={N}: {r.message}")
            before[N], last[N] = prev, r
            vals.append(bc.quantity("cantilever", r.equilibrium))
            iterations.append(r.iterations)
        tips.append(extrapolate([1.0 / N for N in Ns], vals))
    return np.array(tips), {"iterations_median": float(np.median(iterations))}


def hamiltonian_sweep(alphas, N) -> tuple[np.ndarray, dict]:
    ham = bc.hamiltonian_module()
    start = vs.solve_variational(bc.cantilever(alphas[0], N))
    eq = start.equilibrium
    tips = []
    for a in alphas:
        h = ham.solve_hamiltonian(bc.cantilever(a, N), eq)
        if not h.converged:
            raise RuntimeError(f"alpha {a}: hamiltonian {h.status}")
        eq = h.equilibrium
        tips.append(bc.quantity("cantilever", eq))
    return np.array(tips), {}


def shooting_sweep(alphas, N, *, compiled: bool) -> tuple[np.ndarray, dict]:
    """rodopt.continuation.shooting.follow: one variational solve at the first load (N elements),
    then Hamiltonian shooting (rk8) warm-started step by step with a secant predictor."""
    from rodopt.continuation.shooting import follow

    r = follow(bc.cantilever(alphas[0], N), "ends.end.force[0]", alphas, compiled=compiled)
    if not r.completed:
        bad = next(p for p in r.points if not p.converged)
        raise RuntimeError(f"alpha {bad.value}: shooting {bad.status}")
    return r.end_positions()[:, 0], {"newton_iterations_mean": float(np.mean([p.iterations for p in r.points]))}


def bvp_sweep(alphas, tol) -> tuple[np.ndarray, dict]:
    guess, tips, nodes = None, [], []
    for a in alphas:
        tip, sol = peers.bvp3d_cantilever(a, tol, guess=guess)
        if sol.status != 0:
            raise RuntimeError(f"alpha {a}: solve_bvp {sol.message}")
        guess = (sol.x, sol.y)
        tips.append(tip)
        nodes.append(sol.x.size)
    return np.array(tips), {"nodes_median": float(np.median(nodes))}


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        vs._PROBLEMS.clear()  # every sweep builds its problems: construction is included
        if bc.hamiltonian_module() is not None:
            from rodopt.hamiltonian import shooting

            shooting._PROBLEMS.clear()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--alpha", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    alphas = args.alpha * np.arange(1, args.steps + 1) / args.steps
    exact = np.array([bisshopp_drucker(a)["delta_over_L"] for a in alphas])
    bc.solve_value("cantilever", 1.0, 16)  # first-call costs of the process are no sweep's
    peers.bvp3d_cantilever(1.0, 1e-3)
    warm = {"warm_start_init_point": "yes"}
    runs = [
        ("rodopt Romberg 16+32+64, warm", lambda: rodopt_sweep(alphas, (16, 32, 64), warm)),
        ("rodopt Romberg 16+32+64, primal warm start only", lambda: rodopt_sweep(alphas, (16, 32, 64), {})),
        ("rodopt Romberg 16+32+64, warm, secant predictor", lambda: rodopt_sweep(alphas, (16, 32, 64), warm, secant=True)),
        ("rodopt Romberg 16+32+64, warm, secant, compiled",
         lambda: rodopt_sweep(alphas, (16, 32, 64), warm, secant=True, compiled=True)),
        ("rodopt Richardson 64+128, warm, secant, compiled",
         lambda: rodopt_sweep(alphas, (64, 128), warm, secant=True, compiled=True)),
        ("rodopt Richardson 64+128, warm", lambda: rodopt_sweep(alphas, (64, 128), warm)),
        ("rodopt Richardson 100+200, warm", lambda: rodopt_sweep(alphas, (100, 200), warm)),
    ]
    if bc.hamiltonian_module() is not None:
        runs.append(("rodopt N=25 then Hamiltonian, chained", lambda: hamiltonian_sweep(alphas, 25)))
        runs.append(("rodopt shooting sweep (rk8), from N=25", lambda: shooting_sweep(alphas, 25, compiled=False)))
        runs.append(("rodopt shooting sweep (rk8, compiled), from N=25", lambda: shooting_sweep(alphas, 25, compiled=True)))
    for tol in (1e-6, 1e-7, 1e-8, 1e-9):
        runs.append((f"solve_bvp 3-D tol {tol:.0e}, warm", lambda tol=tol: bvp_sweep(alphas, tol)))
    print(f"{args.steps}-step load sweep alpha = {alphas[0]:g} ... {alphas[-1]:g}, every step <= {TARGET:.0e} required; "
          f"medians of {args.repeats} sweeps (the machine is shared: times are noisy)")
    print(f"{'route':<48} {'sweep s':>8} {'per step ms':>11} {'max error':>10}  ok")
    rows = []
    for label, fn in runs:
        try:
            t, (tips, info) = timed(fn, args.repeats)
        except RuntimeError as e:
            print(f"{label:<48} failed: {e}")
            continue
        err = float(np.max(np.abs(tips - exact)))
        ok = err <= TARGET
        rows.append((label, t, err, ok))
        extra = ", ".join(f"{k} {v:g}" for k, v in info.items())
        print(f"{label:<48} {t:>8.3f} {t / args.steps * 1e3:>11.2f} {err:>10.2e}  {'yes' if ok else 'no'}  {extra}", flush=True)
    ours = [r for r in rows if r[0].startswith("rodopt") and r[3]]
    theirs = [r for r in rows if r[0].startswith("solve_bvp") and r[3]]
    if ours and theirs:
        a, b = min(ours, key=lambda r: r[1]), min(theirs, key=lambda r: r[1])
        ratio = b[1] / a[1]
        print(f"\ntarget >= 10x faster than solve_bvp warm-started, every step <= {TARGET:.0e}: "
              f"{a[0]} {a[1]:.3f} s vs {b[0]} {b[1]:.3f} s -> {ratio:.1f}x ({'met' if ratio >= 10 else 'NOT met'})")


if __name__ == "__main__":
    main()
