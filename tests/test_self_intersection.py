"""How close a rod comes to itself (rodopt.geometry.self_intersection): against closed forms
and an independent dense search, in result.json, and along a sweep whose rod passes through
itself (branch.csv, summary.json, the CLI and the report)."""

import contextlib
import csv
import io
import json
import math

import numpy as np
import pytest
from conftest import cantilever
from scipy.optimize import lsq_linear
from scipy.spatial.distance import cdist

import rodopt
from rodopt.cli import main
from rodopt.geometry.self_intersection import NEIGHBOUR_ELEMENTS, TURNED_BACK, segment_distances, self_intersection


def by_arclength(r):
    """(s, r) with s the polyline's own arc length."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(r, axis=0), axis=1))], r


def dense_search(s, r, radius=None, samples=2000):
    """The same question answered by brute force: the polyline sampled finely, every pair's
    distance computed (O(n^2)), and the smallest local minimum of it (no neighbouring pair
    on the grid closer, whatever the tests say of that one) among pairs that pass the two
    tests (not neighbours, turned back): an approach of two parts, not the edge of the
    neighbourhood. Accurate to the sample spacing (s[-1] - s[0]) / samples."""
    t = np.linspace(s[0], s[-1], samples + 1)
    x = np.column_stack([np.interp(t, s, r[:, j]) for j in range(3)])
    h = np.diff(s).max()
    neighbours = max(NEIGHBOUR_ELEMENTS * h, math.pi * radius if radius else 0.0)
    apart = np.abs(t[:, None] - t[None, :])
    d = cdist(x, x)
    padded = np.pad(d, 1, constant_values=np.inf)
    n = len(t)
    lowest = np.all([d <= padded[1 + a:1 + a + n, 1 + b:1 + b + n] for a in (-1, 0, 1) for b in (-1, 0, 1)], axis=0)
    ok = (apart > neighbours) & (d < TURNED_BACK * apart) & lowest
    if not ok.any():
        return None
    return float(d[ok].min())


def test_segment_distance_is_the_bounded_least_squares_minimum():
    """|p0 + t (p1 - p0) - q0 - u (q1 - q0)| over t, u in [0, 1] is a bounded linear least
    squares problem: scipy's lsq_linear solves it independently (skew, parallel, touching)."""
    rng = np.random.default_rng(7)
    p0, p1, q0, q1 = (rng.normal(size=(200, 3)) for _ in range(4))
    q0[:20], q1[:20] = p0[:20] + [0, 0, 0.3], p1[:20] + [0, 0, 0.3]  # parallel
    q0[20:40] = p0[20:40] + 0.5 * (p1[20:40] - p0[20:40])  # one starts on the other
    d, t, u = segment_distances(p0, p1, q0, q1)
    for k in range(len(d)):
        A = np.column_stack([p1[k] - p0[k], -(q1[k] - q0[k])])
        sol = lsq_linear(A, q0[k] - p0[k], bounds=(0, 1), method="bvls")
        assert d[k] == pytest.approx(np.linalg.norm(A @ sol.x - (q0[k] - p0[k])), abs=1e-9)
        assert np.linalg.norm(p0[k] + t[k] * (p1[k] - p0[k]) - q0[k] - u[k] * (q1[k] - q0[k])) == pytest.approx(d[k], abs=1e-12)
    assert np.allclose(d[20:40], 0, atol=1e-12)


def hairpin(D, leg=1.0, n=400):
    """Two straight legs a distance D apart joined by a half circle of diameter D."""
    R = D / 2
    L = 2 * leg + math.pi * R
    s = np.linspace(0, L, n + 1)
    x, z = np.zeros_like(s), np.zeros_like(s)
    a, b = s < leg, s > leg + math.pi * R
    z[a] = s[a]
    phi = (s[~a & ~b] - leg) / R
    x[~a & ~b], z[~a & ~b] = R * (1 - np.cos(phi)), leg + R * np.sin(phi)
    x[b], z[b] = D, leg - (s[b] - leg - math.pi * R)
    return np.column_stack([x, np.zeros_like(s), z])


