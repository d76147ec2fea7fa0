"""The quadratic energy is no slower through the constitutive object than before it (issue 11).

Three versions of the same quadratic scene, each timed in fresh processes, interleaved:
  today     the code before the constitutive object (``--baseline``, default the merge base
            of HEAD and main), exported with ``git archive`` to a temporary directory;
  explicit  this tree, the scene as it is (the diagonal law: every formula explicit);
  general   this tree, the same W written as ``rod.energy.expression`` (the general path:
            the expression parsed into CasADi, phi by Newton with its implicit derivative).
Measured: the first variational solve of a process (CasADi construction included), the median
of repeated solves (the problem cached, as in sweeps), the first and repeated Hamiltonian
shootings (CVODES). Prints medians over ``--processes`` processes and the ratios to today.

    python scripts/bench_constitutive.py [--elements 200] [--processes 5] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
QUADRATIC = "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2)"

CHILD = r"""
import json, sys, time
from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational
from rodopt.hamiltonian.solve import solve_hamiltonian

elements, repeats, general = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "general"
rod = {"length": 1.0, "stiffness": [1.0, 2.5, 0.7], "intrinsic_strains": [0.3, 0.0, 0.5]}
if general:
    rod["energy"] = {"expression": %r}
scene = build_scene({"name": "bench", "rod": rod,
                     "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [1.5, 0.8, -0.6]}},
                     "discretisation": {"elements": elements}})
out = {}
t = time.perf_counter(); v = solve_variational(scene); out["variational_first"] = time.perf_counter() - t
assert v.converged, v.message
times = []
for _ in range(repeats):
    t = time.perf_counter(); solve_variational(scene); times.append(time.perf_counter() - t)
out["variational_repeat"] = sorted(times)[len(times) // 2]
t = time.perf_counter(); h = solve_hamiltonian(scene, v.equilibrium); out["hamiltonian_first"] = time.perf_counter() - t
assert h.converged, h.message
times = []
for _ in range(repeats):
    t = time.perf_counter(); solve_hamiltonian(scene, v.equilibrium); times.append(time.perf_counter() - t)
out["hamiltonian_repeat"] = sorted(times)[len(times) // 2]
out["tip"] = v.equilibrium.end_position.tolist()
print(json.dumps(out))
""" % QUADRATIC


def baseline_tree(ref: str, where: Path) -> Path:
    """The rodopt package at ``ref``, exported into ``where``."""
    archive = where / "baseline.tar"
    subprocess.run(["git", "archive", "--format=tar", "-o", str(archive), ref, "rodopt"], cwd=ROOT, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(where / "baseline", filter="data")
    return where / "baseline"


def run(path: Path, args, general: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(path), RODOPT_CACHE=str(path / ".cache"))
    out = subprocess.run([sys.executable, "-c", CHILD, str(args.elements), str(args.repeats),
                          "general" if general else "explicit"], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--elements", type=int, default=200)
    p.add_argument("--processes", type=int, default=5)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--baseline", default=None, help="git ref of 'today' (default: merge-base of HEAD and main)")
    args = p.parse_args()
    ref = args.baseline or subprocess.run(["git", "merge-base", "HEAD", "main"], cwd=ROOT, capture_output=True,
                                          text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        today = baseline_tree(ref, Path(tmp))
        versions = {"today": (today, False), "explicit": (ROOT, False), "general": (ROOT, True)}
        runs: dict[str, list[dict]] = {k: [] for k in versions}
        for _ in range(args.processes):
            for name, (path, general) in versions.items():
                runs[name].append(run(path, args, general))
    tips = {name: np.array(r[0]["tip"]) for name, r in runs.items()}
    print(f"quadratic anisotropic cantilever, {args.elements} elements; today = {ref[:12]}; medians of "
          f"{args.processes} processes ({args.repeats} repeats each for the repeated solves)")
    keys = ("variational_first", "variational_repeat", "hamiltonian_first", "hamiltonian_repeat")
    print(f"{'':20s}" + "".join(f"{k:>12s}" for k in versions) + f"{'explicit/today':>16s}{'general/today':>15s}")
    for key in keys:
        med = {name: float(np.median([r[key] for r in rs])) for name, rs in runs.items()}
        print(f"{key:20s}" + "".join(f"{med[k] * 1e3:10.2f}ms" for k in versions)
              + f"{med['explicit'] / med['today']:16.3f}{med['general'] / med['today']:15.3f}")
    print(f"tip of today - explicit: {np.max(np.abs(tips['today'] - tips['explicit'])):.1e}, "
          f"explicit - general: {np.max(np.abs(tips['explicit'] - tips['general'])):.1e}")


if __name__ == "__main__":
    main()
