"""Sensitivities (issue 14): derivatives of every answer by the implicit function theorem,
checked against central differences of full solves and against closed forms, the
Hamiltonian route against both, folds and bifurcations refused, and the outputs."""

import json

import numpy as np
import pytest
from analytic import bisshopp_drucker, elastica_clamped_clamped

import rodopt
from rodopt.cli import main
from rodopt.variational.kkt import KKTSystem, newton
from rodopt.scene.errors import SceneError
from rodopt.scene.paths import get_path
from rodopt.sensitivity import OUTPUTS, outputs_of
from rodopt.sensitivity.scalars import scene_at
from rodopt.sensitivity.stencil import stencil
from rodopt.stability import stability_of
from rodopt.variational.solve import discrete_problem, result_at, solve_variational


def cantilever_3d(N=16, **rod):
    """A cantilever that bends and twists out of every plane: anisotropic, intrinsically
    curved and twisted, clamped obliquely, loaded obliquely."""
    return {"name": "cantilever-3d",
            "rod": {"length": 1.1, "stiffness": [1.0, 1.4, 0.8], "intrinsic_strains": [0.3, -0.2, 0.5], **rod},
            "ends": {"start": {"position": [0.1, 0.0, -0.2], "rotation": {"axis": [1, 2, 3], "angle": 0.4}},
                     "end": {"force": [1.2, -0.7, 0.4]}},
            "discretisation": {"elements": N}, "solver": {"stability": False}, "hamiltonian": {"enabled": False}}


def clamped_anisotropic(N=16):
    """Both ends clamped, the far one turned about the chord and held off the axis."""
    return {"name": "clamped-twisted",
            "rod": {"length": 1.0, "stiffness": [1.0, 1.3, 0.7]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"position": [0.05, 0.0, 0.85], "rotation": {"axis": [0, 0, 1], "angle": 1.2}}},
            "discretisation": {"elements": N}, "solver": {"stability": False}, "hamiltonian": {"enabled": False}}


def tabulated(N=16):
    """Tables in s: a stiffness with a kink inside an element, an intrinsic strain with a jump."""
    return {"name": "tables",
            "rod": {"length": 1.0,
                    "stiffness": {"s": [0, 0.4, 1.0], "values": [[1.0, 1.2, 1.0], [2.0, 1.5, 1.0], [1.2, 1.0, 0.9]]},
                    "intrinsic_strains": {"s": [0, 0.5, 0.5, 1.0],
                                          "values": [[0, 0.2, 0], [0.4, 0.2, 0.1], [-0.3, 0, 0.1], [0, 0, 0]]}},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.8, 0.5, 0.3]}},
            "discretisation": {"elements": N}, "solver": {"stability": False}, "hamiltonian": {"enabled": False}}


def tight_solve(scene, guess):
    """A full solve from ``guess`` (so the gauges are chosen as the derivative's are), then
    Newton on the first-order conditions to rounding: differences of such solves carry an
    error of rounding / step only."""
    res = solve_variational(scene, guess=guess)
    assert res.converged, res.message
    setup = discrete_problem(scene, guess)
    nr = newton(KKTSystem.of(setup.problem), res.x, res.lam_g, setup.p, tol=1e-17, max_iter=3)
    return result_at(scene, setup, nr.x, nr.lam, status="tight", converged=True, iterations=0, seconds=0.0)


def finite_difference(scene, path, q, rel=1e-3):
    """Fourth-order central differences of full solves in the scalar at path."""
    value = float(get_path(scene.raw, path))
    h = rel * max(abs(value), 1.0)
    # scene_at: rod.length stretches the tables with the rod (the meaning of that derivative)
    outs = [outputs_of(tight_solve(scene_at(scene, path, value + k * h), q).equilibrium) for k in (-2, -1, 1, 2)]
    return {k: (outs[0][k] - 8 * outs[1][k] + 8 * outs[2][k] - outs[3][k]) / (12 * h) for k in OUTPUTS}


def relative_error(d, fd, size):
    """Largest |d - fd| over every output and component, each relative to the output's
    largest |fd| (at least its natural size: a length, a force, a moment per unit scalar)."""
    worst = 0.0
    for k in OUTPUTS:
        a, b = np.asarray(d[k], float), np.asarray(fd[k], float)
        worst = max(worst, float(np.max(np.abs(a - b))) / max(float(np.max(np.abs(b))), size))
    return worst


