"""Bad scenes are refused before any solve: one line naming the key (and the YAML line),
exit status 2, no traceback, nothing written."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import rodopt
from rodopt.scene import SceneError

ROOT = Path(__file__).resolve().parents[1]

GOOD = """\
name: good
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.9]
    rotation: {axis: [0, 0, 1], angle: 0.5}
discretisation:
  elements: 40
"""

# (what is wrong, replacement of the good scene's text, expected key path, expected line)
BAD = [
    ("negative stiffness", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: [1.0, -1.0, 1.0]"), "rod.stiffness[1]", 4),
    ("zero length", ("length: 1.0", "length: 0"), "rod.length", 3),
    ("misspelt key", ("stiffness:", "stifness:"), "rod.stifness", 4),
    ("misspelt section", ("discretisation:", "discretization:"), "discretization", 12),
    ("unknown end key", ("rotation: identity", "rotaton: identity"), "ends.start.rotaton", 8),
    ("NaN", ("length: 1.0", "length: .nan"), "rod.length", 3),
    ("infinity", ("position: [0, 0, 0.9]", "position: [0, 0, .inf]"), "ends.end.position", 10),
    ("string number", ("length: 1.0", "length: '1.0'"), "rod.length", 3),
    ("boolean number", ("elements: 40", "elements: true"), "discretisation.elements", 13),
    ("fractional count", ("elements: 40", "elements: 40.5"), "discretisation.elements", 13),
    ("too few elements", ("elements: 40", "elements: 1"), "discretisation.elements", 13),
    ("short vector", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: [1.0, 1.0]"), "rod.stiffness", 4),
    ("zero quaternion", ("{axis: [0, 0, 1], angle: 0.5}", "{quaternion: [0, 0, 0, 0]}"), "ends.end.rotation.quaternion", 11),
    ("zero axis", ("{axis: [0, 0, 1], angle: 0.5}", "{axis: [0, 0, 0], angle: 0.5}"), "ends.end.rotation.axis", 11),
    ("unknown rotation", ("rotation: identity", "rotation: upright"), "ends.start.rotation", 8),
    ("too far apart", ("position: [0, 0, 0.9]", "position: [0, 0.6, 0.9]"), "ends.end.position", 10),
    ("exactly the length", ("position: [0, 0, 0.9]", "position: [0, 0, 1.0]"), "ends.end.position", 10),
    ("force on held coordinate", ("rotation: {axis: [0, 0, 1], angle: 0.5}", "force: [0, 0.5, 0]"), "ends.end.force[1]", 11),
    ("free translation", ("position: [0, 0, 0]\n    rotation: identity\n  end:\n    position: [0, 0, 0.9]",
                          "position: [0, 0, null]\n    rotation: identity\n  end:\n    position: [0, 0, null]"), "ends", 5),
    ("nothing holds the rotation", (
        "    rotation: identity\n  end:\n    position: [0, 0, 0.9]\n    rotation: {axis: [0, 0, 1], angle: 0.5}\n",
        "  end:\n    force: [0, 0, 0]\n"), "ends", 5),
    ("table not covering the rod", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: {s: [0, 0.5], values: [[1,1,1],[2,2,2]]}"),
     "rod.stiffness.s", 4),
    ("table not increasing", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: {s: [0, 0.7, 0.5, 1], values: [[1,1,1],[2,2,2],[1,1,1],[1,1,1]]}"),
     "rod.stiffness", 4),
    ("table wrong rows", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: {s: [0, 1], values: [[1,1,1]]}"), "rod.stiffness", 4),
    ("malformed YAML", ("stiffness: [1.0, 1.0, 1.0]", "stiffness: [1.0, 1.0, 1.0"), "", None),
    ("duplicate key", ("  length: 1.0\n", "  length: 1.0\n  length: 2.0\n"), "", 4),
    ("not a mapping", (GOOD, "- 1\n- 2\n"), "", None),
    ("point load outside the rod", ("elements: 40\n", "elements: 40\nloads:\n  point:\n    - {s: 1.5, force: [1, 0, 0]}\n"),
     "loads.point[0].s", 16),
    ("load range backwards", ("elements: 40\n", "elements: 40\nloads:\n  distributed:\n"
                              "    - {force_per_length: [0, 0, -1], from: 0.6, to: 0.2}\n"), "loads.distributed[0].to", 16),
    ("non-finite weight", ("elements: 40\n", "elements: 40\nloads:\n  gravity: {weight_per_length: .inf}\n"),
     "loads.gravity.weight_per_length", 15),
]


def _bad_text(replace):
    old, new = replace
    assert old in GOOD
    return GOOD.replace(old, new, 1)


def test_good_scene_is_valid(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(GOOD)
    scene = rodopt.load_scene(path)
    assert scene.name == "good"


@pytest.mark.parametrize("what, replace, key, line", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_error_names_key_and_line(tmp_path, what, replace, key, line):
    path = tmp_path / "bad.yaml"
    path.write_text(_bad_text(replace))
    with pytest.raises(SceneError) as info:
        rodopt.load_scene(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    if key:
        assert f": {key}: " in message
    if line:
        assert f"{path}:{line}:" in message
    if what == "free translation":
        assert "translate along z" in message
    if what == "misspelt key":
        assert "did you mean 'stiffness'" in message


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "rodopt", *args], capture_output=True, text=True, cwd=cwd, env=env)


@pytest.mark.parametrize("what", ["negative stiffness", "malformed YAML", "too far apart", "misspelt key", "point load outside the rod"])
def test_cli_refuses_bad_scene_and_writes_nothing(tmp_path, what):
    replace = next(b[1] for b in BAD if b[0] == what)
    path = tmp_path / "bad.yaml"
    path.write_text(_bad_text(replace))
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "result.json").write_text("{}")
    for args in (["check", str(path)], ["run", str(path), "--out", str(tmp_path / "new")],
                 ["run", str(path), "--out", str(earlier), "--overwrite"]):
        p = _cli(*args, cwd=tmp_path)
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert str(path) in p.stderr
    assert not (tmp_path / "new").exists()
    assert (earlier / "result.json").read_text() == "{}"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.yaml", "earlier"]


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        rodopt.load_scene(tmp_path / "nope.yaml")
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(SceneError, match="empty"):
        rodopt.load_scene(tmp_path / "empty.yaml")


def test_symmetric_scenes_are_accepted_with_gauges():
    """Pinned-pinned isotropic: legitimate, with the spin and the chord rotation gauged."""
    from rodopt.scene import build_scene, supports_of

    sup = supports_of(build_scene({"rod": {"length": 1, "stiffness": [1, 1, 1]},
                                   "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0, 0, 0.5]}}}))
    assert sup.spin and sup.rotation_axis is not None
    assert abs(abs(sup.rotation_axis[2]) - 1) < 1e-12
    # a pin with a dead load: rotation about the load line through the pin
    sup = supports_of(build_scene({"rod": {"length": 1, "stiffness": [1, 2, 1]},
                                   "ends": {"start": {"position": [0, 0, 0]}, "end": {"force": [1, 0, 0]}}}))
    assert not sup.spin and abs(abs(sup.rotation_axis[0]) - 1) < 1e-12


def test_yaml_reads_exponent_numbers_as_numbers(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD + "solver:\n  tol: 1e-8\n  max_seconds: 2E+1\n")
    scene = rodopt.load_scene(path)
    assert scene.solver.tol == 1e-8 and scene.solver.max_seconds == 20.0


def test_scenes_compare_by_their_fields_whatever_their_caches_hold():
    """Two loads of one scene are equal after each has been solved (its private caches then
    hold numpy arrays, which pydantic's own == compared and raised on); another scene is not."""
    path = ROOT / "configs" / "cantilever-alpha3.yaml"
    a, b = rodopt.load_scene(path), rodopt.load_scene(path)
    rodopt.solve(a)
    rodopt.solve(b)
    assert a == b and not (a != b)
    assert a.rod == b.rod and hash(a.rod) == hash(b.rod)
    assert a != a.with_elements(a.discretisation.elements + 1)
    assert a != rodopt.load_scene(ROOT / "configs" / "cantilever.yaml")
