"""The answer's error bars are honest: on every closed form (rodopt.references and
tests/analytic.py) the true error of each measure is below its estimate, and the estimate is
not absurdly pessimistic (within 1e3 of the true error wherever that stands above rounding),
whichever source the answer comes from: the Hamiltonian shooting (the cross-check agrees),
Richardson extrapolation (the shooting disabled: three meshes), or the finest mesh with its
h^2 estimate."""

import math
from pathlib import Path

import numpy as np
import pytest
from analytic import bisshopp_drucker, tension_boundary_layer
from conftest import cantilever, clamped_clamped, natural_helix, pinned_pinned, tension_cantilever

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.scene.reference import reference_solution
from rodopt.geometry.bending_plane import bending_basis

ROUNDING = 1e-12  # relative to each measure's scale: below it an error is rounding
PESSIMISM = 1e3

# answer measure -> reference measure
MEASURE = {"force": "force", "start_moment": "moment", "end_position": "position", "end_quaternion": "frame",
           "energy": "energy"}


def _scene(mapping, **extra):
    mapping = dict(mapping, solver={"stability": False})
    for key, value in extra.items():
        mapping[key] = value
    return rodopt.load_scene(mapping)


def true_errors(result, ref) -> dict[str, float]:
    """|answer - exact| for each measure the closed form fixes (the frame as an angle), in the
    solution's own basis about the chord where the scene's equilibria come turned about it."""
    a = result.answer
    eq = result.variational.equilibrium
    basis = bending_basis(eq.r, ref.chord, ref.axis_point) if ref.plane_from_solution else np.eye(3)
    origin = eq.r[0] if ref.axis_point is None else ref.axis_point
    out = {}
    for m, k in MEASURE.items():
        exact = getattr(ref, k)
        if exact is None:
            continue
        value = a.values[m]
        if k == "frame":
            if ref.frame_kind == "tangent":
                t = basis.T @ quat.d3(value)
                out[m] = float(np.arctan2(np.linalg.norm(np.cross(t, exact)), np.dot(t, exact)))
            else:
                out[m] = float(quat.frame_angle(value, exact))
        elif k == "position" and ref.plane_from_solution:
            out[m] = float(np.linalg.norm(basis.T @ (value - origin) - exact))
        elif k == "energy":
            out[m] = abs(value - exact)
        else:
            out[m] = float(np.linalg.norm(basis.T @ np.asarray(value) - exact))
    return out


def check_honest(result, errors: dict[str, float], scales: dict[str, float] | None = None):
    a = result.answer
    assert a is not None and a.error_estimate is not None, result.why
    from rodopt.answer.estimate import scales_for

    sc = scales or scales_for(result.scene, result.variational.equilibrium)
    for m, err in errors.items():
        est = a.error_estimate[m]
        assert err <= est, (a.source, m, err, est)
        floor = ROUNDING * sc[m]
        assert est <= PESSIMISM * max(err, floor), (a.source, m, err, est)


CLOSED_FORMS = {
    "bisshopp-drucker alpha 1": dict(cantilever(1.0, 100), reference={"kind": "bisshopp-drucker"}),
    "bisshopp-drucker alpha 2": dict(cantilever(2.0, 100), reference={"kind": "bisshopp-drucker"}),
    "elastica, clamped": dict(clamped_clamped(0.7, 100), reference={"kind": "elastica", "ends": "clamped"}),
    "elastica, pinned": dict(pinned_pinned(0.7, 100), reference={"kind": "elastica", "ends": "pinned"}),
    "natural helix": dict(natural_helix(100), reference={"kind": "natural-helix"}),
}


@pytest.mark.parametrize("source", ["hamiltonian", "richardson"])
@pytest.mark.parametrize("name", sorted(CLOSED_FORMS))
def test_error_bars_on_the_closed_forms(name, source):
    extra = {} if source == "hamiltonian" else {"hamiltonian": {"enabled": False}}
    scene = _scene(CLOSED_FORMS[name], **extra)
    result = rodopt.solve(scene)
    assert result.status == "converged", result.why
    assert result.answer.source == source
    check_honest(result, true_errors(result, reference_solution(scene)))


def straight_twisted(elements=40, angle=6.0, K3=0.6, T=2.0):
    return {"rod": {"length": 1.0, "stiffness": [1.0, 1.0, K3]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"force": [0, 0, T], "rotation": {"axis": [0, 0, 1], "angle": angle}}},
            "discretisation": {"elements": elements}}