def test_a_hairpin_is_as_close_to_itself_as_its_legs():
    """Two parallel legs D apart: the closest approach is D exactly, between the legs; with a
    radius above D/2 the tubes overlap, below it they do not; the bend is no contact."""
    s, r = by_arclength(hairpin(0.1))
    found = self_intersection(s, r)
    # the polygon of the bend cuts inside the circle by its sagitta R (1 - cos(h / 2R))
    sagitta = 0.05 * (1 - np.cos(np.diff(s).max() / (2 * 0.05)))
    assert 0.1 - sagitta <= found.min_distance <= 0.1 + 1e-12
    assert found.s1 < 1.0 and found.s2 > 1.0 + math.pi * 0.05  # one point on each leg
    assert not found.intersects and found.warning is None
    assert self_intersection(s, r, radius=0.051).intersects
    assert not self_intersection(s, r, radius=0.049).intersects
    assert "rodopt does not model contact" in self_intersection(s, r, radius=0.06).warning


def test_straight_and_gently_bent_rods_never_come_back():
    s = np.linspace(0, 1, 201)
    straight = np.column_stack([0 * s, 0 * s, s])
    assert self_intersection(s, straight, radius=0.01).min_distance is None
    arc = np.column_stack([np.sin(3 * s) / 3, 0 * s, (1 - np.cos(3 * s)) / 3])  # turns by 3 rad < pi
    assert self_intersection(*by_arclength(arc)).min_distance is None
    assert dense_search(*by_arclength(arc)) is None


@pytest.mark.parametrize("name", ["helix", "loop", "wiggle", "figure-eight"])
def test_the_closest_approach_agrees_with_a_dense_search(name):
    """A helix (its coils), a loop whose ends overlap, a wiggle that never comes back (no
    approach: its closest pairs lie on the edge of the neighbourhood), a figure eight whose
    centre line crosses itself."""
    t = np.linspace(0, 1, 301)
    r = {
        "helix": np.column_stack([0.1 * np.cos(20 * t), 0.1 * np.sin(20 * t), 0.02 * t]),
        "loop": np.column_stack([np.sin(2.2 * np.pi * t), 0.01 * t, 1 - np.cos(2.2 * np.pi * t)]) / (2 * np.pi),
        "wiggle": np.column_stack([0.05 * np.sin(30 * t), 0.05 * np.cos(17 * t), t]),
        # a planar figure eight: the centre line crosses itself exactly once
        "figure-eight": np.column_stack([np.sin(2 * np.pi * t), 0 * t, np.sin(4 * np.pi * t) / 2]) / 4,
    }[name]
    s, r = by_arclength(r)
    found = self_intersection(s, r, radius=0.005)
    expected = dense_search(s, r, radius=0.005)
    h = np.diff(s).max()
    if name == "wiggle":
        assert expected is None and found.min_distance is None
        return
    assert found.min_distance == pytest.approx(expected, abs=(s[-1] - s[0]) / 2000 + 1e-12)
    assert found.min_distance <= expected + 1e-12  # exact on the polyline, the samples only approach it
    at = lambda x: np.array([np.interp(x, s, r[:, j]) for j in range(3)])  # noqa: E731
    assert np.linalg.norm(at(found.s1) - at(found.s2)) == pytest.approx(found.min_distance, abs=1e-12)  # the pair it names
    if name == "figure-eight":
        assert found.min_distance < 1e-12 and self_intersection(s, r).intersects  # centre lines crossing


def test_result_json_reports_the_closest_approach(tmp_path):
    scene = rodopt.load_scene({**cantilever(2.0, elements=20), "render": {"enabled": False}})
    result = rodopt.solve(scene)
    section = result.to_dict()["summary"]["self_intersection"]
    assert section == {"min_distance": None, "s1": None, "s2": None, "intersects": False, "radius": None,
                       "threshold": pytest.approx(0.05 / 20), "neighbours": pytest.approx(3 / 20), "warning": None,
                       "radius_from": None}


def test_a_section_gives_the_radius_half_its_smallest_dimension():
    from rodopt.summary.contact import contact_radius

    rod = {"length": 0.3, "section": {"shape": "rectangle", "width": 0.02, "thickness": 0.0005},
           "material": {"youngs_modulus": 2.0e11, "shear_modulus": 8.0e10}}
    scene = rodopt.load_scene({**cantilever(elements=10), "rod": rod})
    assert contact_radius(scene.rod) == (0.00025, "rod.section (half its smallest dimension)")
    scene = rodopt.load_scene({**cantilever(elements=10), "rod": {**rod, "radius": 0.004}})
    assert contact_radius(scene.rod) == (0.004, "rod.radius")


