"""A general W through everything downstream: the quadratic through the general path, stability
labels and conjugate points against theory, continuation in an energy parameter, studies."""

import shutil
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from analytic import twisted_rod_critical_moment
from scipy.optimize import brentq

import rodopt
from rodopt.constitutive import Expression
from rodopt.continuation import sweep
from rodopt.hamiltonian import system
from rodopt.hamiltonian.solve import solve_hamiltonian
from rodopt.scene import build_scene
from rodopt.stability.conjugate import conjugate_points_of
from rodopt.study.run import run_study
from rodopt.variational.elements import ORDER
from rodopt.variational.solve import solve_variational

QUADRATIC = "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2)"


def cantilever(stiffness, energy=None, elements=30, force=(1.5, 0.8, -0.6)):
    rod = {"length": 1.0, "stiffness": list(stiffness), "intrinsic_strains": [0.3, 0.0, 0.5]}
    if energy:
        rod["energy"] = {"expression": energy}
    return build_scene({"name": "q", "rod": rod, "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                                          "end": {"force": list(force)}},
                        "discretisation": {"elements": elements}})


ARRAYS = ("s", "r", "q", "u", "m", "nu")


def test_the_quadratic_written_as_an_expression_gives_bit_identical_results():
    """The general path (the expression parsed into CasADi, exact derivatives by AD, phi by
    Newton with the implicit-function derivative) reduces to the explicit quadratic exactly:
    the variational answer, its energy, iterations and stability spectrum bit for bit, and the
    Hamiltonian flow, where the units of the scaled problems (L and K0 = min K for the NLP, L
    and the mean bending stiffness for the shooting) are powers of two; otherwise the
    dimensionless form (L^2/K0) W(w/L) rounds differently from K/K0, by an ulp."""
    def same(x, y, exact, k):
        x, y = np.asarray(x), np.asarray(y)
        if exact:
            assert np.array_equal(x, y), k
        else:
            assert np.max(np.abs(x - y)) <= 1e-13 * max(1.0, np.max(np.abs(x))), k

    for stiffness, exact_units in (([1.0, 2.5, 0.7], False), ([1.0, 3.0, 0.5], True)):
        a, b = rodopt.solve(cantilever(stiffness)), rodopt.solve(cantilever(stiffness, QUADRATIC))
        va, vb = a.variational, b.variational
        assert va.converged and vb.converged and va.iterations == vb.iterations
        for k in ARRAYS:
            same(getattr(va.equilibrium, k), getattr(vb.equilibrium, k), exact_units, k)
        same(va.equilibrium.force, vb.equilibrium.force, exact_units, "force")
        same(va.equilibrium.energy, vb.equilibrium.energy, exact_units, "energy")
        same(va.stability.smallest_eigenvalues, vb.stability.smallest_eigenvalues, exact_units, "eigenvalues")
        ha, hb = a.sections["hamiltonian"].equilibrium, b.sections["hamiltonian"].equilibrium
        for k in ARRAYS:
            x, y = getattr(ha, k), getattr(hb, k)
            if exact_units:
                assert np.array_equal(x, y), k
            else:
                assert np.max(np.abs(x - y)) <= 1e-14 * max(1.0, np.max(np.abs(x))), k
        assert a.sections["cross_check"] == b.sections["cross_check"] == "agree"


def test_shooting_routes_with_a_general_W_agree():
    """The shooting with phi by Newton inside the flow: CVODES with its forward sensitivities,
    single and multiple, and rk8 with AD sensitivities, all land on the same solution."""
    scene = cantilever([1.0, 2.5, 0.7], QUADRATIC + " + 0.25*(w1**4 + w2**4 + w3**4)", 20)
    v = solve_variational(scene)
    ends = []
    for opts in (dict(integrator="cvodes"), dict(integrator="cvodes", segments=3), dict(integrator="rk8"),
                 dict(integrator="rk8", segments=2)):
        h = solve_hamiltonian(scene, v.equilibrium, **opts)
        assert h.converged and h.iterations <= 6, (opts, h.message)
        ends.append(np.r_[h.equilibrium.end_position, h.equilibrium.start_moment])
    assert np.max(np.abs(np.array(ends) - ends[0])) < 1e-10


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_the_general_law_generates_C(tmp_path):
    """What the compiled routes (rk8 compiled, solver.compiled) add for a general W: phi's
    Newton start, CasADi's fast_newton and its implicit-function derivative as generated C,
    inside the vector field of (7.159) and its Jacobian (the full rk8 library compiles the same
    pieces in its 12 stages: 30 s of compiling, too long for the suite)."""
    from rodopt import codegen

    law = Expression(QUADRATIC + " + 0.25*beta*(w1**4 + w2**4) + c*(cosh(w3) - 1)", ("beta", "c")).scaled()
    x, k, u = ca.SX.sym("x", 14), ca.SX.sym("k", law.size), ca.SX.sym("u", 3)
    f, H = system.vector_field_sx(x, k, u, law=law)
    graph = ca.Function("field", [x, k, u], [f, ca.jacobian(f, x), H])
    codegen.compile_library([graph], tmp_path / "field.so")
    compiled = ca.external("field", str(tmp_path / "field.so"))
    rng = np.random.default_rng(3)
    kv = np.array([1.0, 2.5, 0.7, 0.3, 2.0, 0.5, 1.7, 1.4])  # K, s, beta, c, length, stiffness
    for _ in range(5):
        xv = rng.normal(size=14) * 2
        uv = rng.normal(size=3)
        for a, b in zip(graph(xv, kv, uv), compiled(xv, kv, uv)):
            assert np.allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)


