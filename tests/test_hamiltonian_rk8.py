"""The fixed-step order-8 integrator (rodopt.hamiltonian.rk) and the shooting sweep."""

import numpy as np
import pytest
from analytic import bisshopp_drucker, tension_boundary_layer
from conftest import cantilever, clamped_clamped

from rodopt.hamiltonian import rk, solve_hamiltonian
from rodopt.hamiltonian.loads import LOAD
from rodopt.continuation.shooting import follow
from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational


def _start(mapping):
    scene = build_scene(mapping)
    v = solve_variational(scene)
    assert v.converged
    return scene, v.equilibrium


def test_declared_order_on_the_natural_helix():
    """The unloaded helix is a linear flow with a closed form (R0 exp(s [u^]x)): the fitted
    log-log slope of the end-state error against the number of steps is the declared order."""
    from analytic import helix_frames

    uhat, L = np.array([2.0, 0.0, 1.5]), 6.0
    x0 = np.r_[np.zeros(3), 0, 0, 0, 1.0, np.zeros(3), np.zeros(4)]
    p = np.r_[1.0, [1.0] * 6, uhat * L, uhat * L, np.zeros(LOAD)]  # dimensionless: h = 1, u^ scaled by L; no load
    exact = helix_frames(np.array([L]), uhat)["r"][0] / L
    steps = np.array([12, 16, 24, 32])
    errors = [np.max(np.abs(np.asarray(rk.flow(int(n))(x0, p)).ravel()[:3] - exact)) for n in steps]
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(rk.ORDER, abs=0.2)


def test_order_on_a_loaded_rod_approaches_the_declared_one():
    """On the nonlinear flow of a bent, twisted and loaded rod the error is not yet in its
    asymptotic range at these steps (the next term has the opposite sign): the observed slope
    rises toward 8 as the steps shrink."""
    scene, start = _start(cantilever(3.0, elements=40))
    e = solve_hamiltonian(scene, start, integrator="rk8").equilibrium
    x0 = np.concatenate([e.r[0], e.q[0], e.force, e.nu[0]])
    p = np.r_[1.0, [1.0] * 6, [0.0] * 6, np.zeros(LOAD)]
    ref = np.asarray(rk.flow(512)(x0, p)).ravel()
    assert np.max(np.abs(ref[:3] - e.end_position)) < 1e-10  # the map is the solution's
    err = {n: np.max(np.abs(np.asarray(rk.flow(n)(x0, p)).ravel() - ref)) for n in (2, 4, 8, 16)}
    coarse, fine = np.log2(err[2] / err[4]), np.log2(err[8] / err[16])
    assert 6.5 < coarse < fine < rk.ORDER + 0.2


def test_multiple_shooting_with_rk8_meets_the_tension_boundary_layer():
    T, beta = 2500.0, 0.5
    mapping = {"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                        "end": {"force": [T * np.sin(beta), 0.0, T * np.cos(beta)]}},
               "discretisation": {"elements": 400}}
    scene, start = _start(mapping)
    h = solve_hamiltonian(scene, start, integrator="rk8")
    assert h.converged and h.segments > 1, h.message
    exact = tension_boundary_layer(T, beta)
    assert np.linalg.norm(h.equilibrium.start_moment) == pytest.approx(exact["start_moment"], rel=1e-9)


def test_compiled_flow_is_the_same_map():
    scene, start = _start(clamped_clamped(0.6, elements=40))
    a = solve_hamiltonian(scene, start, integrator="rk8", compiled=False)
    b = solve_hamiltonian(scene, start, integrator="rk8", compiled=True)
    assert a.converged and b.converged
    assert np.max(np.abs(a.equilibrium.r - b.equilibrium.r)) < 1e-12
    assert np.max(np.abs(a.equilibrium.force - b.equilibrium.force)) < 1e-9


def test_shooting_sweep_of_a_load():
    """Each step of the sweep is a converged shooting at closed-form accuracy, from the last
    two steps; the load enters the packed numbers affinely."""
    alphas = np.linspace(0.2, 3.0, 15)
    r = follow(build_scene(cantilever(0.2, elements=20)), "ends.end.force[0]", alphas, compiled=False)
    assert r.completed and r.affine and len(r.points) == len(alphas)
    exact = np.array([bisshopp_drucker(a)["delta_over_L"] for a in alphas])
    assert np.max(np.abs(r.end_positions()[:, 0] - exact)) < 1e-9
    assert np.allclose(r.forces()[:, 0], alphas)
    assert max(p.iterations for p in r.points[2:]) <= 3  # the secant predictor is close


def test_shooting_sweep_of_a_non_affine_scalar():
    """An end angle enters through a quaternion: the sweep packs each step from its scene."""
    mapping = clamped_clamped(0.8, elements=30)
    mapping["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": 0.0}
    r = follow(build_scene(mapping), "ends.end.rotation.angle", np.linspace(0.0, 1.5, 6), compiled=False)
    assert r.completed and not r.affine
    assert r.notes
    twist = [p.end_state for p in r.points]
    assert len(twist) == 6


def test_shooting_sweep_stops_where_newton_fails():
    """Beyond what one segment can hold (L sqrt(T/K) grows past 35), the shooting fails:
    the sweep stops there and says so, keeping the points before it."""
    alphas = np.array([1.0, 2.0, 4000.0])
    r = follow(build_scene(cantilever(1.0, elements=20)), "ends.end.force[2]", alphas, compiled=False, segments=1,
               max_newton_iterations=4)
    assert not r.completed
    assert r.points[0].converged and not r.points[-1].converged