ARCH = {
    "name": "twisted-arch",
    "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0], "radius": 0.05},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
             "end": {"position": [0, 0, 0.4], "rotation": {"axis": [0, 0, 1], "angle": 0.0}}},
    "discretisation": {"elements": 20},
    "sweep": {"param": "ends.end.rotation.angle", "to": 7.5, "steps": 9, "response": "end_moment[2]"},
    "render": {"size": [160, 120], "views": ["iso"]},
}


@pytest.fixture(scope="module")
def arch_sweep(tmp_path_factory):
    """The twisted arch swept past its folds with a rod of radius 0.05: on the branch between
    the folds the arch's two halves pass through each other."""
    from ruamel.yaml import YAML

    d = tmp_path_factory.mktemp("arch")
    YAML().dump(ARCH, d / "arch.yaml")
    out = d / "sweep"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["sweep", str(d / "arch.yaml"), "--out", str(out)])
    return out, code, printed.getvalue()


def flags_agree_with_the_geometry(points, radius, samples):
    """(rows flagged, rows that pass through themselves by the dense search); points:
    (row, s, r). Rows within a sample spacing of the threshold are not judged."""
    flagged, through = [], []
    for row, s, r in points:
        independent = dense_search(s, r, radius=radius, samples=samples)
        if independent is not None and abs(independent - 2 * radius) < (s[-1] - s[0]) / samples:
            continue
        if int(row["self_intersects"]):
            flagged.append(row)
        if independent is not None and independent < 2 * radius:
            through.append(row)
    return flagged, through


def test_a_sweep_marks_every_point_where_the_rod_passes_through_itself(arch_sweep):
    out, code, _ = arch_sweep
    assert code == 0
    with open(out / "branch.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {"min_distance", "min_distance_s1", "min_distance_s2", "self_intersects"} <= set(rows[0])
    points = []
    for row in rows:
        with np.load(out / "points" / f"{int(row['index']):04d}.npz") as p:
            points.append((row, p["s"], p["r"]))
    flagged, through = flags_agree_with_the_geometry(points, 0.05, samples=800)
    assert [r["index"] for r in flagged] == [r["index"] for r in through]
    assert len(flagged) >= 10
    assert any(row["stable"] == "1" for row in flagged)  # labelled stable, yet not physical
    summary = json.loads((out / "summary.json").read_text())["self_intersection"]
    assert summary["points"] == sum(int(r["self_intersects"]) for r in rows) and summary["radius"] == 0.05
    assert "rodopt does not model contact" in summary["warning"]
    report = (out / "report.html").read_text()
    assert "passes through itself" in report and 'class="banner good"' in report
    assert "Shapes at the folds and bifurcations" in report


def test_the_sweep_cli_warns_in_its_summary(arch_sweep):
    _, _, printed = arch_sweep
    warning = [ln for ln in printed.splitlines() if "WARNING" in ln]
    assert len(warning) == 1 and "passes through itself" in warning[0] and "rodopt does not model contact" in warning[0]


def test_mirror_image_folds_are_listed_as_such(arch_sweep):
    """The arch's two folds are at a and 4 pi - a: one fold and its mirror image."""
    out, _, printed = arch_sweep
    assert "located: 1 fold with 1 mirror image" in printed
    folds = json.loads((out / "bifurcations.json").read_text())
    assert [b["kind"] for b in folds] == ["fold", "fold"]
    assert "image_of" not in folds[0] and (folds[1]["image_of"], folds[1]["image"]) == (0, "mirror")
    assert folds[0]["parameter"] + folds[1]["parameter"] == pytest.approx(4 * np.pi, abs=1e-6)
    assert "1 fold with 1 mirror image" in (out / "report.md").read_text()


def test_curve_interpolation_is_numpys_interp_bit_for_bit():
    """The centre line between nodes (one search for the three components) against numpy.interp
    per component: arcs inside, on the nodes, beyond both ends, in the (pairs, moves) shape the
    pattern search asks for."""
    from rodopt.geometry.self_intersection import _Curve

    rng = np.random.default_rng(3)
    for n in (2, 5, 1000):
        s = np.r_[0.0, np.cumsum(rng.uniform(0.2, 2.0, n - 1))]
        r = rng.standard_normal((n, 3)).cumsum(0)
        curve = _Curve(s, r)
        for arcs in (rng.uniform(-0.5, s[-1] + 0.5, 2000), s, np.linspace(0, s[-1], 777), rng.uniform(0, s[-1], (40, 9))):
            ref = np.stack([np.interp(arcs, s, r[:, j]) for j in range(3)], axis=-1)
            assert np.array_equal(curve.at(arcs), ref)