@pytest.mark.parametrize("make, paths", [
    (cantilever_3d, ["ends.end.force[1]", "rod.stiffness[0]", "rod.stiffness[2]", "rod.intrinsic_strains[0]",
                     "ends.start.rotation.angle", "ends.start.rotation.axis[1]", "rod.length", "ends.start.position[0]"]),
    (clamped_anisotropic, ["ends.end.position[2]", "ends.end.position[0]", "ends.end.rotation.angle", "rod.stiffness[1]"]),
    (tabulated, ["rod.stiffness.values[1][0]", "rod.stiffness.s[1]", "rod.intrinsic_strains.values[2][0]",
                 "rod.intrinsic_strains.values[1][2]", "rod.length"]),
])
def test_sensitivities_match_central_differences_of_full_solves(make, paths):
    """Every output's derivative by the implicit function theorem agrees with fourth-order
    central differences of full solves (each converged to rounding) to 1e-6 relative, for
    forces, stiffnesses, intrinsic strains, clamp angles and axes, positions, the length,
    table values and a breakpoint."""
    scene = rodopt.load_scene(make())
    res = rodopt.solve(scene)
    assert res.converged
    q = res.equilibrium.q
    sens = res.sensitivities(paths, hamiltonian=False)
    for p in paths:
        e = sens[p]
        assert e.status == "computed", (p, e.message)
        fd = finite_difference(scene, p, q)
        err = relative_error(e.derivatives, fd, 1e-2)
        assert err < 1e-6, (p, err)
        assert np.max(np.abs(fd["r"])) > 1e-3  # every scalar here moves the rod


def test_the_difference_stencil_is_exact_for_affine_maps_and_fourth_order_for_the_rest():
    """The chain rule's stencil: a clamp angle enters the clamp quaternion as
    (e sin(a/2), cos(a/2)); its derivative agrees with the analytic one to 1e-12, where a
    two-point forward difference at the same step misses by 1e-4 (the order matters). A
    force enters the load coefficients affinely: exact to rounding. At the edge of the valid
    scenes the stencil turns one-sided and stays fourth order."""
    scene = rodopt.load_scene(cantilever_3d())
    q = rodopt.solve(scene).equilibrium.q
    e = np.array([1, 2, 3]) / np.sqrt(14)
    a = 0.4

    def p_at(path, v):
        setup = discrete_problem(scene.replace(path, v), q)
        return setup.p, setup.problem.params.offsets

    def probe_angle(t):
        return p_at("ends.start.rotation.angle", a + t)[0]

    st, values = stencil(probe_angle, 1e-3)
    _, off = p_at("ends.start.rotation.angle", a)
    dq = st.apply(values)[off["q_start"]]
    exact = 0.5 * np.r_[e * np.cos(a / 2), -np.sin(a / 2)]
    assert np.max(np.abs(dq - exact)) < 1e-12
    forward = (probe_angle(1e-3) - probe_angle(0.0))[off["q_start"]] / 1e-3
    assert np.max(np.abs(forward - exact)) > 1e-5

    st, values = stencil(lambda t: p_at("ends.end.force[0]", 1.2 + t)[0], 1e-3)
    dw = st.apply(values)[off["w"]].reshape(-1, 3)  # one weight per element (rodopt.variational.loads)
    # w = -F(L) L^2/K0 where the start is held (the NLP's numbers are in the scene's scales)
    L, K0 = scene.rod.length, min(scene.rod.stiffness.constant)
    assert np.max(np.abs(dw - [-L**2 / K0, 0.0, 0.0])) < 1e-12

    def one_sided(t):
        if t > 0:
            raise SceneError("x", "past the edge")
        return np.array([np.exp(t), t**4])

    st, values = stencil(one_sided, 1e-2)
    assert st.kind == "backward"
    assert np.allclose(st.apply(values), [1.0, 0.0], atol=1e-8)


