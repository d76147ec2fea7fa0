"""Many solves (issue 13): rodopt.solve_many in-process, on local workers, through a scheduler.

    python scripts/bench_batch.py [--repeats 5] [--only loads,scaling,overhead]

1. loads: 50 loads on the cantilever, N = 100, the variational answer with the stability
   label (checks="label"), in-process. Target <= 0.5 s. Beside it, measured in the same
   run: the notebook loops it replaces (rodopt.solve per point with every check; and the
   hand-written loop with the checks off and warm starts), and the first call in this
   process (the problem built then).
2. scaling: a 1,000-point grid (40 loads x 25 stiffnesses, N = 100, checks="label") on a
   LocalCluster of 2 workers against one of 1 worker, both started before the timing (and
   rodopt imported on every worker), runs alternating between them. Target >= 1.7x.
3. overhead: 1,000 trivial points (N = 2, checks="none") through a scheduler and a worker
   started here as separate processes (`dask scheduler`, `dask worker`): the time that is
   not solving, (wall time - the points' own seconds) / points, beside the same in-process
   (and the plain difference of wall times, which on a busy machine is mostly the noise of
   the solves). Target <= 5 ms a point.

Every figure is a median of --repeats runs; the load average is printed with each, since
on a shared machine the scaling figure means little when the cores are busy.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import rodopt  # noqa: E402
from rodopt.run import solve  # noqa: E402
from rodopt.variational import solve as vs  # noqa: E402

LOADS = np.linspace(0.1, 5.0, 50)


def cantilever(N: int, **extra) -> rodopt.Scene:
    return rodopt.load_scene({"name": "cantilever", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                       "end": {"force": [1.0, 0, 0]}},
                              "discretisation": {"elements": N}, **extra})


def load() -> str:
    return "load average %.2f %.2f %.2f" % os.getloadavg()


def median_of(fn, repeats: int) -> tuple[float, list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def bench_loads(repeats: int) -> None:
    scene = cantilever(100)
    params = {"ends.end.force[0]": LOADS}
    vs._PROBLEMS.clear()
    t0 = time.perf_counter()
    rodopt.solve_many(scene, params, checks="label", save="none")
    first = time.perf_counter() - t0
    quiet = scene.replace("hamiltonian.enabled", False).replace("solver.stability", False)

    def hand_loop():
        prev = None
        for P in LOADS:
            s = quiet.replace("ends.end.force[0]", float(P))
            prev = vs.solve_variational(s, guess=None if prev is None else prev.equilibrium.q,
                                        lam_g=None if prev is None else prev.lam_g)
        return prev

    # interleaved, so that both see the same moments of a shared machine
    times, loops, batch = [], [], None
    for _ in range(repeats):
        t, _, batch = median_of(lambda: rodopt.solve_many(scene, params, checks="label"), 1)
        times.append(t)
        loops.append(median_of(hand_loop, 1)[0])
    med, hand = statistics.median(times), statistics.median(loops)
    ratios = statistics.median(t / h for t, h in zip(times, loops))
    assert (batch.table.status == "converged").all()
    its = batch.table.iterations.to_numpy()
    t0 = time.perf_counter()
    for P in LOADS[:10]:
        solve(scene.replace("ends.end.force[0]", float(P)))
    default = (time.perf_counter() - t0) * len(LOADS) / 10
    print(f"\n1. 50 loads, N = 100, checks='label', in-process ({load()})")
    print(f"   solve_many: median {med:.3f} s of {repeats} ({', '.join(f'{t:.3f}' for t in times)}); "
          f"target <= 0.5 s: {'met' if med <= 0.5 else 'NOT met'}")
    print(f"   per point {1e3 * med / len(LOADS):.2f} ms, solver iterations (Ipopt or the planar Newton) {its.sum()} "
          f"(first point {its[0]}, then {np.mean(its[1:]):.2f} on average)")
    print(f"   first call in this process (problem built): {first:.3f} s")
    print(f"   peers, same run: hand-written loop, checks off, warm starts {hand:.3f} s "
          f"(solve_many / loop = {med / hand:.2f}, median of the {repeats} paired ratios {ratios:.2f}; "
          f"solve_many labels every point too); "
          f"rodopt.solve per point, every check: {default:.1f} s (from 10 points; {default / med:.0f}x)")


def bench_scaling(repeats: int) -> None:
    from distributed import Client, LocalCluster

    scene = cantilever(100)
    params = {"rod.stiffness[1]": np.linspace(1.0, 2.0, 25), "ends.end.force[0]": np.linspace(0.1, 5.0, 40)}
    env = {"PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    clusters = {}
    try:
        for n in (1, 2):
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Port .* is already in use")
                lc = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, env=env,
                                  silence_logs=logging.ERROR)
            c = Client(lc, set_as_default=False)
            c.run(lambda: __import__("rodopt.batch.chunk"))
            clusters[n] = (lc, c)
        inproc, _, ref = median_of(lambda: rodopt.solve_many(scene, params, checks="label", save="none"), 1)
        times = {1: [], 2: []}
        busy = {1: [], 2: []}
        loads = []
        for _ in range(repeats):
            for n in (1, 2):
                t0 = time.perf_counter()
                b = rodopt.solve_many(scene, params, checks="label", save="none", client=clusters[n][1])
                times[n].append(time.perf_counter() - t0)
                busy[n].append(float(b.table.seconds.sum()))
                loads.append(os.getloadavg()[0])
                cols = ["end_x", "force_x", "start_moment_y", "energy"]
                assert np.array_equal(b.table[cols].to_numpy(), ref.table[cols].to_numpy())
        m1, m2 = statistics.median(times[1]), statistics.median(times[2])
        print(f"\n2. 1,000-point grid (40 loads x 25 stiffnesses), N = 100, checks='label'")
        print(f"   1 worker:  median {m1:.2f} s ({', '.join(f'{t:.2f}' for t in times[1])})")
        print(f"   2 workers: median {m2:.2f} s ({', '.join(f'{t:.2f}' for t in times[2])})")
        print(f"   speed-up {m1 / m2:.2f}x; target >= 1.7x: {'met' if m1 / m2 >= 1.7 else 'NOT met'}; "
              f"in-process {inproc:.2f} s; tables identical to the in-process one")
        print(f"   1-minute load average during the runs {min(loads):.1f}-{max(loads):.1f} "
              f"(2 cores: above ~2 the workers share them with others); the points' own seconds summed: "
              f"1 worker {statistics.median(busy[1]):.2f} s, 2 workers {statistics.median(busy[2]):.2f} s "
              f"(equal on free cores; larger when the two workers compete)")
    finally:
        for lc, c in clusters.values():
            c.close()
            lc.close()


def _timed(fn) -> tuple[float, float]:
    """(wall seconds, the sum of the points' own seconds) of one batch."""
    t0 = time.perf_counter()
    b = fn()
    return time.perf_counter() - t0, float(b.table.seconds.sum())


def bench_overhead(repeats: int) -> None:
    from distributed import Client

    scene = cantilever(2)
    params = {"ends.end.force[0]": np.linspace(0.1, 1.0, 1000)}
    d = Path(tempfile.mkdtemp(prefix="rodopt-bench-"))
    sf = d / "scheduler.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    common = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sf)], **common)]
    try:
        while not sf.exists():
            time.sleep(0.1)
        address = json.loads(sf.read_text())["address"]
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                       "--no-dashboard", "--name", "bench-0"], **common))
        with Client(address, set_as_default=False) as c:
            c.wait_for_workers(1)
            c.run(lambda: __import__("rodopt.batch.chunk"))
        print(f"\n3. overhead per point through a scheduler and a worker in other processes ({load()})")
        print("   overhead = (wall time - the points' own seconds) / points: what is not solving "
              "(submitting, shipping, gathering, the table), robust to the noise of the solves themselves")
        for chunk in (25, 1):
            run = lambda **kw: rodopt.solve_many(scene, params, checks="none", save="none", chunk=chunk, **kw)  # noqa: E731
            run()
            run(scheduler=address)  # the worker builds its problem
            here = [_timed(run) for _ in range(repeats)]
            there = [_timed(lambda: run(scheduler=address)) for _ in range(repeats)]
            oh_here = statistics.median((w - s) / 1000 for w, s in here)
            oh_there = statistics.median((w - s) / 1000 for w, s in there)
            raw = (statistics.median(w for w, _ in there) - statistics.median(w for w, _ in here)) / 1000
            print(f"   chunk {chunk:>2}: in-process {1e3 * oh_here:.2f} ms a point besides the solves, through the "
                  f"scheduler {1e3 * oh_there:.2f} ms (connecting included; medians of {repeats}); wall-time "
                  f"difference {1e3 * raw:.2f} ms a point"
                  + ("; target <= 5 ms: " + ("met" if oh_there <= 5e-3 else "NOT met") if chunk == 25 else
                     " (one task a point: the worst case)"))
        with Client(address, set_as_default=False) as c:
            c.shutdown()
    finally:
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", default="loads,scaling,overhead")
    args = ap.parse_args()
    parts = args.only.split(",")
    print(f"rodopt {rodopt.__version__}, {os.cpu_count()} cores, {load()}")
    if "loads" in parts:
        bench_loads(args.repeats)
    if "scaling" in parts:
        bench_scaling(max(1, min(args.repeats, 3)))
    if "overhead" in parts:
        bench_overhead(args.repeats)


if __name__ == "__main__":
    main()
