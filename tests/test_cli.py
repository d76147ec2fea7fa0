"""The command line: outputs, exit codes, and never losing an earlier run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import VARIATIONAL_KEYS

ROOT = Path(__file__).resolve().parents[1]

CANTILEVER = """\
name: tip
rod: {length: 1.0, stiffness: [1.0, 1.0, 1.0]}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [1.0, 0, 0]}
discretisation: {elements: 60}
"""


def cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "rodopt", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_default_scene_runs_and_never_overwrites(tmp_path):
    p = cli("run", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout == ""
    out = tmp_path / "runs" / "buckled-twisted"
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "converged" and result["scene"] == "buckled-twisted"
    v = result["variational"]
    assert v["status"] == "Solve_Succeeded" and v["elements"] == 200
    assert set(VARIATIONAL_KEYS) <= set(v)
    arrays = np.load(out / "solution.npz")
    assert arrays["s"].shape == (201,) and arrays["q"].shape == (201, 4) and arrays["r"].shape == (201, 3)
    assert arrays["u"].shape == (201, 3) and arrays["m"].shape == (201, 3)
    assert np.allclose(arrays["r"][-1], v["end_position"])
    before = (out / "result.json").read_bytes()
    p = cli("run", cwd=tmp_path)
    assert p.returncode == 0
    assert (tmp_path / "runs" / "buckled-twisted-2" / "result.json").exists()
    assert (out / "result.json").read_bytes() == before
    assert "converged" in p.stdout and "force n" in p.stdout


def test_explicit_out_refused_unless_overwrite(tmp_path):
    scene = tmp_path / "tip.yaml"
    scene.write_text(CANTILEVER)
    out = tmp_path / "out"
    assert cli("run", "--no-render", str(scene), "--out", str(out), "--quiet", cwd=tmp_path).returncode == 0
    first = json.loads((out / "result.json").read_text())
    p = cli("run", "--no-render", str(scene), "--out", str(out), "--elements", "80", cwd=tmp_path)
    assert p.returncode == 2 and "--overwrite" in p.stderr and "Traceback" not in p.stderr
    assert json.loads((out / "result.json").read_text()) == first
    p = cli("run", "--no-render", str(scene), "--out", str(out), "--elements", "80", "--overwrite", "--quiet", cwd=tmp_path)
    assert p.returncode == 0
    assert json.loads((out / "result.json").read_text())["variational"]["elements"] == 80
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".")]  # no staging leftovers


def test_not_converged_is_exit_3_with_last_iterate(tmp_path):
    scene = tmp_path / "tip.yaml"
    scene.write_text(CANTILEVER + "solver: {max_iter: 1}\n")
    out = tmp_path / "out"
    p = cli("run", "--no-render", str(scene), "--out", str(out), cwd=tmp_path)
    assert p.returncode == 3
    assert "NOT CONVERGED" in p.stdout and "Maximum_Iterations_Exceeded" in p.stdout
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "failed"
    assert result["variational"]["status"] == "Maximum_Iterations_Exceeded"
    assert not (out / "solution.npz").exists() and (out / "last_iterate.npz").exists()


def test_check_describes_the_model(tmp_path):
    scene = tmp_path / "tip.yaml"
    scene.write_text(CANTILEVER)
    p = cli("check", str(scene), cwd=tmp_path)
    assert p.returncode == 0
    assert "valid" in p.stdout and "60 free nodes" in p.stdout and "dead load" in p.stdout
    assert not any(tmp_path.glob("runs"))


def test_guess_from_an_earlier_run(tmp_path):
    scene = tmp_path / "tip.yaml"
    scene.write_text(CANTILEVER)
    assert cli("run", "--no-render", str(scene), "--out", str(tmp_path / "a"), "--quiet", cwd=tmp_path).returncode == 0
    again = tmp_path / "again.yaml"
    again.write_text(CANTILEVER.replace("elements: 60", "elements: 120") + f"initial_guess: {{from: {tmp_path / 'a'}}}\n")
    assert cli("run", "--no-render", str(again), "--out", str(tmp_path / "b"), "--quiet", cwd=tmp_path).returncode == 0
    a = json.loads((tmp_path / "a" / "result.json").read_text())["variational"]
    b = json.loads((tmp_path / "b" / "result.json").read_text())["variational"]
    assert b["iterations"] < a["iterations"]
    assert b["initial_guess"]["source"].startswith("from")