def test_small_load_cantilever_tip_derivative_is_L3_over_3K():
    """Linear beam theory: at zero load dδ/dP = L³/(3K) (K the stiffness of the bending
    plane, here K2 for a load along x), the tip rotation dθ/dP = L²/(2K) (so d q2(L)/dP =
    L²/(4K)) and the clamp moment dm(0)/dP = L. The variational derivatives converge to it
    at order 2; the Hamiltonian route, exact up to the integrator, meets it to 1e-8."""
    L, K1, K2 = 1.5, 3.0, 2.0
    raw = {"rod": {"length": L, "stiffness": [K1, K2, 1.0]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.0, 0.0, 0.0]}}}
    errors, Ns = [], (8, 16, 32)
    for N in Ns:
        res = rodopt.solve(rodopt.load_scene({**raw, "discretisation": {"elements": N}}))
        e = res.sensitivities(["ends.end.force[0]"], hamiltonian=(N == 16))["ends.end.force[0]"]
        errors.append(abs(e["end_position"][0] - L**3 / (3 * K2)) / (L**3 / (3 * K2)))
        if N == 16:
            h = e.hamiltonian
            assert e.hamiltonian_status == "computed", e.hamiltonian_message
            assert abs(h["end_position"][0] - L**3 / (3 * K2)) < 1e-8
            assert abs(h["end_quaternion"][1] - L**2 / (4 * K2)) < 1e-8
            assert abs(h["start_moment"][1] - L) < 1e-8
            assert abs(e["start_moment"][1] - L) < 1e-10  # moment of the load about the clamp: exact
            assert np.max(np.abs(h["end_position"][1:])) < 1e-10
    slope = np.polyfit(np.log(1 / np.array(Ns)), np.log(errors), 1)[0]
    assert 1.8 < slope < 2.3, (errors, slope)
    # and exactly as the discretisation says: the element curvatures are M/K at the midpoints,
    # so the node angles theta_k are exact, and the tip deflection sums h (theta_k + theta_k+1)/2,
    # the trapezoid rule on theta(s) = P (L s - s^2/2)/K, low by (h^2/12) P L/K: 1/(4 N^2) relative
    assert np.allclose(errors, 1 / (4 * np.array(Ns) ** 2), rtol=1e-6, atol=0), errors


def _closed_form_derivative(f, x, h):
    """Sixth-order central difference of a closed form (rounding-limited, ~1e-12)."""
    c = ((-3, -1 / 60), (-2, 3 / 20), (-1, -3 / 4), (1, 3 / 4), (2, -3 / 20), (3, 1 / 60))
    return sum(w * f(x + k * h) for k, w in c) / h


def test_bisshopp_drucker_tip_derivative():
    """The large-deflection cantilever at alpha = P L²/K = 2: the derivative of the tip
    deflection and of the tip's height along the clamp with respect to the load, from the
    closed form (Bisshopp & Drucker, differentiated in alpha by sixth-order differences of the
    closed form itself, independent of any solver): both routes; the variational one at order
    2 in h, the Hamiltonian one to 1e-8."""
    L, K, alpha = 1.2, 1.5, 2.0
    P = alpha * K / L**2
    dalpha_dP = L**2 / K
    delta = lambda a: bisshopp_drucker(a)["delta_over_L"]  # noqa: E731
    along = lambda a: bisshopp_drucker(a)["along_over_L"]  # noqa: E731
    exact_x = L * _closed_form_derivative(delta, alpha, 1e-3) * dalpha_dP
    exact_z = L * _closed_form_derivative(along, alpha, 1e-3) * dalpha_dP
    errors, Ns = [], (12, 24, 48)
    for N in Ns:
        scene = rodopt.load_scene({"rod": {"length": L, "stiffness": [K, K, K]},
                                   "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                            "end": {"force": [P, 0.0, 0.0]}},
                                   "discretisation": {"elements": N}, "solver": {"stability": N == 24}})
        res = rodopt.solve(scene)
        e = res.sensitivities(["ends.end.force[0]"], hamiltonian=(N == 24))["ends.end.force[0]"]
        errors.append(max(abs(e["end_position"][0] - exact_x), abs(e["end_position"][2] - exact_z)) / abs(exact_x))
        if N == 24:
            assert e.hamiltonian_status == "computed", e.hamiltonian_message
            assert abs(e.hamiltonian["end_position"][0] - exact_x) < 1e-8 * abs(exact_x)
            assert abs(e.hamiltonian["end_position"][2] - exact_z) < 1e-8 * abs(exact_x)
            assert e.comparison["verdict"] == "agree"
    slope = np.polyfit(np.log(1 / np.array(Ns)), np.log(errors), 1)[0]
    assert 1.8 < slope < 2.3, (errors, slope)


