"""Faults: interrupts, time and iteration limits, numerical trouble, determinism."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import cantilever, clamped_clamped

from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational

ROOT = Path(__file__).resolve().parents[1]

LONG = """\
rod: {length: 1, stiffness: [1, 1, 1]}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {position: [0, 0, 0.5], rotation: {axis: [0, 0, 1], angle: 3}}
discretisation: {elements: 40000}
solver: {ipopt: {print_frequency_iter: 1}}  # an Ipopt option of its own: Ipopt on the mesh, not mesh sequencing
"""


def test_ctrl_c_stops_the_solve_and_keeps_earlier_results(tmp_path):
    scene = tmp_path / "long.yaml"
    scene.write_text(LONG)
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text('{"earlier": true}')
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "rodopt", "run", str(scene), "--out", str(out), "--overwrite"],
                         stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    for line in p.stderr:  # wait until Ipopt is iterating
        if "Ipopt iteration" in line:
            break
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert json.loads((out / "result.json").read_text()) == {"earlier": True}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["long.yaml", "out"]


def test_iteration_limit_reported():
    r = solve_variational(build_scene({**cantilever(2.0, elements=50), "solver": {"max_iter": 2}}))
    assert not r.converged and r.status == "Maximum_Iterations_Exceeded"
    assert "max_iter" in r.message
    assert r.iterations == 2


def test_wall_time_limit_reported():
    r = solve_variational(build_scene({**clamped_clamped(0.3, elements=4000), "solver": {"max_seconds": 1e-3}}))
    assert not r.converged and r.status == "Maximum_WallTime_Exceeded"
    assert "max_seconds" in r.message


def test_nan_in_the_functions_is_a_status_not_a_crash():
    scene = build_scene(cantilever(1.0, elements=20))
    guess = np.full((21, 4), np.nan)
    r = solve_variational(scene, guess=guess)
    assert not r.converged and r.status == "Invalid_Number_Detected"


def test_degenerate_guess_is_a_status_not_a_crash():
    """All-zero Euler parameters make the midpoint tangent d3/|q|^2 undefined (0/0): the
    first evaluation is NaN, which Ipopt reports as such, not a crash and not a solution."""
    scene = build_scene(cantilever(1.0, elements=20))
    r = solve_variational(scene, guess=np.zeros((21, 4)))
    assert not r.converged and r.status == "Invalid_Number_Detected"
    assert r.message.startswith("not converged: Invalid_Number_Detected")


def _run_twice(tmp_path, name):
    scene = tmp_path / f"{name}.yaml"
    scene.write_text(LONG.replace("elements: 40000", "elements: 300"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    outs = []
    for k in range(2):
        out = tmp_path / f"{name}-{k}"
        subprocess.run([sys.executable, "-m", "rodopt", "run", "--no-render", str(scene), "--out", str(out), "--quiet"],
                       check=True, cwd=tmp_path, env=env)
        outs.append(np.load(out / "solution.npz"))
    return outs


def test_repeated_runs_are_bit_identical(tmp_path):
    a, b = _run_twice(tmp_path, "det")
    assert set(a.files) == set(b.files)
    for key in a.files:
        assert np.array_equal(a[key], b[key]), key
    # and in-process, with the problem cached between the two solves
    scene = build_scene(clamped_clamped(0.6, elements=150))
    x1 = solve_variational(scene).equilibrium
    x2 = solve_variational(scene).equilibrium
    assert np.array_equal(x1.q, x2.q) and np.array_equal(x1.force, x2.force)
