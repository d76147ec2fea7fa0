"""rodopt's routes on the benchmark scenes, timed end to end in-process (after import).

Shared by bench_peers.py, bench_sweep.py and bench_cold.py. A "cold" run clears rodopt's
problem cache first, so the CasADi construction (or the load of a compiled library) and
the Ipopt solver creation are included; a "repeat" run reuses them.
"""

from __future__ import annotations

import importlib
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's rodopt
import rodopt  # noqa: E402
from rodopt.references import bisshopp_drucker, elastica_clamped_clamped  # noqa: E402
from rodopt.study.extrapolate import extrapolate  # noqa: E402
from rodopt.variational import solve as vs  # noqa: E402

CANTILEVER_ALPHAS = (1.0, 3.0, 10.0)
CLAMPED_D = 0.9


def cantilever(alpha: float, N: int = 100, **solver) -> rodopt.Scene:
    return rodopt.load_scene({
        "name": f"cantilever-alpha{alpha:g}",
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [float(alpha), 0, 0]}},
        "discretisation": {"elements": int(N)},
        "solver": solver,
    })


def clamped(D: float = CLAMPED_D, N: int = 100, **solver) -> rodopt.Scene:
    return rodopt.load_scene({
        "name": f"clamped-clamped-D{D:g}",
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, D], "rotation": "identity"}},
        "discretisation": {"elements": int(N)},
        "solver": solver,
    })


def exact(kind: str, param: float) -> float:
    """The benchmark quantity: tip deflection along the load, or the compressive force."""
    return bisshopp_drucker(param)["delta_over_L"] if kind == "cantilever" else elastica_clamped_clamped(param)["P"]


def quantity(kind: str, eq) -> float:
    return float(eq.end_position[0]) if kind == "cantilever" else float(-eq.force[2])


def scene_of(kind: str, param: float, N: int, **solver) -> rodopt.Scene:
    return cantilever(param, N, **solver) if kind == "cantilever" else clamped(param, N, **solver)


def median_time(fn, repeats: int, *, setup=None) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def clear_cache() -> None:
    vs._PROBLEMS.clear()


def solve_value(kind, param, N, **solver):
    r = vs.solve_variational(scene_of(kind, param, N, **solver))
    if not r.converged:
        raise RuntimeError(f"{kind} {param} N={N}: {r.message}")
    return quantity(kind, r.equilibrium), r


def solve_value_from(kind, param, N, guess, **solver):
    r = vs.solve_variational(scene_of(kind, param, N, **solver), guess=guess)
    if not r.converged:
        raise RuntimeError(f"{kind} {param} N={N}: {r.message}")
    return quantity(kind, r.equilibrium), r


def extrapolated(kind, param, Ns, *, chain: bool = True, **solver) -> float:
    """Richardson over the meshes Ns; with ``chain`` each mesh starts from the previous
    solution (interpolated), which saves Ipopt iterations."""
    vals, guess = [], None
    for N in Ns:
        v, r = solve_value_from(kind, param, N, guess, **solver)
        vals.append(v)
        guess = r.equilibrium.q if chain else None
    return float(extrapolate([1.0 / N for N in Ns], vals))


def hamiltonian_module():
    try:
        return importlib.import_module("rodopt.hamiltonian")
    except ImportError:
        return None


def refined(kind, param, N, **solver) -> float:
    ham = hamiltonian_module()
    _, r = solve_value(kind, param, N, **solver)
    h = ham.solve_hamiltonian(scene_of(kind, param, N, **solver), r.equilibrium)
    if not h.converged:
        raise RuntimeError(f"hamiltonian from N={N}: {h.status}")
    return quantity(kind, h.equilibrium)


def rodopt_routes(quick: bool = False) -> list[tuple[str, tuple[int, ...], dict, callable]]:
    """(route, meshes, solver options, fn(kind, param) -> value) for every rodopt route benchmarked;
    "compiled" routes load generated C from the disk cache (compiled on their first run)."""
    routes = []
    for compiled in (False, True):
        opts = {"compiled": True} if compiled else {}
        tag = " compiled" if compiled else ""
        for N in ((25, 100) if compiled or quick else (10, 25, 100, 400, 1600)):
            routes.append(("variational" + tag, (N,), opts, lambda k, p, N=N, o=opts: solve_value(k, p, N, **o)[0]))
        for Ns in (((64, 128),) if compiled else ((25, 50), (50, 100), (64, 128), (100, 200))):
            routes.append(("richardson" + tag, Ns, opts, lambda k, p, Ns=Ns, o=opts: extrapolated(k, p, Ns, **o)))
        for Ns in (((16, 32, 64), (25, 50, 100)) if compiled else ((12, 24, 48), (16, 32, 64), (25, 50, 100))):
            routes.append(("romberg" + tag, Ns, opts, lambda k, p, Ns=Ns, o=opts: extrapolated(k, p, Ns, **o)))
    if hamiltonian_module() is not None:
        for N in (10, 25, 100):
            routes.append(("variational+hamiltonian", (N,), {}, lambda k, p, N=N: refined(k, p, N)))
    return routes


def time_route(fn, kind, param, repeats) -> dict:
    """Median cold (cache cleared before each run) and repeat times of one route, with its error."""
    value = fn(kind, param)  # warm-up: first-call costs of the process are not the route's
    cold, value = median_time(lambda: fn(kind, param), repeats, setup=clear_cache)
    repeat, _ = median_time(lambda: fn(kind, param), repeats)
    return {"cold": cold, "repeat": repeat, "value": value, "error": abs(value - exact(kind, param))}


def fmt_ms(t: float) -> str:
    return f"{t * 1e3:.3g}"


def matched_ratio(peer_time: float, peer_error: float, ours: list[dict], key: str = "cold") -> tuple[float, dict | None]:
    """Peer time over the fastest rodopt route with an error at most the peer's."""
    ok = [r for r in ours if r["error"] <= peer_error and np.isfinite(r[key])]
    if not ok:
        return float("nan"), None
    best = min(ok, key=lambda r: r[key])
    return peer_time / best[key], best
