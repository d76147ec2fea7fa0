"""What a run directory says to an engineer: along.csv, the summary in result.json and on
the command line, and the report that starts with them."""

import json

import numpy as np
import pytest
from test_cli import cli

from rodopt.geometry import quaternion as quat

STRIP = """\
name: strip
rod:
  length: 0.3
  section: {shape: rectangle, width: 0.02, thickness: 0.0005}
  material: {youngs_modulus: 2.0e11, shear_modulus: 8.0e10}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [0, 0.1, 0]}
discretisation: {elements: 40}
"""


def _read_along(path):
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    header = lines[len(comments)].split(",")
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=len(comments) + 1)
    return comments, header, data


@pytest.fixture(scope="module")
def strip_run(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("strip")
    (tmp_path / "strip.yaml").write_text(STRIP)
    p = cli("run", "strip.yaml", "--out", "out", "--no-render", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    return p, tmp_path / "out"


def test_run_writes_along_csv_and_the_summary_first(strip_run):
    p, out = strip_run
    comments, header, data = _read_along(out / "along.csv")
    assert header[:4] == ["s", "x", "y", "z"] and header[-4:] == ["bending_stress", "axial_stress", "normal_stress", "shear_stress"]
    assert {"d1x", "d3z", "u1", "u3", "m1", "m3", "mx", "mz", "nx", "nz"} <= set(header)
    assert any("units" in c for c in comments)
    sol = np.load(out / "solution.npz")
    col = {name: data[:, i] for i, name in enumerate(header)}
    assert data.shape == (41, len(header))
    assert np.array_equal(col["s"], sol["s"]) and np.array_equal(np.c_[col["x"], col["y"], col["z"]], sol["r"])
    D = quat.directors(sol["q"])
    assert np.allclose(np.c_[col["d2x"], col["d2y"], col["d2z"]], D[:, :, 1], rtol=0, atol=1e-15)
    assert np.array_equal(np.c_[col["m1"], col["m2"], col["m3"]], sol["m"])
    assert np.allclose(np.c_[col["mx"], col["my"], col["mz"]], quat.body_to_fixed(sol["q"], sol["m"]), atol=1e-17)
    # the root of the strip carries the largest stress, M c / I
    assert np.argmax(col["bending_stress"]) == 0
    assert abs(col["bending_stress"][0] / (abs(col["m1"][0]) * 0.00025 / (0.02 * 0.0005**3 / 12)) - 1) < 1e-14
    result = json.loads((out / "result.json").read_text())
    assert list(result)[:4] == ["status", "scene", "rodopt_version", "summary"]
    s = result["summary"]
    assert s["stresses"]["max_bending_stress"]["value"] == col["bending_stress"][0]
    assert result["rod"]["section"]["shape"] == "rectangle"
    lines = p.stdout.splitlines()
    assert lines[0].startswith("strip: converged")
    assert lines[1].startswith("  tip displacement (end) [0, 0.0214")
    assert any(line.startswith("  reaction at the start (position xyz, rotation (clamped)): force [0, -0.1, 0]") for line in lines)
    assert any(line.startswith("  stresses: bending 3.5") for line in lines)
    report = (out / "report.md").read_text()
    assert report.index("## Engineering summary") < report.index("## Results side by side")
    assert "| tip rotation | 6.16" in report


def test_a_failed_run_writes_its_last_iterate_along(tmp_path):
    (tmp_path / "strip.yaml").write_text(STRIP.replace("end: {force: [0, 0.1, 0]}", "end: {force: [0, 3.0, 0]}")
                                         + "solver: {max_iter: 1}\n")
    p = cli("run", "strip.yaml", "--out", "out", "--no-render", cwd=tmp_path)
    assert p.returncode == 3
    out = tmp_path / "out"
    assert not (out / "along.csv").exists()
    comments, header, data = _read_along(out / "last_iterate_along.csv")
    assert "NOT CONVERGED" in comments[0] and data.shape[0] == 41
    assert "summary" not in json.loads((out / "result.json").read_text())


def test_report_puts_the_pictures_before_the_verification_plots(strip_run, tmp_path):
    import base64
    import shutil

    from rodopt.report.data import read_run
    from rodopt.report.run_report import build

    out = tmp_path / "out"
    shutil.copytree(strip_run[1], out)
    png = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg==")
    (out / "rod_iso.png").write_bytes(png)
    result = json.loads((out / "result.json").read_text())
    result["pictures"] = ["rod_iso.png"]
    (out / "result.json").write_text(json.dumps(result))
    doc = build(read_run(out))
    order = [b[1] for b in doc.blocks if b[0] in ("h2", "figure")]
    assert order.index("Engineering summary") < order.index("Pictures") < order.index("rod_iso.png") \
        < order.index("Results side by side") < order.index("Both solutions")
