"""Continuation: folds passed, branches followed against closed forms, warm starts, branch
switching, and the sweep directory (outputs, a lost branch, resuming)."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from analytic import bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned, euler_load, greenhill_weight
from conftest import cantilever, clamped_clamped

import rodopt
from rodopt.continuation.sweep import sweep
from rodopt.scene import build_scene


def twisted_arch(D=0.4, elements=40, to=9.0, **sweep_options):
    """A rod clamped at both ends a distance D apart, the far clamp turned about the chord."""
    return {
        "name": "twisted-arch",
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, D], "rotation": {"axis": [0, 0, 1], "angle": 0.0}}},
        "discretisation": {"elements": elements},
        "sweep": {"param": "ends.end.rotation.angle", "to": to, "steps": 9, **sweep_options},
    }


def test_arclength_passes_both_folds_of_the_twisted_arch_and_continues_beyond():
    """Turning one clamp of a buckled arch: the branch turns back at a fold (the arch snaps
    under rotation control), runs back unstable (Morse index 1), turns again at a second fold
    and goes on stable past the first. The folds are where the parameter is extremal along
    the branch; the literal angle a + 4 pi gives the same clamp and a mirror image turns a
    into -a, so the two folds are at a and 4 pi - a exactly; their place converges as h^2."""
    found = {}
    for N in (20, 40, 80):
        r = sweep(build_scene(twisted_arch(elements=N, to=7.5)))
        assert r.completed, r.message
        assert r.rows[-1]["parameter"] == pytest.approx(7.5) and r.rows[-1]["stable"]
        assert [b["kind"] for b in r.bifurcations] == ["fold", "fold"]
        first, second = r.bifurcations
        assert first["parameter"] + second["parameter"] == pytest.approx(4 * np.pi, abs=1e-7)
        found[N] = (r, first, second)
    r, first, second = found[40]
    assert (first["negative_eigenvalues_before"], first["negative_eigenvalues_after"]) == (0, 1)
    assert (second["negative_eigenvalues_before"], second["negative_eigenvalues_after"]) == (1, 0)
    v = np.array([row["parameter"] for row in r.rows])
    assert first["parameter"] >= v[: second["after_point"]].max() - 1e-12  # the turning points
    assert second["parameter"] <= v[first["after_point"]:].min() + 1e-12
    assert abs(first["tangent_parameter"]) < 1e-3 and abs(second["tangent_parameter"]) < 1e-3  # dv/ds = 0
    between = [row for row in r.rows if first["after_point"] < row["index"] <= second["after_point"]]
    assert between and all(row["negative_eigenvalues"] == 1 for row in between)
    assert abs(first["eigenvalue_nearest_zero"]) < 1e-3 and abs(second["eigenvalue_nearest_zero"]) < 1e-3
    a = [found[N][1]["parameter"] for N in (20, 40, 80)]
    assert np.log2((a[1] - a[0]) / (a[2] - a[1])) == pytest.approx(2, abs=0.1)
    # adaptive steps: short where the branch turns in the metric (at each fold), long again where
    # it runs straight (rows[i]["step"] is the step that reached point i)
    steps = np.array([row["step"] for row in r.rows])
    for fold in (first, second):
        assert steps[fold["after_point"]: fold["after_point"] + 4].min() < 0.25 * steps.max()
    assert steps[-1] > 5 * steps[1:].min() and steps.max() > steps[1]


def test_end_shortening_followed_through_the_ends_touching_matches_the_elastica():
    """Force against end shortening of a clamped-clamped rod, down to D = 0 and past it (the
    ends cross, as nothing models contact): the planar first mode, 16 K(m)^2, all along."""
    N = 80
    scene = build_scene(clamped_clamped(0.9, elements=N))
    r = sweep(scene, param="ends.end.position[2]", to=-0.4, steps=10, method="arclength", detect_bifurcations=False)
    assert r.completed, r.message
    D = np.array([row["parameter"] for row in r.rows])
    assert D.min() == pytest.approx(-0.4) and np.any((D < 0) & (D > -0.4)) and np.all(np.diff(D) < 0)
    for row in r.rows:
        exact = elastica_clamped_clamped(row["parameter"])["P"]
        assert -row["force_z"] == pytest.approx(exact, rel=exact / N**2)  # (lambda h)^2
    its = [row["iterations"] for row in r.rows[1:]]
    assert np.mean(its) <= 3.5


def test_warm_started_natural_steps_take_few_ipopt_iterations():
    """Cantilever under a growing tip load: each step starts from the secant predictor."""
    scene = build_scene(cantilever(0.5, elements=100))
    r = sweep(scene, param="ends.end.force[0]", to=2.5, steps=8, method="natural")
    assert r.completed and len(r.rows) == 9
    ipopt = [row["iterations"] for row in r.rows[1:]]
    assert np.mean(ipopt) <= 4 and max(ipopt) <= 6
    for alpha in (1.0, 2.0):
        row = next(row for row in r.rows if row["parameter"] == pytest.approx(alpha))
        assert row["end_position_x"] == pytest.approx(bisshopp_drucker(alpha)["delta_over_L"], abs=5e-6)
        assert row["stable"]
    same = sweep(scene, param="ends.end.force[0]", to=2.5, steps=8, method="arclength")
    assert same.rows[-1]["end_position_x"] == pytest.approx(r.rows[-1]["end_position_x"], abs=1e-8)
    assert np.mean([row["iterations"] for row in same.rows[1:]]) <= 3


def test_branch_switching_at_the_euler_load_follows_the_pinned_elastica():
    """A straight pinned rod under a growing dead load: at pi^2 K/L^2 the sweep leaves the
    (now unstable) straight branch along the buckling mode and follows the elastica, whose
    load is 4 K(m)^2 at the end distance D it reaches; the buckled branch is stable."""
    scene = build_scene({"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                         "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0, 0, None], "force": [0, 0, 0]}},
                         "discretisation": {"elements": 80}})
    r = sweep(scene, param="ends.end.force[2]", to=-13.0, steps=6, method="arclength", switch_branch=True)
    assert r.completed, r.message
    b = r.bifurcations[0]
    assert b["switched"] and b["parameter"] == pytest.approx(-euler_load("pinned-pinned"), rel=2e-3)
    buckled = [row for row in r.rows if row["branch"] == b["new_branch"]]
    assert len(buckled) >= 3
    for row in buckled:
        D = row["end_position_z"]
        assert D < 0.99 and row["stable"] and row["zero_modes"] == 2  # spin, rotation about the chord
        assert -row["parameter"] == pytest.approx(elastica_pinned_pinned(D)["P"], rel=2 * 9.87 * 13 / 80**2)


def test_settings_are_checked_before_any_solve():
    scene = build_scene(clamped_clamped(0.9, elements=20))
    with pytest.raises(rodopt.SceneError, match="sweep.param"):
        sweep(scene, param="ends.end.rotation.nonsense", to=1.0)
    with pytest.raises(rodopt.SceneError, match="sweep.to"):
        sweep(scene, param="ends.end.position[2]", to=0.9)
    with pytest.raises(rodopt.SceneError, match="sweep.param"):
        sweep(scene, to=0.5)
    with pytest.raises(rodopt.SceneError, match="sweep.method"):
        build_scene(clamped_clamped(0.9, sweep={"method": "quick"}))


def _cli(args, root, **kw):
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "rodopt", *args], cwd=root, env=env, capture_output=True, text=True, **kw)


def test_cli_sweep_writes_its_directory_loses_the_branch_at_a_fold_and_resumes_past_it(tmp_path, root):
    path = tmp_path / "arch.yaml"
    path.write_text(json.dumps(twisted_arch(elements=20, to=7.5)))  # JSON is YAML
    out = tmp_path / "sweep"
    lost = _cli(["sweep", str(path), "--method", "natural", "--min-step", "0.01", "--out", str(out), "--no-render"], root)
    assert lost.returncode == 3, lost.stderr
    assert "LOST THE BRANCH" in lost.stdout and "fold" in lost.stdout and "--resume" in lost.stdout
    rows = list(csv.DictReader(open(out / "branch.csv")))
    assert len(rows) >= 5 and all(float(r["parameter"]) < 7.2 for r in rows)
    assert {"parameter", "energy", "stable", "negative_eigenvalues", "force_x", "end_moment_z"} <= set(rows[0])
    assert sorted(p.name for p in (out / "points").iterdir()) == [f"{int(r['index']):04d}.npz" for r in rows]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "lost" and "Ipopt" in summary["message"]
    assert (out / "diagram.png").stat().st_size > 10_000

    again = _cli(["sweep", "--resume", str(out), "--method", "arclength", "--max-step", "0.4", "--no-render"], root)
    assert again.returncode == 0, again.stderr
    resumed = list(csv.DictReader(open(out / "branch.csv")))
    index = [int(r["index"]) for r in resumed]
    assert resumed[: len(rows)] == rows and index == list(range(len(resumed)))
    # --max-step given on --resume holds from the first step: tried at 0.4 (halved where the corrector
    # fails next to the fold), not at the last saved step; none longer
    new_steps = [float(r["step"]) for r in resumed[len(rows):]]
    halvings = np.log2(0.4 / new_steps[0])
    assert halvings == pytest.approx(round(halvings), abs=1e-9) and max(new_steps) <= 0.4 + 1e-12
    assert float(rows[-1]["step"]) != pytest.approx(new_steps[0])
    assert json.loads((out / "sweep.json").read_text())["settings"]["max_step"] == 0.4
    assert float(resumed[-1]["parameter"]) == pytest.approx(7.5)
    kinds = [b["kind"] for b in json.loads((out / "bifurcations.json").read_text())]
    assert kinds == ["fold", "fold"]
    report = (out / "report.md").read_text()
    assert "completed" in report and report.count("| fold |") == 2 and "Bifurcation diagram" in report
    with np.load(out / "points" / f"{index[-1]:04d}.npz") as saved:
        assert saved["q"].shape == (21, 4) and float(saved["parameter"]) == pytest.approx(7.5)
        assert json.loads(str(saved["stability"]))["stable"] is True

    refused = _cli(["sweep", str(path), "--out", str(out)], root)
    assert refused.returncode == 2 and "--overwrite" in refused.stderr and refused.stderr.count("\n") == 1
    no_param = _cli(["sweep", str(tmp_path / "arch.yaml"), "--param", "rod.nothing[0]", "--out", str(tmp_path / "x")], root)
    assert no_param.returncode == 2 and "sweep.param" in no_param.stderr


def test_cli_sweep_animates_the_branch_or_says_why_not(tmp_path, root):
    path = tmp_path / "arch.yaml"
    path.write_text(json.dumps({**twisted_arch(elements=12, to=2.0), "sweep": {"param": "ends.end.rotation.angle",
                                                                              "to": 2.0, "steps": 3}}))
    out = tmp_path / "sweep"
    run = _cli(["sweep", str(path), "--out", str(out), "--quiet"], root)
    assert run.returncode == 0, run.stderr
    animation = json.loads((out / "summary.json").read_text())["animation"]
    if "file" in animation:
        assert (out / animation["file"]).stat().st_size > 1000 and animation["frames"] >= 2
    else:
        assert animation["note"].startswith("no animation:")


def test_planar_clamped_arch_loses_stability_out_of_plane_the_same_in_both_methods():
    """Pushing the ends of a clamped isotropic rod together (K3 = K1): the planar first mode
    becomes unstable to an out-of-plane perturbation at an end distance the continuation
    locates; natural and pseudo-arclength steps find the same point of the same discrete
    branch, the place converges as h^2, and the conjugate-point test of the shooting
    solution (an independent formulation) confirms the Morse index on both sides."""
    found = []
    for N in (20, 40, 80):
        natural = sweep(build_scene(clamped_clamped(0.9, elements=N)), param="ends.end.position[2]", to=0.2,
                        steps=7, method="natural")
        assert natural.completed and len(natural.bifurcations) == 1, natural.message
        found.append(natural.bifurcations[0]["parameter"])
    b = natural.bifurcations[0]
    assert (b["kind"], b["negative_eigenvalues_before"], b["negative_eigenvalues_after"]) == ("bifurcation", 0, 1)
    arc = sweep(build_scene(clamped_clamped(0.9, elements=80)), param="ends.end.position[2]", to=0.2, steps=7)
    assert arc.bifurcations[0]["parameter"] == pytest.approx(found[-1], abs=1e-6)
    assert np.log2((found[1] - found[0]) / (found[2] - found[1])) == pytest.approx(2, abs=0.15)
    for D, index in ((found[-1] + 0.02, 0), (found[-1] - 0.03, 1)):
        st = rodopt.solve(build_scene(clamped_clamped(D, elements=80, render={"enabled": False},
                                                      solver={"second_opinion": "always"}))).variational.stability
        assert st.negative_eigenvalues == index and st.conjugate["count"] == index and st.conjugate["agrees"]


SWEEPS = Path(__file__).resolve().parents[1] / "configs" / "sweeps"


@pytest.mark.parametrize("name", sorted(p.stem for p in SWEEPS.glob("*.yaml")))
def test_shipped_sweeps_run_and_pin_their_numbers(name):
    scene = rodopt.load_scene(SWEEPS / f"{name}.yaml")
    r = sweep(scene)
    assert r.completed, r.message
    b = r.bifurcations
    N = scene.discretisation.elements
    if name == "euler-cantilever":
        exact = euler_load("clamped-free")
        assert len(b) == 1 and -b[0]["parameter"] == pytest.approx(exact, rel=exact / N**2)
        assert b[0]["multiplicity"] == 2
    elif name == "twisted-arch":
        assert [x["kind"] for x in b] == ["fold", "fold"]
        assert b[0]["parameter"] == pytest.approx(7.2199, abs=1e-4)  # 7.2446 as h -> 0 (h^2 above)
        assert b[0]["parameter"] + b[1]["parameter"] == pytest.approx(4 * np.pi, abs=1e-7)
    elif name == "clamped-arch-shortening":
        assert [(x["negative_eigenvalues_before"], x["negative_eigenvalues_after"]) for x in b] == [(0, 1), (1, 2)]
        # on 80 elements; it converges as h^2 (the planar-arch test above), Richardson on
        # 20/40/80/160 elements gives 0.333334: no closed form is known to us
        assert b[0]["parameter"] == pytest.approx(0.332804, abs=1e-5)
        assert abs(b[1]["parameter"]) < 1e-5
        for row in r.rows:
            exact = elastica_clamped_clamped(row["parameter"])["P"]
            assert -row["force_z"] == pytest.approx(exact, rel=exact / N**2)
    elif name == "greenhill-column":
        exact = greenhill_weight()
        assert len(b) == 1 and b[0]["multiplicity"] == 2 and b[0]["switched"]
        assert b[0]["parameter"] == pytest.approx(exact, rel=1 / N**2)  # 2.6e-4 above it on 40 elements
        straight = [row for row in r.rows if row["branch"] == 0]
        buckled = [row for row in r.rows if row["branch"] == b[0]["new_branch"]]
        assert all(row["stable"] and row["end_position_z"] == pytest.approx(1.0) for row in straight)
        assert len(buckled) >= 2 and all(row["stable"] and row["zero_modes"] == 1 for row in buckled)  # counter-spin
        assert buckled[-1]["end_position_z"] < buckled[0]["end_position_z"] < 0.99
    else:
        raise AssertionError(f"configs/sweeps/{name}.yaml has no pinned number here")