@pytest.mark.parametrize("source", ["hamiltonian", "richardson"])
def test_error_bars_on_the_straight_twisted_rod(source):
    """Straight, twisted by the clamp, pulled by T: m3 = K3 angle/L, r(L) = L e3, energy
    K3 angle^2/(2L), q(L) the clamp. The midpoint strains (2/h) sin(theta h/2) err in m3 by
    (theta h)^2/24, which the error bar must cover."""
    angle, K3 = 6.0, 0.6
    extra = {} if source == "hamiltonian" else {"hamiltonian": {"enabled": False}}
    result = rodopt.solve(_scene(straight_twisted(angle=angle, K3=K3), **extra))
    assert result.status == "converged" and result.answer.source == source
    a = result.answer
    errors = {"start_moment": float(np.linalg.norm(a.start_moment - [0, 0, K3 * angle])),
              "end_moment": float(np.linalg.norm(a.end_moment - [0, 0, K3 * angle])),
              "end_position": float(np.linalg.norm(a.end_position - [0, 0, 1.0])),
              "energy": abs(a.energy - K3 * angle**2 / 2)}
    check_honest(result, errors)
    if source == "richardson":
        assert errors["start_moment"] > 1e-9  # an error the estimate had to see, not rounding


@pytest.mark.parametrize("source", ["hamiltonian", "richardson"])
def test_error_bars_on_the_tension_boundary_layer(source):
    """L sqrt(T/K) = 50: the separatrix of the pendulum equation, exact up to exp(-50)."""
    exact = tension_boundary_layer(2500.0, 1.0)
    extra = {} if source == "hamiltonian" else {"hamiltonian": {"enabled": False}}
    result = rodopt.solve(_scene(tension_cantilever(elements=400), **extra))
    assert result.status == "converged" and result.answer.source == source, result.why
    a = result.answer
    errors = {"start_moment": abs(float(np.linalg.norm(a.start_moment)) - exact["start_moment"]),
              "end_position": float(np.linalg.norm(a.end_position - exact["tip"]))}
    check_honest(result, errors)


def test_the_literature_values_of_bisshopp_drucker():
    """Bisshopp & Drucker (1945): delta/L = 0.301720773800 at alpha = 1, 0.493457480397 at
    alpha = 2 (THEORY.md). The closed form reproduces them, and rodopt's answer for the
    cantilever lies within its own error bar of them."""
    assert bisshopp_drucker(1.0)["delta_over_L"] == pytest.approx(0.301720773800, abs=1e-12)
    assert bisshopp_drucker(2.0)["delta_over_L"] == pytest.approx(0.493457480397, abs=1e-12)
    for alpha, delta in ((1.0, 0.301720773800), (2.0, 0.493457480397)):
        result = rodopt.solve(_scene(cantilever(alpha, 100)))
        a = result.answer
        assert a.source == "hamiltonian" and a.error_estimate["end_position"] < 1e-9
        assert abs(a.end_position[0] - delta) <= a.error_estimate["end_position"] + 5e-13  # 12 digits given


def test_result_json_answer_section(tmp_path):
    result = rodopt.solve(_scene(cantilever(1.0, 60)))
    d = result.to_dict()
    a = d["answer"]
    assert d["status"] == "converged" and a["source"] == "hamiltonian" and a["confirmed"] is True
    for key in ("force", "start_moment", "end_moment", "end_position", "end_quaternion", "energy"):
        assert key in a and key in a["error_estimate"], key
    assert set(a["error_estimate"]) >= {"force", "start_moment", "end_position", "energy"}
    assert a["end_position"] == pytest.approx(d["hamiltonian"]["end_position"], abs=0)
    assert np.allclose(a["end_position"], d["variational"]["end_position"], atol=a["error_estimate"]["end_position"]
                       + d["comparison"]["agreement"]["thresholds"]["position"])


# -- requested accuracy --------------------------------------------------------------------


def test_accuracy_met_by_the_hamiltonian_polish_at_no_extra_cost():
    scene = _scene(dict(cantilever(1.0, 50), discretisation={"elements": 50, "accuracy": 1e-8}))
    r = rodopt.solve(scene)
    a = r.answer
    assert r.status == "converged" and a.meets_accuracy is True and a.route["name"] == "hamiltonian"
    assert a.route["tried"] == [] and a.seconds == 0.0
    exact = bisshopp_drucker(1.0)["delta_over_L"]
    assert abs(a.end_position[0] - exact) <= 1e-8  # the target, a L, met in fact