def test_buckled_elastica_dP_dD():
    """The clamped-clamped elastica pushed to D = 0.8 L: dP/dD from the closed form P(D) =
    16 K(m)² K/L², D/L = 2E(m)/K(m) - 1 (differentiated by sixth-order differences of the
    closed form), and d|m(0)|/dD from the end moment 8 k K(m) K/L. The axial force is n_z =
    -P. The rod has a family of equilibria turned about its axis: force along the axis and
    the size of the moment are invariants, the bending plane is the gauge's. Both routes;
    the energy's derivative is the axial force (Castigliano: the discrete envelope theorem,
    here through the post-processing's chain rule)."""
    D = 0.8
    P = lambda d: elastica_clamped_clamped(d)["P"]  # noqa: E731
    M = lambda d: elastica_clamped_clamped(d)["end_moment"]  # noqa: E731
    dP, dM = _closed_form_derivative(P, D, 1e-3), _closed_form_derivative(M, D, 1e-3)
    errors, Ns = [], (16, 32, 64)
    for N in Ns:
        raw = {"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                        "end": {"position": [0, 0, D], "rotation": "identity"}},
               "discretisation": {"elements": N}, "solver": {"stability": N == 32},
               "hamiltonian": {"enabled": N == 32}}
        res = rodopt.solve(rodopt.load_scene(raw))
        e = res.sensitivities(["ends.end.position[2]"], hamiltonian=(N == 32))["ends.end.position[2]"]
        m = res.equilibrium.start_moment
        errors.append(abs(e["force"][2] + dP) / abs(dP))
        assert abs(e["energy"] - res.equilibrium.force[2]) < 1e-8 * abs(dP)
        if N == 32:
            h = e.hamiltonian
            assert e.hamiltonian_status == "computed", e.hamiltonian_message
            assert abs(h["force"][2] + dP) < 1e-7 * abs(dP)
            hm = res.sections["hamiltonian"].equilibrium.start_moment
            assert abs(hm @ h["start_moment"] / np.linalg.norm(hm) - dM) < 1e-7 * abs(dM)
            # the variational route's O(h^2): 3.7/N^2 relative measured (0.36 % at N = 32)
            assert abs(m @ e["start_moment"] / np.linalg.norm(m) - dM) < 1e-2 * abs(dM)
    slope = np.polyfit(np.log(1 / np.array(Ns)), np.log(errors), 1)[0]
    assert 1.8 < slope < 2.3, (errors, slope)


@pytest.mark.parametrize("make, path", [(cantilever_3d, "ends.end.force[1]"), (tabulated, "rod.stiffness.s[1]"),
                                        (tabulated, "rod.length")])
def test_the_two_routes_differ_by_the_discretisation_error(make, path):
    """The variational derivatives carry the O(h²) error of the discretisation, the shooting
    ones only the integrator's: their difference falls like h², on a fully 3-D scene and for
    a breakpoint and the length of tabulated material (where the shooting's intervals move)."""
    diffs, Ns = [], (8, 16, 32)
    for N in Ns:
        raw = make(N)
        raw["hamiltonian"] = {"enabled": True}
        res = rodopt.solve(rodopt.load_scene(raw))
        e = res.sensitivities([path])[path]
        assert e.hamiltonian_status == "computed", e.hamiltonian_message
        diffs.append(e.comparison["max_relative_difference"])
    slope = np.polyfit(np.log(1 / np.array(Ns)), np.log(diffs), 1)[0]
    assert 1.8 < slope < 2.3, (diffs, slope)