def twisted(angle, beta, elements=40):
    """Clamped at both ends, the far end turned by ``angle`` about the axis and free to slide
    along it, with a twist law that stiffens: W3 = K3 w3^2/2 + beta w3^4/4."""
    return {"name": "twisted", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0],
                                       "energy": {"expression": "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*beta*w3**4",
                                                  "parameters": {"beta": beta}}},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"position": [0, 0, None], "force": [0, 0, 0], "rotation": {"axis": [0, 0, 1], "angle": angle}}},
            "discretisation": {"elements": elements}, "initial_guess": {"amplitude": 0},
            "solver": {"second_opinion": "always"}}  # both stability tests, also far from a zero eigenvalue


def test_stiffening_twist_law_loses_stability_where_the_moment_reaches_the_critical_one():
    """The straight twisted rod is stable until its twisting moment M = dW/dw3 reaches
    M L/K = 8.98682 (K the bending stiffness, which the twist law leaves alone): with
    W3' = w3 + 2 w3^3 that is at the angle theta_c with theta_c + 2 theta_c^3 = 8.98682 (1.56...),
    not at 8.98682 rad as for the quadratic. Both stability tests must see it, and the first
    conjugate point s* of the state at 1.1 theta_c is where that moment is critical: s* M = x."""
    x = twisted_rod_critical_moment("clamped")
    beta = 2.0
    theta_c = brentq(lambda t: t + beta * t**3 - x, 0.1, x)
    below = rodopt.solve(build_scene(twisted(0.9 * theta_c, beta)))
    above = rodopt.solve(build_scene(twisted(1.1 * theta_c, beta)))
    for result, stable in ((below, True), (above, False)):
        st = result.variational.stability
        assert result.converged and st.stable is stable
        assert st.conjugate["applies"] and st.conjugate["agrees"], st.conjugate
        assert st.negative_eigenvalues == (0 if stable else 2)  # bending in two planes
    e = above.variational.equilibrium
    N = 40
    w3 = 2 * N * np.sin(1.1 * theta_c / (2 * N))  # the discrete twist of each element, O(h^2) from theta
    assert np.allclose(e.extras["m_mid"][:, 2], w3 + beta * w3**3, rtol=1e-9)
    M = e.m[0, 2]  # the twisting moment of the state integrated
    test = conjugate_points_of(build_scene(twisted(1.1 * theta_c, beta)), e)
    assert test.points[0]["s"] * M == pytest.approx(x, rel=1e-7)


def test_continuation_in_an_energy_parameter_follows_the_exact_moment():
    """The arc of the clamped end turned by theta about d1 (tests/test_hyperelastic_arc.py) has
    m1 = K1 w + beta w^3 at w = theta/L for every beta: the branch in beta is a straight line,
    and its derivatives in beta are known."""
    theta = 1.0
    mapping = {"name": "arc", "rod": {"length": 1.0, "stiffness": [1.0, 3.0, 2.0],
                                      "energy": {"expression": QUADRATIC + " + 0.25*beta*w1**4", "parameters": {"beta": 0.5}}},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                        "end": {"rotation": {"axis": [1, 0, 0], "angle": theta}}},
               "discretisation": {"elements": 20}}
    result = sweep(build_scene(mapping), param="rod.energy.parameters.beta", to=3.0, steps=4, method="arclength")
    assert result.completed, result.message
    assert len(result.rows) >= 4  # the step doubles along the straight branch: 0.625, 1.25, then the end
    h = 1.0 / 20
    w = 2 / h * np.sin(theta * h / 2)  # the discrete strain of the arc
    for row in result.rows:
        assert row["stable"]
        assert row["start_moment_x"] == pytest.approx(w + row["parameter"] * w**3, rel=(theta * h) ** 2)
    # and the sensitivities: dm1/dbeta = w^3, dE/dbeta = L w^4/4 (the element energy exactly;
    # the node moments of the discrete Legendre transform to O(h^2))
    res = rodopt.solve(build_scene(mapping))
    d = res.sensitivities(["rod.energy.parameters.beta"])["rod.energy.parameters.beta"]
    assert d["start_moment"] == pytest.approx([w**3, 0, 0], rel=(theta * h) ** 2, abs=1e-9)
    assert d["energy"] == pytest.approx(w**4 / 4, rel=1e-7)


