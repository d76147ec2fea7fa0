"""The resolution guard in the solve: phase slips and aliased meshes are never solutions.

Case 1 of issue 10: a straight rod under unit tension, clamped at both ends, the end turned
three literal turns, on 5 elements (216 deg per element): Ipopt "converged" to m3 = -2.94
against the exact 2 pi 3 K3/L = 18.85. Case 2: a warm start of the a + 2 pi clamp from the
solution for a (or a guess file ending on the other sheet) converged with one element
absorbing a whole turn (q_k.q_k+1 = -1), with less energy than either true equilibrium.
"""

import contextlib
import io
import logging
import math
from pathlib import Path

import numpy as np
import pytest

import rodopt
from rodopt.cli import main
from rodopt.scene import build_scene
from rodopt.scene.loader import load_scene
from rodopt.variational.refine import halved
from rodopt.variational.resolution import MAX_ROTATION
from rodopt.variational.solve import solve_variational

ROOT = Path(__file__).resolve().parents[1]
TURNS = 3


def twisted_in_tension(elements=5, **discretisation):
    return {"name": "case-1", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"position": [0, 0, None], "force": [0, 0, 1.0],
                             "rotation": {"axis": [0, 0, 1], "angle": 2 * math.pi * TURNS}}},
            "discretisation": {"elements": elements, **discretisation}, "hamiltonian": {"enabled": False}}


def discrete_twisting_moment(N, K3=1.0, L=1.0):
    """The exact solution of the discrete problem: a uniform twist theta = 2 pi TURNS/N per
    element, q_k = exp(k theta/2 e3); the node moment of the discrete Legendre transform is
    m3 = K3 (2/h) sin(theta/2) cos(theta/2) = K3 sin(theta)/h (derived by hand)."""
    theta = 2 * math.pi * TURNS / N
    return K3 * math.sin(theta) * N / L


def test_case_1_on_five_elements_is_a_phase_slip_not_a_solution():
    r = solve_variational(build_scene(twisted_in_tension(5)))
    assert r.solver_status == "Solve_Succeeded"  # what Ipopt says ...
    assert r.status == "Phase_Slip" and not r.converged  # ... is not the answer
    assert r.resolution.phase_slip and r.resolution.max_rotation == pytest.approx(2 * math.pi * TURNS / 5)
    assert "element 2" in r.message and "at least 20 elements are needed" in r.message


def test_case_1_is_refined_until_resolved_and_meets_the_exact_twisting_moment():
    result = rodopt.solve(build_scene(twisted_in_tension(5)))
    v = result.variational
    # the guard stops at 20 elements (54 deg each, none aliased); there lambda h = 0.81 and the
    # error estimate 5 (lambda h)^2 = 3.3 of each size bounds nothing, so rodopt.answer refines
    # on to the 80 elements it needs (rodopt.answer._refined_until_estimated)
    assert v.converged and v.elements == 80 and result.scene.discretisation.elements == 80
    assert v.resolution.resolved and v.resolution.max_rotation <= MAX_ROTATION
    assert [n.split(":")[0] for n in v.notes[:3]] == [
        "refined from 5 to 10 elements (from the scene's start)",
        "refined from 10 to 20 elements (from the solution, every element halved)",
        "refined from 20 to 80 elements (the error estimate bounded nothing)"]
    assert v.warnings[:3] == v.notes[:3] and v.guess["refined_from"] == 5
    # the discrete problem's own closed form, to rounding: the refined answer is the right one
    m3 = v.equilibrium.m[:, 2]
    assert np.allclose(m3, discrete_twisting_moment(80), rtol=1e-9)
    guarded = solve_variational(build_scene(twisted_in_tension(20)))  # where the guard alone stops
    assert guarded.converged and np.allclose(guarded.equilibrium.m[:, 2], discrete_twisting_moment(20), rtol=1e-9)
    # and it tends to the exact m3 = 2 pi 3 K3/L with the declared order 2 (1 - sin x/x)
    exact = 2 * math.pi * TURNS
    Ns = [20, 40, 80]
    errors = [abs(solve_variational(build_scene(twisted_in_tension(N))).equilibrium.m[0, 2] - exact) for N in Ns]
    assert -np.polyfit(np.log(Ns), np.log(errors), 1)[0] == pytest.approx(2, abs=0.05)
    richardson = (4 * discrete_twisting_moment(40) - discrete_twisting_moment(20)) / 3
    assert abs(richardson - exact) / exact < 2e-3


def test_refinement_off_or_capped_fails_with_exit_3_naming_the_element_and_the_elements_needed(tmp_path):
    from ruamel.yaml import YAML

    for extra, expect in (({"refine": False}, "not refined (discretisation.refine: false)"),
                          ({"max_elements": 10}, "max_elements = 10")):
        path = tmp_path / "case1.yaml"
        with open(path, "w") as f:
            YAML().dump(twisted_in_tension(5, **extra), f)
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
            code = main(["run", "--no-render", str(path), "--out", str(tmp_path / f"out-{len(expect)}")])
        first = out.getvalue().splitlines()[0]
        assert code == 3, out.getvalue()
        assert first.startswith("case-1: NOT CONVERGED: ")
        assert "at element" in first and "at least 20 elements are needed" in first and expect in first