def _critical_column(N=12):
    """A column clamped at its foot under a dead axial load at exactly its discrete Euler
    load (the lowest eigenvalue of the straight column is affine in the load: one secant
    step finds it): a pitchfork bifurcation."""
    raw = {"rod": {"length": 1.0, "stiffness": [1.0, 1.6, 0.8]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0, 0, -2.0]}},
           "discretisation": {"elements": N}, "hamiltonian": {"enabled": False}}
    scene = rodopt.load_scene(raw)
    q = rodopt.solve(scene).equilibrium.q

    def lowest(P):
        r = solve_variational(scene.replace("ends.end.force[2]", -P), guess=q)
        return min(stability_of(r).smallest_eigenvalues, key=abs)

    a, b = 2.0, 2.6
    for _ in range(3):
        fa, fb = lowest(a), lowest(b)
        if fb == fa:  # converged to rounding: the eigenvalue no longer changes between the two loads
            break
        a, b = b, b - fb * (b - a) / (fb - fa)
    return scene.replace("ends.end.force[2]", -b), b


def test_at_a_bifurcation_no_number_is_given(tmp_path, capsys):
    """At the critical load the reduced Hessian is singular: the status says so, the message
    says why, no derivative is printed or written; just below it the derivatives exist."""
    scene, P = _critical_column()
    assert abs(P - np.pi**2 / 4) < 0.05 * P  # the discrete Euler load of the clamped-free column
    res = rodopt.solve(scene)
    e = res.sensitivities(["ends.end.force[2]"])["ends.end.force[2]"]
    assert e.status == "singular" and "fold or a bifurcation" in e.message
    with pytest.raises(ValueError):
        e["end_position"]
    assert "end_position" not in e.to_dict()
    below = rodopt.solve(scene.replace("ends.end.force[2]", -0.98 * P))
    e = below.sensitivities(["ends.end.force[2]"])["ends.end.force[2]"]
    assert e.status == "computed"
    assert np.allclose(e["force"], [0, 0, 1], atol=1e-10) and np.max(np.abs(e["r"])) < 1e-10  # stays straight

    path = tmp_path / "column.yaml"
    from ruamel.yaml import YAML

    YAML().dump({**scene.raw, "render": {"enabled": False}}, path.open("w"))
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--sensitivities", "ends.end.force[2]"])
    assert rc == 0
    assert "SINGULAR" in capsys.readouterr().out
    written = json.loads((tmp_path / "out" / "result.json").read_text())["sensitivities"]["ends.end.force[2]"]
    assert written["status"] == "singular" and "force" not in written