def test_study_of_a_general_W_fits_the_declared_orders():
    scene = cantilever([1.0, 2.5, 0.7], QUADRATIC + " + 0.25*(w1**4 + w2**4 + w3**4)", 20)
    s = run_study(scene, elements=(10, 20, 40), repeats=1)
    assert s.reference_source == "hamiltonian"
    for name in ("position", "moment"):
        assert s.orders[name]["variational"]["fitted"] == pytest.approx(ORDER, abs=0.15), name


def test_a_coupling_can_be_followed_by_its_key_path():
    """rod.stiffness[0][2] sets K13 and K31 (the matrix stays symmetric), and a stiffness given as a
    matrix keeps its form at zero coupling: the sweep from 0 keeps one problem layout. Turning the
    free end of a rod clamped at s = 0 about d1 bends it; the coupling K13 then twists it too."""
    mapping = {"name": "coupling", "rod": {"length": 1.0, "stiffness": [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.8]]},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                        "end": {"rotation": {"axis": [1, 0, 0], "angle": 0.5}}},
               "discretisation": {"elements": 10}, "solver": {"stability": False}}
    scene = build_scene(mapping)
    M = scene.replace("rod.stiffness[0][2]", 0.3).rod.stiffness.matrices()[0]
    assert M[0, 2] == M[2, 0] == 0.3
    result = sweep(scene, param="rod.stiffness[0][2]", to=0.3, steps=2, method="arclength")
    assert result.completed, result.message
    # uncoupled: the arc, m along d1 only; coupled, m = K u has a twisting part m3 = K13 u1 + K33 u3
    # that the clamps hold (a uniform arc would need u along an eigenvector of K)
    assert abs(result.rows[0]["start_moment_z"]) < 1e-9
    assert abs(result.rows[-1]["start_moment_z"]) > 1e-3


def test_a_shooting_whose_phi_misses_the_moments_is_not_converged(monkeypatch):
    """The check of phi along the Hamiltonian solution can fail: with its tolerance below the
    residual phi reaches (rounding), the same converged shooting is reported inverse_failed."""
    from rodopt.hamiltonian import solve as hs

    scene = cantilever([1.0, 2.5, 0.7], QUADRATIC + " + 0.25*(w1**4 + w2**4 + w3**4)", 10)
    v = solve_variational(scene)
    assert solve_hamiltonian(scene, v.equilibrium).converged
    monkeypatch.setattr(hs, "INVERSE_TOL", 0.0)
    h = solve_hamiltonian(scene, v.equilibrium)
    assert not h.converged and h.status == "inverse_failed" and "(7.150)" in h.message
    # a quadratic's phi is explicit: nothing to miss
    q = cantilever([1.0, 2.5, 0.7], None, 10)
    assert solve_hamiltonian(q, solve_variational(q).equilibrium).converged


def test_the_report_and_result_json_state_the_energy_used(tmp_path):
    from rodopt.cli.run import write_artifacts
    from rodopt.io.rundir import staged, write_result

    energy = QUADRATIC + " + 0.25*beta*(w1**4 + w2**4)"
    scene = build_scene({"name": "strip", "rod": {"length": 0.3, "section": {"shape": "rectangle", "width": 0.02,
                                                                          "thickness": 0.0005},
                                                  "material": {"youngs_modulus": 2.0e11, "shear_modulus": 8.0e10},
                                                  "energy": {"expression": energy, "parameters": {"beta": 1e-4}}},
                         "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0, 0.1, 0]}},
                         "discretisation": {"elements": 20}, "solver": {"stability": False}})
    result = rodopt.solve(scene)
    with staged(tmp_path / "r") as stage:
        write_result(stage, result)
        write_artifacts(stage, result, SimpleNamespace(render=False))
    md = (tmp_path / "r" / "report.md").read_text()
    assert f"Strain energy: expression: W = {energy}, parameters beta = 0.0001." in md
    d = result.to_dict()
    assert d["constitutive"] == {"kind": "expression", "law": f"expression: W = {energy}", "expression": energy,
                                 "parameters": {"beta": 1e-4}}
    # the section's K = (E I1, E I2, G J) are the expression's K1, K2, K3; its stresses M c/I
    # are linear elasticity's, which this W is not
    assert "stresses" in result.summary["not_applicable"] and "rod.energy" in result.summary["not_applicable"]["stresses"]
