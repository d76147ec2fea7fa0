"""The variational solution against closed forms, and its observed order of convergence."""

import numpy as np
import pytest
from analytic import bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned, helix_frames
from conftest import VARIATIONAL_KEYS, cantilever, clamped_clamped, pinned_pinned

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.scene import build_scene
from rodopt.variational.elements import ORDER
from rodopt.variational.solve import solve_variational


def solved(mapping):
    r = solve_variational(build_scene(mapping))
    assert r.converged, r.message
    return r


@pytest.mark.parametrize("D", [0.95, 0.8, 0.5, 0.1, -0.2])
def test_clamped_clamped_elastica_force_moment_shape(D):
    exact = elastica_clamped_clamped(D)
    N = 400
    r = solved(clamped_clamped(D, elements=N))
    e = r.equilibrium
    # second order: errors bounded by (lambda h)^2, lambda = sqrt(P/K) the elastica's wavenumber
    bound = exact["P"] * (1 / N) ** 2
    # force along the chord, compressive: n.d3 < 0 at the clamps
    assert e.force[2] == pytest.approx(-exact["P"], rel=bound)
    assert abs(e.force[0]) < 1e-8 and abs(e.force[1]) < 1e-8
    assert np.linalg.norm(e.start_moment) == pytest.approx(exact["end_moment"], rel=bound)
    assert np.max(np.abs(e.r - exact["shape"](e.s))) < bound


@pytest.mark.parametrize("D", [0.9, 0.6, 0.2])
def test_pinned_pinned_elastica_force_shape_and_gauges(D):
    exact = elastica_pinned_pinned(D)
    N = 400
    r = solved(pinned_pinned(D, elements=N))
    e = r.equilibrium
    bound = 2 * exact["P"] * (1 / N) ** 2  # 2 (lambda h)^2
    assert e.force[2] == pytest.approx(-exact["P"], rel=bound)
    ref = exact["shape"](e.s)
    ref[:, 0] *= np.sign(e.r[len(e.s) // 2, 0])  # the gauge keeps the guess's side; either is exact
    assert np.max(np.abs(e.r - ref)) < bound
    assert np.max(np.abs(e.m[[0, -1]])) < 1e-8  # moment-free ends
    assert {g["symmetry"] for g in r.gauges} == {"spin", "rigid rotation"}


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0, 5.0])
def test_bisshopp_drucker_cantilever(alpha):
    exact = bisshopp_drucker(alpha)
    r = solved(cantilever(alpha, elements=400))
    e = r.equilibrium
    assert e.end_position[0] == pytest.approx(exact["delta_over_L"], abs=2e-6)
    assert e.end_position[2] == pytest.approx(exact["along_over_L"], abs=2e-6)
    # the clamp's moment of the exact tip: alpha (z_L e_y), against the closed form, not the
    # discrete solution's own balance (which holds at any stationary point of the discrete energy)
    assert np.allclose(e.start_moment, [0.0, alpha * exact["along_over_L"], 0.0], atol=2e-6 * max(1.0, alpha))
    assert np.max(np.abs(e.m[-1])) < 1e-9


def test_unloaded_natural_helix():
    uhat = np.array([2.0, 0.0, 1.5])
    scene = {
        "rod": {"length": 3.0, "stiffness": [1.0, 1.3, 0.8], "intrinsic_strains": uhat.tolist()},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}},
        "discretisation": {"elements": 300},
    }
    r = solved(scene)
    e = r.equilibrium
    exact = helix_frames(e.s, uhat)
    assert e.energy < 1e-20
    assert np.max(np.abs(e.m)) < 1e-9
    assert np.max(np.abs(e.u - uhat)) < 1e-9
    assert np.max(np.abs(e.r - exact["r"])) < 5 * (3 / 300) ** 2
    assert np.max(np.abs(e.directors - exact["R"])) < 5 * (3 / 300) ** 2
    # the frame turns at a constant rate about a fixed axis: the fixed-frame Darboux vector
    # sum u_i d_i is the same at every node
    omega = quat.body_to_fixed(e.q, e.u)
    assert np.max(np.abs(omega - omega[0])) < 1e-9


