"""Mutation tests of the cross-check: wrong solutions fed to the checker (rodopt.checks.crosscheck
.assess) never come out ``agree``. The base case is a buckled clamped-clamped elastica on 400
elements (lambda h = 0.03: every threshold below 0.5 % of its measure's size), whose two
solutions agree; each test spoils one of them in one way."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import clamped_clamped

import rodopt
from rodopt.checks import comparison
from rodopt.checks.crosscheck import assess
from rodopt.hamiltonian import solve_hamiltonian
from rodopt.variational.solve import solve_variational

HARD = Path(__file__).resolve().parents[1] / "configs" / "hard"


@pytest.fixture(scope="module")
def base():
    scene = rodopt.load_scene(clamped_clamped(0.7, elements=400))
    v = solve_variational(scene)
    assert v.converged
    h = solve_hamiltonian(scene, v.equilibrium)
    assert h.converged, h.message
    return scene, v.equilibrium, h.equilibrium


def verdict(scene, v, h) -> dict:
    return assess(scene, v, h)["agreement"]


def test_the_unspoilt_pair_agrees_with_thresholds_that_can_bite(base):
    scene, v, h = base
    a = verdict(scene, v, h)
    assert a["verdict"] == "agree", a
    # every relative threshold is below 1 %, so a 1 % error in any measure shows
    assert a["estimate"]["relative"] < 0.005
    assert a["estimate"]["lambda_h"] < 0.05


def test_moment_sign_flipped(base):
    scene, v, h = base
    a = verdict(scene, dataclasses.replace(v, m=-v.m), h)
    assert a["verdict"] == "disagree" and {"start_moment", "end_moment"} <= set(a["exceeded"]), a["exceeded"]


def test_force_off_by_one_percent(base):
    scene, v, h = base
    a = verdict(scene, dataclasses.replace(v, force=1.01 * v.force), h)
    assert a["verdict"] == "disagree" and "force" in a["exceeded"]
    assert "variational balance" in a["exceeded"]  # the moments no longer balance that force


def test_phase_slipped_element(base):
    """From node 150 on, every q negated: the same frames, but element 149 turns by a whole
    turn (q_149.q_150 = -1), which the discrete energy does not see."""
    scene, v, h = base
    q = v.q.copy()
    q[150:] *= -1
    a = verdict(scene, dataclasses.replace(v, q=q), h)
    assert a["verdict"] == "under-resolved" and "phase slip at element 149" in a["reason"]


def test_aliased_mesh():
    """Issue 10 case 1: three literal turns on 5 elements, 216 deg per element; the discrete
    m3 aliases to -2.94 against the exact 18.85. The thresholds 5 (lambda h)^2 used to be 71."""
    scene = rodopt.load_scene({"rod": {"length": 1.0, "stiffness": [1, 1, 1]}, "discretisation": {"elements": 5},
                               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                        "end": {"force": [0, 0, 1.0], "rotation": {"axis": [0, 0, 1], "angle": 6 * math.pi}}}})
    v = solve_variational(scene)
    h = solve_hamiltonian(scene, v.equilibrium)
    # Ipopt converged to this stationary point of the discrete energy; the solve's resolution
    # guard refuses it (Phase_Slip), and the checker fed it must refuse it on its own too
    assert v.solver_status == "Solve_Succeeded" and v.status == "Phase_Slip" and h.converged
    assert h.equilibrium.m[0, 2] == pytest.approx(6 * math.pi, rel=1e-9)  # m3 = K3 theta / L
    assert abs(v.equilibrium.m[0, 2] - 6 * math.pi) > 3 * math.pi  # aliased: -2.94 when the issue was filed
    c = assess(scene, v.equilibrium, h.equilibrium)
    a = c["agreement"]
    assert a["verdict"] == "under-resolved", a
    assert "refine to discretisation.elements >=" in a["reason"]
    # the estimate 5 (lambda h)^2 = 71 of each measure's size bounds nothing: the moments differ by
    # more than the exact moment itself, and that must not pass for agreement
    assert a["estimate"]["capped"] and c["start_moment_difference"] > 6 * math.pi


def test_lost_two_pi_at_the_end():
    """The variational solution of the clamp at a + 2 pi against the Hamiltonian one at a: the
    same clamp frame, q(L) and -q(L) literally."""
    a_scene = rodopt.load_scene(HARD / "04-same-frame-a.yaml").with_elements(100)
    b_scene = rodopt.load_scene(HARD / "04-same-frame-a-plus-2pi.yaml").with_elements(100)
    vb = solve_variational(b_scene)
    ha = solve_hamiltonian(a_scene, solve_variational(a_scene).equilibrium, samples=vb.equilibrium.s)
    assert vb.converged and ha.converged
    c = assess(b_scene, vb.equilibrium, ha.equilibrium)
    assert c["agreement"]["verdict"] == "disagree" and "quaternion" in c["agreement"]["exceeded"]
    assert c["end_quaternion_difference"] == pytest.approx(2.0, abs=1e-6)


def test_shifted_position(base):
    scene, v, h = base
    a = verdict(scene, dataclasses.replace(v, r=v.r + np.array([0.01, 0.0, 0.0])), h)
    assert a["verdict"] == "disagree" and "position" in a["exceeded"]


def test_wrong_energy(base):
    scene, v, h = base
    a = verdict(scene, dataclasses.replace(v, energy=1.01 * v.energy), h)
    assert a["verdict"] == "disagree" and a["exceeded"] == ["energy"]


def test_hamiltonian_trajectory_from_the_wrong_branch(base):
    """Shooting started from the S-shaped second mode converges to that equilibrium, a true
    solution of (7.159) but not the one the variational solve found."""
    scene, v, _ = base
    from rodopt.variational.kkt import solve_by_newton

    second = solve_by_newton(scene.replace("initial_guess.mode", 2).with_elements(100))
    assert second.converged
    h2 = solve_hamiltonian(scene, second.equilibrium, samples=v.s)
    assert h2.converged, h2.message
    a = verdict(scene, v, h2.equilibrium)
    assert a["verdict"] == "disagree" and {"position", "start_moment", "energy"} <= set(a["exceeded"])
    assert not any(name.startswith("hamiltonian") for name in a["exceeded"])  # it is a solution, of another branch


def test_hamiltonian_samples_that_are_not_a_trajectory(base):
    """The Hamiltonian moments flipped at its samples: balance and integrals, measured on the
    samples, fail; the comparison fails besides."""
    scene, v, h = base
    a = verdict(scene, v, dataclasses.replace(h, m=-h.m))
    assert a["verdict"] == "disagree"
    assert {"hamiltonian fixed-frame balance", "hamiltonian moment integral"} <= set(a["exceeded"])


def test_an_unconverged_variational_solve_fails():
    scene = rodopt.load_scene(clamped_clamped(0.7, elements=100, solver={"max_iter": 1}))
    r = rodopt.solve(scene)
    assert r.status == "failed" and r.answer is None
    assert r.to_dict()["comparison"]["agreement"]["verdict"] == "not run"


def test_thresholds_are_capped_where_lambda_h_is_large(base):
    """The same pair judged as if the mesh were 20 times coarser (lambda h = 0.6): the estimate
    5 (lambda h)^2 exceeds half of every measure, so nothing is confirmed."""
    scene, v, h = base
    est = comparison.estimate(scene, v, h)
    coarse = dataclasses.replace(est, lambda_h=20 * est.lambda_h)
    assert coarse.capped and not est.capped
    assert comparison.verdict({}, coarse)["verdict"] == "under-resolved"
