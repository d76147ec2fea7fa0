"""rodopt run writes report.html/report.md and hamiltonian.npz; rodopt report rebuilds them
(embedding the PNGs result.json lists under "pictures"); rodopt compare compares two runs."""

import base64
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, cantilever

from rodopt.cli import main

SCENE = """rod: {length: 1.0, stiffness: [1.0, 1.0, 1.0]}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [2.0, 0, 0]}
discretisation: {elements: 40}
"""
# an 8x8 PNG, written byte by byte so the test needs no image library
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAgAAAAIAQMAAAD+wSzIAAAABlBMVEX///+/v7+jQ3Y5AAAADklEQVQI12P4AIX8EAgALgAD/aNpbtIAAAAASUVORK5CYII="
)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    scene = base / "tip.yaml"
    scene.write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-m", "rodopt", "run", str(scene), "--out", str(base / "a")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "cross-check: AGREE" in done.stdout
    assert main(["run", str(scene), "--out", str(base / "b"), "--elements", "80", "--quiet"]) == 0
    return base


def test_run_writes_the_report_and_the_shooting_arrays(runs):
    a = runs / "a"
    for name in ("result.json", "solution.npz", "hamiltonian.npz", "report.html", "report.md"):
        assert (a / name).is_file(), name
    html = (a / "report.html").read_text()
    assert "agrees within the expected discretisation error" in html
    assert html.count("data:image/png;base64,") >= 6
    assert "<script" not in html and "http://" not in html and "https://" not in html  # readable offline
    md = (a / "report.md").read_text()
    assert md.startswith("# rodopt report: tip") and "| force n |" in md
    with np.load(a / "hamiltonian.npz") as h:
        assert h["s"].shape == (41,) and "nu" in h.files
    d = json.loads((a / "result.json").read_text())
    assert d["hamiltonian"]["status"] == "converged" and d["cross_check"] == "agree"
    for name in d.get("pictures", []):  # the renderer ran before the report: its PNGs are inside
        assert base64.b64encode((a / name).read_bytes()).decode() in html, name
    assert d["comparison"]["max_position_difference"] == pytest.approx(
        np.max(np.linalg.norm(np.load(a / "solution.npz")["r"] - np.load(a / "hamiltonian.npz")["r"], axis=1)))


def test_report_rebuilds_and_embeds_listed_pictures(runs, capsys):
    a = runs / "a"
    (a / "render.png").write_bytes(PNG)
    d = json.loads((a / "result.json").read_text())
    d["pictures"] = ["render.png", "missing.png"]
    (a / "result.json").write_text(json.dumps(d))
    (a / "report.html").unlink()
    assert main(["report", str(a)]) == 0
    html = (a / "report.html").read_text()
    assert base64.b64encode(PNG).decode() in html
    assert "missing.png: listed in result.json but not a PNG file" in html
    assert "wrote" in capsys.readouterr().out


def test_compare_two_meshes(runs, capsys):
    out = runs / "cmp"
    assert main(["compare", str(runs / "a"), str(runs / "b"), "--out", str(out)]) == 0
    md = capsys.readouterr().out
    assert "| discretisation.elements | 40 | 80 |" in md
    assert "Observed order of the variational error" in md
    row = next(line for line in md.splitlines() if line.startswith("| position |"))
    assert float(row.split("|")[-2]) == pytest.approx(2.0, abs=0.1)
    assert (out / "compare.html").is_file() and (out / "compare.md").is_file()
    assert main(["compare", str(runs / "a"), str(runs / "b"), "--out", str(out), "--quiet"]) == 2  # no silent overwrite


def test_report_of_a_missing_directory_is_bad_input(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_report_says_when_the_cross_check_failed(tmp_path):
    from rodopt.io.rundir import staged, write_result
    from rodopt.cli.run import write_artifacts
    from rodopt import solve
    from rodopt.scene import build_scene

    result = solve(build_scene(cantilever(1.0, elements=30) | {"hamiltonian": {"max_newton_iterations": 0}}))
    with staged(tmp_path / "r") as stage:
        write_result(stage, result)
        written = write_artifacts(stage, result, None)
    assert "hamiltonian_last_iterate.npz" in written
    html = (tmp_path / "r" / "report.html").read_text()
    assert "Hamiltonian cross-check FAILED" in html


def test_unconverged_variational_run_reports_no_answer(tmp_path):
    scene = tmp_path / "f.yaml"
    scene.write_text(SCENE.replace("end: {force: [2.0, 0, 0]}", "end: {position: [0, 0, 0.5], rotation: identity}")
                     + "solver: {max_iter: 1}\n")
    assert main(["run", str(scene), "--out", str(tmp_path / "f"), "--quiet"]) == 3
    md = (tmp_path / "f" / "report.md").read_text()
    assert "NOT CONVERGED" in md and "There is no answer" in md
    assert not (tmp_path / "f" / "hamiltonian.npz").exists()
    d = json.loads((tmp_path / "f" / "result.json").read_text())
    assert d["hamiltonian"]["status"] == "not run" and d["cross_check"] == "not run"