def hard(name):
    return load_scene(ROOT / "configs" / "hard" / name)


def test_case_2_warm_start_of_a_plus_2_pi_from_the_solution_for_a(caplog):
    a = solve_variational(hard("04-same-frame-a.yaml"))
    b_scene = hard("04-same-frame-a-plus-2pi.yaml")
    direct = solve_variational(b_scene)
    assert a.converged and direct.converged and abs(direct.equilibrium.energy - a.equilibrium.energy) > 1
    with caplog.at_level(logging.WARNING, logger="rodopt.variational"):
        warm = solve_variational(b_scene, guess=a.equilibrium.q)
    assert warm.converged and warm.resolution.resolved and warm.resolution.min_neighbour_dot > 0.9
    # the a + 2 pi equilibrium, not a slipped copy of the one for a
    assert warm.equilibrium.energy == pytest.approx(direct.equilibrium.energy, rel=1e-8)
    assert np.allclose(warm.equilibrium.force, direct.equilibrium.force, atol=1e-5)
    assert np.allclose(warm.equilibrium.q[-1], b_scene.ends.end.rotation.quaternion)
    assert any("other sheet" in n for n in warm.warnings) and "other sheet" in caplog.text


def test_case_2_a_guess_file_ending_on_the_other_sheet(tmp_path):
    a = solve_variational(hard("04-same-frame-a.yaml")).equilibrium
    path = tmp_path / "guess.npz"
    np.savez(path, s=a.s, q=a.q)  # its end quaternion is -Q of the a + 2 pi clamp
    b = hard("04-same-frame-a-plus-2pi.yaml")
    from_file = rodopt.solve(b.replace("initial_guess", {"from": str(path)}).replace("hamiltonian.enabled", False))
    v = from_file.variational
    assert v.converged and v.elements == 200 and "refined_from" not in v.guess
    assert v.equilibrium.energy == pytest.approx(solve_variational(b).equilibrium.energy, rel=1e-8)
    assert any("other sheet" in w for w in v.warnings)


def test_the_overwritten_last_node_of_the_old_warm_start_is_caught_by_the_guard():
    """What rodopt did before: the guess's last node replaced by the clamp, so that the last
    element starts with a whole turn in it. From there the first-order conditions have a
    solution with that turn (Newton finds it, as Ipopt did): the guard calls it a phase slip.
    The solve itself now unwinds such a guess and finds the a + 2 pi equilibrium."""
    from rodopt.variational.kkt import KKTSystem, newton
    from rodopt.variational.solve import discrete_problem, result_at

    a = solve_variational(hard("04-same-frame-a.yaml")).equilibrium
    b = hard("04-same-frame-a-plus-2pi.yaml")
    q = a.q.copy()
    q[-1] = b.ends.end.rotation.quaternion  # = -a.q[-1]: the old overwrite
    setup = discrete_problem(b, q)
    x0 = q[setup.layout.free_nodes].ravel()
    nr = newton(KKTSystem.of(setup.problem), x0, np.zeros(setup.layout.n_g), setup.p, tol=1e-10)
    slipped = result_at(b, setup, nr.x, nr.lam, status="Newton_Converged", converged=nr.converged,
                        iterations=nr.iterations, seconds=0.0)
    assert nr.converged and slipped.solver_status == "Newton_Converged" and slipped.status == "Phase_Slip"
    assert not slipped.converged and slipped.resolution.worst_element == 199
    assert slipped.resolution.min_neighbour_dot < -0.99
    assert slipped.equilibrium.energy < a.energy  # less energy than either true equilibrium: W(-u) = W(u)
    fixed = solve_variational(b, guess=q)
    assert fixed.converged and fixed.equilibrium.energy == pytest.approx(
        solve_variational(b).equilibrium.energy, rel=1e-8)
    assert [w.split(" (")[0][:40] for w in fixed.warnings] == ["the guess turns more than half a turn on", "the guess ends on the other sheet from t"]


def test_a_guess_that_slips_inside_is_unwound():
    """A guess with a sign flip in its interior (an earlier phase-slipped solution): its signs
    are made continuous (a note), so that no element starts with a whole turn in it."""
    scene = build_scene({"name": "cc", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                         "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                  "end": {"position": [0, 0, 0.8], "rotation": "identity"}},
                         "discretisation": {"elements": 30}})
    good = solve_variational(scene)
    q = good.equilibrium.q.copy()
    q[10:] *= -1
    q[-1] *= -1  # the literal end clamp, as a guess file that also ends on the clamp's sheet
    r = solve_variational(scene, guess=q)
    assert r.converged and r.resolution.min_neighbour_dot > 0.9
    assert r.equilibrium.energy == pytest.approx(good.equilibrium.energy, rel=1e-10)
    assert any("signs were made continuous" in n for n in r.notes)


def test_halving_keeps_the_literal_turns():
    angles = np.linspace(0.0, 2 * math.pi * TURNS, 11)  # 108 deg per element, literal
    q = np.array([[0.0, 0.0, math.sin(a / 2), math.cos(a / 2)] for a in angles])
    fine = halved(q, 2)
    expect = np.linspace(0.0, 2 * math.pi * TURNS, 41)
    assert np.allclose(fine, [[0.0, 0.0, math.sin(a / 2), math.cos(a / 2)] for a in expect], atol=1e-14)
