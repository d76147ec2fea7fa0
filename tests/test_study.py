"""rodopt study: routes, declared orders checked by fitted slopes, files and recommendation."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, cantilever

from rodopt.scene import build_scene
from rodopt.study import RICHARDSON, ROMBERG, extrapolate, fitted_order, pareto_front, run_study
from rodopt.report.study_output import write_study
from rodopt.variational.elements import ORDER


def test_extrapolation_removes_the_even_powers_it_claims():
    hs = np.array([0.4, 0.2, 0.1])
    A = lambda h: 1.5 + 0.7 * h**2 - 2.0 * h**4 + 3.0 * h**6  # noqa: E731
    two = extrapolate(hs[:2], A(hs[:2]))
    three = extrapolate(hs, A(hs))
    # two meshes leave the h^4 term (order 4), three leave h^6 (order 6): exact residuals
    x0, x1, x2 = hs**2
    assert two - 1.5 == pytest.approx(2.0 * x0 * x1 - 3.0 * x0 * x1 * (x0 + x1), rel=1e-12)
    assert three - 1.5 == pytest.approx(3.0 * x0 * x1 * x2, rel=1e-10)
    assert RICHARDSON.order == 4 and ROMBERG.order == 6


def test_pareto_front():
    t = [1.0, 2.0, 3.0, 0.5, 2.5]
    e = [1e-3, 1e-6, 1e-5, 1e-2, 1e-9]
    assert pareto_front(t, e).tolist() == [3, 0, 1, 4]


@pytest.fixture(scope="module")
def cantilever_study():
    m = cantilever(3.0)
    m["reference"] = {"kind": "bisshopp-drucker", "alpha": 3}
    return run_study(build_scene(m), elements=(12, 24, 48, 96), repeats=1)


def test_every_route_has_its_declared_order(cantilever_study):
    s = cantilever_study
    assert s.reference_source == "closed form" and s.measure == "position"
    for measure in ("position", "moment", "frame", "energy"):
        o = s.orders[measure]
        # N = 12 is at the edge of the asymptotic range: the higher the order, the more it shows
        assert o["variational"]["fitted"] == pytest.approx(ORDER, abs=0.05), measure
        assert o["richardson"]["fitted"] == pytest.approx(RICHARDSON.order, abs=0.1), measure
        assert o["romberg"]["fitted"] == pytest.approx(ROMBERG.order, abs=0.2), measure
    # the fitted order is the study's own slope, not a copy of the declared one
    pts = s.route_points("variational")
    assert s.orders["position"]["variational"]["fitted"] == pytest.approx(
        fitted_order([p.elements[0] for p in pts], [p.errors["position"] for p in pts]), abs=0.02)


def test_recommendation_picks_the_fastest_route_meeting_the_target(cantilever_study):
    s = cantilever_study
    for r in s.recommendations:
        ok = [p for p in s.points if p.route != "variational-repeat" and p.errors.get("position", 1) <= r["target"]]
        if not ok:
            assert r["route"] is None and "no route" in r["text"]
            continue
        best = min(ok, key=lambda p: p.seconds)
        assert r["route"] == best.route and r["seconds"] == best.seconds
        assert r["error"] <= r["target"] and f"for error {r['target']:.0e}" in r["text"]
    # 1e-9 is out of reach of plain order 2 on N <= 96 but not of the extrapolations
    assert s.recommendations[-1]["route"] in ("richardson", "romberg", "hamiltonian")


def test_study_files(cantilever_study, tmp_path):
    names = write_study(tmp_path, cantilever_study)
    for n in names:
        assert (tmp_path / n).stat().st_size > 0, n
    data = json.loads((tmp_path / "study.json").read_text())
    assert data["reference"]["source"] == "closed form"
    assert {p["route"] for p in data["points"]} >= {"variational", "variational-repeat", "richardson", "romberg"}
    assert len(data["recommendations"]) == 3 and data["pareto"]
    # the extrapolated values themselves, and their errors against the closed form
    rich = next(p for p in data["points"] if p["route"] == "richardson")
    exact = cantilever_study.reference.position
    assert np.linalg.norm(np.array(rich["values"]["position"]) - exact) == pytest.approx(rich["errors"]["position"], rel=1e-9)
    csv = (tmp_path / "study.csv").read_text().splitlines()
    assert csv[0].startswith("route,elements,order,seconds") and len(csv) == 1 + len(data["points"])
    md = (tmp_path / "study.md").read_text()
    assert "for error 1e-06 in position" in md and "speed_error.png" in md
    assert (tmp_path / "speed_error.png").read_bytes()[:4] == b"\x89PNG"
    assert "data:image/png;base64" in (tmp_path / "report_section.html").read_text()


def test_without_a_closed_form_the_reference_is_said_to_be_computed():
    scene = build_scene({
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 0.7]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, 0.7], "rotation": {"axis": [0, 0, 1], "angle": 1.0}}},
    })
    s = run_study(scene, elements=(40, 80, 160, 320), repeats=1, hamiltonian=False)
    assert s.reference_source == "extrapolation (estimate)" and "estimate" in s.reference.description
    assert s.measure == "force" and set(s.reference.measures) == {"force", "moment", "energy"}
    assert s.orders["force"]["variational"]["fitted"] == pytest.approx(ORDER, abs=0.15)
    # the reference's own meshes are not scored against themselves
    assert not any(p.route == "romberg" and p.elements == (80, 160, 320) for p in s.points)


def test_cli_study(tmp_path):
    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1, stiffness: [1, 1, 1]}\nends:\n  start: {position: [0,0,0], rotation: identity}\n"
                     "  end: {force: [2.0, 0, 0]}\nreference: {kind: bisshopp-drucker}\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "rodopt", "study", str(scene), "--elements", "10,20,40", "--out", str(out),
                          "--repeats", "1", "--report", "--target", "1e-5"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "for error 1e-05 in position" in run.stdout and "observed order" in run.stdout
    assert "[" in run.stderr  # the progress bar
    assert (out / "study.csv").exists()
    assert "Speed against error" in (out / "report.html").read_text() and (out / "report.md").exists()
    bad = subprocess.run([sys.executable, "-m", "rodopt", "study", str(scene), "--elements", "10,x"], cwd=ROOT, env=env,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--elements" in bad.stderr and "Traceback" not in bad.stderr
    quiet = subprocess.run([sys.executable, "-m", "rodopt", "study", str(scene), "--elements", "10,20", "--quiet",
                            "--out", str(tmp_path / "q"), "--measure", "force"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert quiet.returncode == 2 and "--measure" in quiet.stderr  # the dead load fixes the force: not a measure


def test_hamiltonian_refinement_is_a_route_with_its_time_and_error():
    import rodopt.hamiltonian  # noqa: F401  (part of rodopt: an import error fails, never skips)
    m = cantilever(2.0)
    m["reference"] = {"kind": "bisshopp-drucker"}
    s = run_study(build_scene(m), elements=(10, 20, 40), repeats=1)
    h = s.hamiltonian
    assert h["available"] and h["converged"], h
    (point,) = s.route_points("hamiltonian")
    assert point.elements == (h["from_elements"],)
    assert point.seconds >= point.detail["hamiltonian_seconds"] > 0
    # shooting is exact up to its integrator: far below the mesh error it started from
    start = next(p for p in s.route_points("variational") if p.elements == point.elements)
    assert point.errors["position"] < 1e-3 * start.errors["position"]
    assert point.errors["position"] < 1e-8


def test_run_with_study_puts_the_section_in_the_run_report(tmp_path):
    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1, stiffness: [1, 1, 1]}\nends:\n  start: {position: [0,0,0], rotation: identity}\n"
                     "  end: {force: [1.0, 0, 0]}\ndiscretisation: {elements: 20}\nreference: {kind: bisshopp-drucker}\n"
                     "hamiltonian: {enabled: false}\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = tmp_path / "run"
    run = subprocess.run([sys.executable, "-m", "rodopt", "run", str(scene), "--out", str(out), "--no-render", "--quiet",
                          "--study", "10,20,40"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    data = json.loads((out / "study" / "study.json").read_text())
    assert data["elements"] == [10, 20, 40] and data["reference"]["kind"] == "bisshopp-drucker"
    report = (out / "report.html").read_text()
    assert "Speed against error" in report and "for error 1e-06 in position" in report


def test_without_a_closed_form_the_tightest_hamiltonian_solution_is_the_reference():
    """An isotropic rod clamped along its chord at both ends has a family of equilibria
    turned about the chord: errors are measured in each solution's own basis about it, so
    the Hamiltonian refinement of a coarse mesh agrees with the reference to its tolerance."""
    import rodopt.hamiltonian  # noqa: F401  (part of rodopt: an import error fails, never skips)
    scene = build_scene({
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 0.7]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, 0.7], "rotation": {"axis": [0, 0, 1], "angle": 1.0}}},
    })
    s = run_study(scene, elements=(40, 80, 160, 320), repeats=1)
    assert s.reference_source == "hamiltonian" and s.reference.plane_from_solution
    (h,) = s.route_points("hamiltonian")
    assert max(h.errors.values()) < 1e-9
    for name in ("force", "moment", "energy"):
        assert s.orders[name]["variational"]["fitted"] == pytest.approx(ORDER, abs=0.15), name
        assert s.orders[name]["richardson"]["fitted"] == pytest.approx(RICHARDSON.order, abs=0.3), name