def test_accuracy_by_richardson_where_the_shooting_is_off():
    """Without the shooting, 1e-6 on 100 elements: Richardson of 50 and 100 meets it."""
    scene = _scene(dict(cantilever(1.0, 100), discretisation={"elements": 100, "accuracy": 1e-6}),
                   hamiltonian={"enabled": False})
    r = rodopt.solve(scene)
    a = r.answer
    assert r.status == "converged" and a.route["name"] == "richardson" and a.meets_accuracy
    assert abs(a.end_position[0] - bisshopp_drucker(1.0)["delta_over_L"]) <= 1e-6


def test_accuracy_refines_to_the_cheaper_route():
    """1e-8 without the shooting on 40 elements: Richardson (order 4) on a finer pair of
    meshes is predicted cheaper than a plain mesh (order 2) and meets it."""
    scene = _scene(dict(cantilever(1.0, 40), discretisation={"elements": 40, "accuracy": 1e-8}),
                   hamiltonian={"enabled": False})
    r = rodopt.solve(scene)
    a = r.answer
    assert a.route["name"] == "richardson" and a.route["tried"], a.route
    assert r.variational.elements > 40
    assert a.meets_accuracy and r.status == "converged", a.reason
    assert abs(a.end_position[0] - bisshopp_drucker(1.0)["delta_over_L"]) <= 1e-8


def test_accuracy_that_cannot_be_met_is_unconfirmed():
    """Below the shooting's own floor: said so, status unconfirmed. The spatial shooting's
    floor is 1e-9 (rk8) or 1e3 rtol (CVODES); the planar one measures its own (step halving,
    ~1e-15 here), so 1e-13 is met there and only rounding (1e-16) is out of reach."""
    for model, accuracy in (("spatial", 1e-13), ("auto", 1e-16)):
        scene = _scene(dict(cantilever(1.0, 50), discretisation={"elements": 50, "accuracy": accuracy}),
                       solver={"stability": False, "model": model})
        r = rodopt.solve(scene)
        assert r.answer.meets_accuracy is False and r.status == "unconfirmed", model
        assert f"requested accuracy {accuracy:g} is not met" in r.why


def test_a_disagreement_that_converges_to_the_shooting_at_order_2_is_agreement():
    """Hard case 10: a clamped-clamped column 1 % above its Euler load, buckled. Near the
    bifurcation the discretisation error is amplified (the moments differ by 7.6 times the
    a-priori constant), so the a-priori verdict is disagree; the variational solutions on 100
    and 200 elements converge to the shooting's at order 2, and the answer is the shooting's,
    within its error bars of the closed form (P = 16 K(m)^2 K/L^2, m(0) = 8 k K(m) K/L,
    D/L = 2 E(m)/K(m) - 1, derived here)."""
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipk

    scene = rodopt.load_scene(Path(__file__).resolve().parents[1] / "configs" / "hard" / "10-above-buckling.yaml")
    r = rodopt.solve(scene.replace("solver.stability", False))
    a = r.to_dict()["comparison"]["agreement"]
    assert r.status == "converged" and r.sections["cross_check"] == "agree", a
    assert set(a["a_priori_exceeded"]) >= {"start_moment", "energy"}
    assert a["confirmed_by"]["elements"] == [100, 200]
    assert all(1.8 < p < 2.2 for p in a["confirmed_by"]["orders"].values()), a["confirmed_by"]
    P = 39.8732
    m = brentq(lambda m: 16 * ellipk(m) ** 2 - P, 1e-12, 0.5)
    exact_moment, exact_D = 8 * math.sqrt(m) * ellipk(m), 2 * ellipe(m) / ellipk(m) - 1
    ans, err = r.answer, r.answer.error_estimate
    assert ans.source == "hamiltonian"
    assert abs(np.linalg.norm(ans.start_moment) - exact_moment) <= err["start_moment"]
    assert abs(ans.end_position[2] - exact_D) <= err["end_position"]
    # the variational answer alone is 0.8 % off, beyond its a-priori bar: what "agree" must not hide
    v = r.variational.equilibrium
    assert abs(np.linalg.norm(v.start_moment) - exact_moment) > a["thresholds"]["start_moment"]