def test_run_writes_sensitivities_to_result_json_and_the_report(tmp_path, capsys):
    """rodopt run --sensitivities: sensitivities.<path>.<output> in result.json, in the
    scene's units (a stiffness K and a force of a uniform cantilever: dδ/dK = -(P/K) dδ/dP),
    both routes, the report's section; a bad path is one line, exit 2, nothing written."""
    raw = {"name": "cant", "rod": {"length": 1.0, "stiffness": [2.0, 2.0, 1.0]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [4.0, 0, 0]}},
           "discretisation": {"elements": 16}, "render": {"enabled": False}}
    from ruamel.yaml import YAML

    path = tmp_path / "cant.yaml"
    YAML().dump(raw, path.open("w"))
    out = tmp_path / "run"
    rc = main(["run", str(path), "--out", str(out), "--sensitivities", "ends.end.force[0],rod.stiffness[1]"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "d/d ends.end.force[0]" in text and "agrees" in text
    sens = json.loads((out / "result.json").read_text())["sensitivities"]
    dP, dK = sens["ends.end.force[0]"], sens["rod.stiffness[1]"]
    for key in OUTPUTS:
        assert key in dP
    assert len(dP["r"]) == 17 and len(dP["q"][0]) == 4
    # the shape depends on P/K2 only (planar bending about d2): dδ/dK2 = -(P/K2) dδ/dP
    assert abs(dK["end_position"][0] + 2.0 * dP["end_position"][0]) < 1e-9
    assert dP["hamiltonian"]["status"] == "computed" and dP["comparison"]["verdict"] == "agree"
    assert "Sensitivities" in (out / "report.md").read_text()

    for bad, why in [("ends.end.force[7]", "not a key"), ("rod.stiffness", "not one number"),
                     ("solver.tol", "setting"), ("ends.end.force[0],ends.end.force[0]", "twice"), ("rod..x", "key path")]:
        rc = main(["run", str(path), "--out", str(tmp_path / "bad"), "--sensitivities", bad])
        err = capsys.readouterr().err
        assert rc == 2 and why in err and len(err.strip().splitlines()) == 1, (bad, err)
        assert not (tmp_path / "bad").exists()


def test_a_change_that_breaks_a_symmetry_is_said_to():
    """K1 of an isotropic buckled clamped-clamped rod breaks the rotation of its plane about
    the axis: the derivative is the gauge-held one, and the note says so."""
    raw = {"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                    "end": {"position": [0, 0, 0.85], "rotation": "identity"}},
           "discretisation": {"elements": 16}, "hamiltonian": {"enabled": False}}
    res = rodopt.solve(rodopt.load_scene(raw))
    e = res.sensitivities(["rod.stiffness[0]"])["rod.stiffness[0]"]
    assert e.status == "computed"
    assert any("counter-spin" in n for n in e.notes)


def test_the_routes_comparison_can_disagree():
    """Mutation: the same comparison that agrees on a cantilever disagrees once the
    variational derivative of the tip is off by 20 % (more than the allowed 5 (lambda h)^2)."""
    from rodopt.sensitivity import compare
    from rodopt.sensitivity.outputs import output_units

    raw = cantilever_3d(24)
    raw["hamiltonian"] = {"enabled": True}
    res = rodopt.solve(rodopt.load_scene(raw))
    e = res.sensitivities(["ends.end.force[0]"])["ends.end.force[0]"]
    assert e.comparison["verdict"] == "agree"
    units, scale, threshold = output_units(res.scene), 1.2, e.comparison["threshold"]
    assert compare(e.derivatives, e.hamiltonian, units, scale, threshold)["verdict"] == "agree"
    wrong = dict(e.derivatives, end_position=e.derivatives["end_position"] * 1.2)
    verdict = compare(wrong, e.hamiltonian, units, scale, threshold)
    assert verdict["verdict"] == "disagree" and verdict["relative_difference"]["end_position"] > threshold


def test_the_routes_compare_up_to_the_gauge_of_a_family_of_equilibria():
    """An isotropic rod clamped at both ends on one axis, twisted by 1 + 2 pi and buckled
    (configs/hard/04): its equilibria form a family turned about the axis with the frames
    spun back, and each route holds its own member. d/dK3 of the force and the moments then
    differed by 0.147 times the generator (a x n, a x m): 8 % at every mesh, a false
    'disagree'. The invariants agree (|n|, the energy); with the generator's multiple taken
    out the rest is the discretisation's, falling like h^2, and a derivative off by 20 % (not
    along the generator) still disagrees."""
    from rodopt.sensitivity import compare
    from rodopt.sensitivity.outputs import output_units

    rest = []
    for N in (40, 80):
        raw = {"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                        "end": {"position": [0, 0, 0.9], "rotation": {"axis": [0, 0, 1], "angle": 1 + 2 * np.pi}}},
               "discretisation": {"elements": N}, "solver": {"stability": False}}
        res = rodopt.solve(rodopt.load_scene(raw))
        e = res.sensitivities(["rod.stiffness[2]"])["rod.stiffness[2]"]
        c = e.comparison
        assert c["verdict"] == "agree", c
        assert abs(c["gauge"]["coefficients"][0]) > 0.1 and c["gauge"]["largest_difference_explained"] > 0.05
        n = res.equilibrium.force
        dn_var, dn_ham = n @ e["force"] / np.linalg.norm(n), n @ e.hamiltonian["force"] / np.linalg.norm(n)
        assert abs(dn_var - dn_ham) < c["threshold"] * abs(dn_ham)  # d|n| needs no gauge
        rest.append(c["max_relative_difference"])
    assert rest[0] / rest[1] == pytest.approx(4, rel=0.1)
    units = output_units(res.scene)
    from rodopt.scene.supports import supports_of
    from rodopt.sensitivity.symmetry import generators

    gens = generators(supports_of(res.scene), res.equilibrium)
    wrong = dict(e.derivatives, force=e.derivatives["force"] * 1.2)
    assert compare(wrong, e.hamiltonian, units, 1.0, c["threshold"], gens)["verdict"] == "disagree"
