"""Rotations in radians, degrees and turns: one clamp three ways, clear refusals, what
rodopt check says, and sweeps in the unit the scene used."""

import json
import math

import numpy as np
import pytest
from test_cli import cli

import rodopt
from rodopt.continuation import sweep
from rodopt.scene.angles import angle_notes, describe_rotation
from rodopt.scene.paths import unit_of
from rodopt.variational.solve import solve_variational


def twisted(rotation, elements=40):
    return {"name": "twisted", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 0.6]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"position": [0, 0, None], "rotation": rotation, "force": [0, 0, 2.0]}},
            "discretisation": {"elements": elements}, "hamiltonian": {"enabled": False}, "solver": {"stability": False}}


def test_angle_angle_deg_and_turns_are_one_clamp():
    a = rodopt.load_scene(twisted({"axis": [0, 0, 1], "angle": 1.5 * math.pi}))
    b = rodopt.load_scene(twisted({"axis": [0, 0, 2], "angle_deg": 270.0}))
    c = rodopt.load_scene(twisted({"axis": [0, 0, 1], "turns": 0.75}))
    qa = np.asarray(a.ends.end.rotation.quaternion)
    for other in (b, c):
        assert np.allclose(other.ends.end.rotation.quaternion, qa, atol=1e-15)  # literal: the same sign too
        assert other.ends.end.rotation.angle == pytest.approx(1.5 * math.pi, rel=1e-15)
    # beyond a turn the literal angle counts: 450 deg is q(90 deg) with the opposite sign
    d = rodopt.load_scene(twisted({"axis": [0, 0, 1], "angle_deg": 450.0}))
    e = rodopt.load_scene(twisted({"axis": [0, 0, 1], "angle_deg": 90.0}))
    assert np.allclose(d.ends.end.rotation.quaternion, -np.asarray(e.ends.end.rotation.quaternion), atol=1e-15)
    # and the same solution: the twisted straight rod carries m3 = K3 angle / L
    m3 = [solve_variational(s).equilibrium.m[:, 2] for s in (a, b, c)]
    assert np.allclose(m3[0], m3[1], rtol=0, atol=1e-12) and np.allclose(m3[0], m3[2], rtol=0, atol=1e-12)
    assert m3[0][0] == pytest.approx(0.6 * 1.5 * math.pi, rel=(1.5 * math.pi / 40) ** 2 / 4)


BAD = [
    ({"axis": [0, 0, 1], "angle": "180deg"},
     "ends.end.rotation.angle: expected a number in radians, got '180deg'; for degrees write angle_deg: 180 instead of angle"),
    ({"axis": [0, 0, 1], "angle": "3 rad"}, "ends.end.rotation.angle: expected a number in radians, got '3 rad'; write the number alone: angle: 3"),
    ({"axis": [0, 0, 1], "angle_deg": "90°"}, "ends.end.rotation.angle_deg: expected a number in degrees, got '90°'; write the number alone: angle_deg: 90"),
    ({"axis": [0, 0, 1], "turns": "half"}, "ends.end.rotation.turns: expected a number in turns, got 'half'; write a number"),
    ({"axis": [0, 0, 1], "angle": 3.0, "angle_deg": 180}, "ends.end.rotation.angle_deg: give one of angle (radians), angle_deg or turns, not both angle and angle_deg"),
    ({"axis": [0, 0, 1], "angle_deg": 90, "turns": 0.25}, "ends.end.rotation.turns: give one of angle (radians), angle_deg or turns"),
    ({"axis": [0, 0, 1]}, "ends.end.rotation.angle: required beside axis (radians; or angle_deg, or turns)"),
    ({"turns": 1}, "ends.end.rotation.axis: required beside turns"),
    ({"axis": [0, 0, 1], "angle_degree": 90}, "ends.end.rotation.angle_degree: unknown key (did you mean 'angle_deg'?)"),
    ({"axis": [0, 0, 1], "turns": 2000}, "ends.end.rotation.turns: 2000 turns is beyond the 10000 rad"),
    ({"quaternion": [0, 0, 0, 1], "angle": 1}, "ends.end.rotation.angle: does not go with quaternion"),
    ({"axis": [0, 0, 1], "angle_deg": True}, "ends.end.rotation.angle_deg: expected a number, got True"),
]


@pytest.mark.parametrize("rotation,message", BAD)
def test_bad_angles_name_the_key_and_the_unit(rotation, message):
    with pytest.raises(rodopt.SceneError) as e:
        rodopt.load_scene(twisted(rotation))
    assert str(e.value).startswith(message), str(e.value)


def test_check_prints_every_rotation_in_three_units_and_notes_large_radians(tmp_path):
    s = rodopt.load_scene(twisted({"axis": [0, 0, 1], "angle": 180}))
    assert describe_rotation(s.ends.end.rotation) == "180 rad = 10313.2 deg = 28.6479 turns about [0, 0, 1]"
    assert angle_notes(s) == ["ends.end.rotation.angle = 180 rad = 28.6 turns; for degrees use angle_deg"]
    for ok in ({"axis": [0, 0, 1], "angle_deg": 180}, {"axis": [0, 0, 1], "angle": 12.566}, {"axis": [0, 0, 1], "turns": 30}):
        assert angle_notes(rodopt.load_scene(twisted(ok))) == []  # degrees, two turns, turns on purpose
    (tmp_path / "t.yaml").write_text(json.dumps(twisted({"axis": [0, 0, 1], "angle": 180})))
    p = cli("check", "t.yaml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "  ends.start.rotation: identity (0 rad = 0 deg = 0 turns)" in p.stdout
    assert "  ends.end.rotation: 180 rad = 10313.2 deg = 28.6479 turns about [0, 0, 1]" in p.stdout
    assert "  note: ends.end.rotation.angle = 180 rad = 28.6 turns; for degrees use angle_deg" in p.stdout
    q = rodopt.load_scene(twisted({"quaternion": [0, 0, 1, 1]}))
    assert describe_rotation(q.ends.end.rotation).endswith("1.5708 rad = 90 deg = 0.25 turns about [0, 0, 1]")


def test_a_sweep_of_angle_deg_runs_in_degrees():
    scene = rodopt.load_scene(twisted({"axis": [0, 0, 1], "angle_deg": 90.0}, elements=30))
    r = sweep(scene, param="ends.end.rotation.angle_deg", to=180.0, steps=3, method="natural", detect_bifurcations=False)
    values = [row["parameter"] for row in r.rows]
    assert values[0] == pytest.approx(90.0) and values[-1] == pytest.approx(180.0)
    # the straight twisted rod: m3 = K3 * angle (radians) / L at every point of the sweep, up to
    # the O(theta^2) of the midpoint strains (theta the turn per element)
    for p in r.points:
        theta = math.radians(p.value) / 30
        assert p.result.equilibrium.m[0, 2] == pytest.approx(0.6 * math.radians(p.value), rel=theta**2 / 4)
    assert unit_of("ends.end.rotation.angle_deg") == "deg" and unit_of("ends.end.rotation.turns") == "turns"
    assert unit_of("ends.end.rotation.angle") == "rad" and unit_of("ends.end.force[0]") is None
    with pytest.raises(rodopt.SceneError, match="the scene gives this rotation as angle_deg: sweep ends.end.rotation.angle_deg"):
        sweep(scene, param="ends.end.rotation.angle", to=3.0)