def _fitted_order(errors, Ns):
    return -np.polyfit(np.log(Ns), np.log(errors), 1)[0]


def test_observed_order_is_the_declared_one():
    # meshes in the asymptotic range (at N = 25 the D = 0.7 elastica is still pre-asymptotic)
    Ns = np.array([100, 200, 400, 800])
    exact_tip = bisshopp_drucker(2.0)["delta_over_L"]
    exact_P = elastica_clamped_clamped(0.7)["P"]
    tip_err, force_err = [], []
    for N in Ns:
        tip_err.append(abs(solved(cantilever(2.0, elements=int(N))).equilibrium.end_position[0] - exact_tip))
        force_err.append(abs(-solved(clamped_clamped(0.7, elements=int(N))).equilibrium.force[2] - exact_P))
    assert _fitted_order(tip_err, Ns) == pytest.approx(ORDER, abs=0.05)
    assert _fitted_order(force_err, Ns) == pytest.approx(ORDER, abs=0.05)


def test_richardson_extrapolation_gains_two_orders():
    exact = bisshopp_drucker(1.0)["delta_over_L"]
    a = solved(cantilever(1.0, elements=50)).equilibrium.end_position[0]
    b = solved(cantilever(1.0, elements=100)).equilibrium.end_position[0]
    c = solved(cantilever(1.0, elements=200)).equilibrium.end_position[0]
    r1, r2 = (4 * b - a) / 3, (4 * c - b) / 3
    assert abs(r2 - exact) < abs(c - exact) / 100
    assert abs(r1 - exact) / abs(r2 - exact) == pytest.approx(16, rel=0.25)  # h^4


def test_twist_by_a_and_a_plus_2pi_are_different_equilibria():
    """Same clamp frames, different literal angles: different boundary conditions."""
    def twisted(angle):
        return {
            "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
            "ends": {
                "start": {"position": [0, 0, 0], "rotation": "identity"},
                "end": {"position": [0, 0, 0.9], "rotation": {"axis": [0, 0, 1], "angle": angle}},
            },
            "discretisation": {"elements": 120},
        }

    a = solved(twisted(0.5)).equilibrium
    b = solved(twisted(0.5 + 2 * np.pi)).equilibrium
    assert np.allclose(quat.directors(a.q[-1]), quat.directors(b.q[-1]), atol=1e-12)
    assert np.allclose(a.q[-1], -b.q[-1])
    assert b.energy > a.energy + 1.0
    # the twisting moment differs by the extra turn
    assert abs(b.m[:, 2].mean() - a.m[:, 2].mean()) > 1.0


def test_public_api_round_trip(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("rod: {length: 1, stiffness: [1, 1, 1]}\nends:\n  start: {position: [0,0,0], rotation: identity}\n"
                    "  end: {force: [1.0e+0, 0, 0]}\ndiscretisation: {elements: 60}\nsolver: {tol: 1e-10}\n")
    scene = rodopt.load_scene(path)
    assert scene.name == "c" and scene.solver.tol == 1e-10
    d = rodopt.solve(scene).to_dict()
    assert d["status"] == "converged" and d["scene"] == "c"
    v = d["variational"]
    assert v["status"] == "Solve_Succeeded" and v["elements"] == 60
    assert set(VARIATIONAL_KEYS) <= set(v)


def test_graded_mesh_keeps_second_order():
    """Grading maps a uniform mesh smoothly: the error still falls as h^2."""
    exact = bisshopp_drucker(3.0)["delta_over_L"]
    Ns = np.array([50, 100, 200, 400])
    errors = []
    for N in Ns:
        scene = cantilever(3.0, elements=int(N))
        scene["discretisation"]["grading"] = 0.6
        r = solved(scene)
        assert r.equilibrium.s[1] == pytest.approx(0.4 / N, rel=1e-2)  # end elements (1 - g) h
        errors.append(abs(r.equilibrium.end_position[0] - exact))
    assert _fitted_order(errors, Ns) == pytest.approx(ORDER, abs=0.05)
