"""Unit-free convergence: one physical scene written in any consistent units is one problem.

The NLP is solved in the scene's scales (lengths by L, stiffness by K0 = min K, forces by
K0/L^2, moments by K0/L: rodopt.scene.scales), so a scene in m and N, in mm and N, in nm and
pN, or with every base unit scaled by 1e6 (um and uN) must take the same Ipopt iterations,
reach the same status and give the same dimensionless answer. Before the scaling, the steel
strip below ended "Search_Direction_Becomes_Too_Small" (exit 3) in mm and in um.
"""

import copy
import math

import numpy as np
import pytest

import rodopt
from rodopt.scene import SceneError, build_scene
from rodopt.scene.scales import DIMENSIONLESS, MAX_SCALE, MIN_SCALE, scales_of
from rodopt.variational.solve import solve_variational

# (length unit, force unit) as multiples of (m, N): the numbers of a scene are multiplied by these
UNITS = {"m N": (1.0, 1.0), "mm N": (1e3, 1.0), "nm pN": (1e9, 1e12), "x1e6 (um uN)": (1e6, 1e6)}

STRIP = {  # the steel strip: 0.3 m, K = [0.0417, 66.7, 0.0656] N m^2, 2 N at the tip
    "name": "steel-strip",
    "rod": {"length": 0.3, "stiffness": [0.0417, 66.7, 0.0656]},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
             "end": {"force": [2 / math.sqrt(2), 2 / math.sqrt(2), 0.0]}},  # between d1 and d2: failed in mm
    "discretisation": {"elements": 40},
}
TWISTED = {  # clamped at both ends, pushed to 70 % and twisted half a turn (the default scene)
    "name": "buckled-twisted",
    "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 0.7]},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
             "end": {"position": [0, 0, 0.7], "rotation": {"axis": [0, 0, 1], "angle": math.pi}}},
    "discretisation": {"elements": 40},
}
TAPERED = {  # stiffness and intrinsic-strain tables in s, oblique dead load, a held end height
    "name": "tapered",
    "rod": {"length": 2.0,
            "stiffness": {"s": [0.0, 1.0, 1.0, 2.0], "values": [[4.0, 1.0, 2.0], [2.5, 0.6, 1.2], [1.5, 0.5, 1.0],
                                                                  [1.0, 0.25, 0.5]]},
            "intrinsic_strains": {"s": [0.0, 2.0], "values": [[0.2, 0.0, 0.3], [0.0, 0.1, 0.0]]}},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
             "end": {"position": [None, None, 1.5], "force": [0.3, 0.4, 0.0]}},
    "discretisation": {"elements": 40},
}


def in_units(mapping: dict, a: float, b: float) -> dict:
    """The scene with lengths in units 1/a of the original's and forces in 1/b: every length
    times a, force times b, stiffness (force length^2) times b a^2, strain times 1/a."""
    m = copy.deepcopy(mapping)
    rod = m["rod"]
    rod["length"] *= a

    def field(f, factor):
        if isinstance(f, dict):
            return {"s": [s * a for s in f["s"]], "values": [[v * factor for v in row] for row in f["values"]]}
        return [v * factor for v in f]

    rod["stiffness"] = field(rod["stiffness"], b * a * a)
    if "intrinsic_strains" in rod:
        rod["intrinsic_strains"] = field(rod["intrinsic_strains"], 1.0 / a)
    for end in m["ends"].values():
        if "position" in end:
            end["position"] = [None if x is None else x * a for x in end["position"]]
        if "force" in end:
            end["force"] = [f * b for f in end["force"]]
    return m


def answer(scene, eq) -> np.ndarray:
    """Everything a user reads, divided by the scene's scales."""
    sc = scales_of(scene.rod)
    return np.concatenate([eq.force / sc.force, eq.start_moment / sc.moment, eq.end_moment / sc.moment,
                           eq.end_position / sc.length, eq.end_quaternion, [eq.energy / sc.energy],
                           (eq.r / sc.length).ravel(), (eq.m / sc.moment).ravel(), (eq.u * sc.length).ravel()])


@pytest.mark.parametrize("mapping", [STRIP, TWISTED, TAPERED], ids=lambda m: m["name"])
def test_the_same_scene_in_four_unit_systems_is_the_same_problem(mapping):
    results = {}
    for name, (a, b) in UNITS.items():
        scene = build_scene(in_units(mapping, a, b))
        results[name] = (scene, solve_variational(scene))
    statuses = {name: r.status for name, (_, r) in results.items()}
    iterations = {name: r.iterations for name, (_, r) in results.items()}
    assert set(statuses.values()) == {"Solve_Succeeded"}, statuses
    assert len(set(iterations.values())) == 1, iterations
    ref_scene, ref = results["m N"]
    A = answer(ref_scene, ref.equilibrium)
    for name, (scene, r) in results.items():
        B = answer(scene, r.equilibrium)
        assert np.max(np.abs(B - A) / np.maximum(1.0, np.abs(A))) < 1e-9, name


def test_stability_eigenvalues_scale_as_stiffness_over_length_squared():
    """The second variation is computed in the scaled problem; its eigenvalues come back in
    the scene's units (K/L^2), the same dimensionless numbers in every unit system."""
    out = []
    for a, b in UNITS.values():
        scene = build_scene({**in_units(TWISTED, a, b), "hamiltonian": {"enabled": False}})
        r = rodopt.solve(scene).variational
        sc = scales_of(scene.rod)
        out.append((r.stability.negative_eigenvalues, np.array(r.stability.smallest_eigenvalues) / sc.force))
    assert len({k for k, _ in out}) == 1
    for _, vals in out[1:]:
        assert np.allclose(vals, out[0][1], rtol=1e-8, atol=1e-9)


def test_the_strip_that_failed_in_millimetres_converges_like_the_si_one():
    """The issue's numbers: in mm and N (K in N mm^2) the strip ended
    Search_Direction_Becomes_Too_Small with its last iterate right; now it converges, in the
    same iterations, to the same tip position in metres."""
    si = solve_variational(build_scene(STRIP))
    mm = solve_variational(build_scene(in_units(STRIP, 1e3, 1.0)))
    assert si.converged and mm.converged and si.iterations == mm.iterations
    assert np.allclose(mm.equilibrium.end_position / 1e3, si.equilibrium.end_position, rtol=1e-12, atol=1e-14)
    # the tip moves mostly along d2 (bending about d1, the weak axis, K1 = 0.0417)
    tip = si.equilibrium.end_position
    assert tip[1] > 0.15 and 0 < tip[0] < 0.05


def test_ipopt_acceptable_level_is_an_answer_where_it_meets_the_tolerance_asked_for():
    """Ipopt's own tol pushed out of reach (1e-20): it ends at its acceptable level; the first-
    order residual reached is measured against solver.tol and, meeting it, is the answer."""
    scene = build_scene({**STRIP, "solver": {"tol": 1e-8, "ipopt": {"tol": 1e-20, "acceptable_iter": 2}},
                         "hamiltonian": {"enabled": False}})
    r = rodopt.solve(scene).variational
    assert r.solver_status == "Solved_To_Acceptable_Level"
    assert r.converged and r.optimality["reached"] <= 1e-8 == r.optimality["requested"]
    assert "first-order conditions met to" in r.message
    exact = solve_variational(build_scene(STRIP))  # Ipopt to its default tol, Solve_Succeeded
    assert np.allclose(r.equilibrium.end_position, exact.equilibrium.end_position, rtol=0, atol=1e-9)


def test_an_unreachable_tolerance_is_a_failure_that_says_what_was_reached():
    scene = build_scene({**STRIP, "solver": {"tol": 1e-19, "ipopt": {"acceptable_iter": 2}},
                         "hamiltonian": {"enabled": False}})
    r = rodopt.solve(scene).variational
    assert r.status == "Solved_To_Acceptable_Level" and not r.converged
    assert r.optimality["requested"] == 1e-19 and r.optimality["reached"] > 1e-19
    assert "solver.tol asks 1e-19" in r.message


# -- magnitudes ---------------------------------------------------------------------------------


def cantilever_in(a: float, b: float) -> dict:
    """A cantilever of P L^2/K = 2 in units where lengths are times a and forces times b."""
    return in_units({"name": "cantilever", "rod": {"length": 1.0, "stiffness": [1.0, 1.3, 0.7]},
                     "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [2.0, 0, 0]}},
                     "discretisation": {"elements": 30}, "hamiltonian": {"enabled": False}}, a, b)


@pytest.mark.parametrize("a, b", [(1e-300, 1e-300), (1e200, 1.0), (1e-150, 1.0), (1.0, 1e150)])
def test_scales_beyond_double_precision_are_refused_in_one_line(a, b):
    """length 1e-300 (with matching stiffness) raised ZeroDivisionError, 1e200 overflowed: both
    are refused before any solve, naming the key and saying what to do."""
    mapping = {"name": "c", "rod": {"length": a, "stiffness": [b, b, b]},
               "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [b / a, 0, 0]}}}
    with pytest.raises(SceneError) as err:
        build_scene(mapping)
    text = str(err.value)
    assert "\n" not in text and text.startswith("rod.") and "other units" in text


def test_dimensionless_loads_beyond_what_double_precision_resolves_are_refused():
    m = cantilever_in(1.0, 1.0)
    m["ends"]["end"]["force"] = [2 * DIMENSIONLESS, 0, 0]
    with pytest.raises(SceneError, match=r"ends\.end\.force: the load F L\^2/K"):
        build_scene(m)


@pytest.mark.parametrize("a, b", [(1e-45, 1e40), (1e45, 1e-60), (1e-90, 1e90)])
def test_extreme_but_representable_units_solve_to_the_same_answer(a, b):
    ref_scene = build_scene(cantilever_in(1.0, 1.0))
    ref = solve_variational(ref_scene)
    scene = build_scene(cantilever_in(a, b))
    r = solve_variational(scene)
    assert r.converged and r.iterations == ref.iterations
    A, B = answer(ref_scene, ref.equilibrium), answer(scene, r.equilibrium)
    assert np.all(np.isfinite(B)) and np.max(np.abs(B - A) / np.maximum(1.0, np.abs(A))) < 1e-9


def test_the_scales_and_their_range():
    sc = scales_of(build_scene(TAPERED).rod)
    assert sc.length == 2.0 and sc.stiffness == 0.25  # K0 = min K over the whole table
    assert sc.moment == 0.125 and sc.force == 0.0625
    assert np.array_equal(sc.state(), np.r_[[2.0] * 3, [1.0] * 4, [0.0625] * 3, [0.125] * 4])
    # the range is what keeps any product of two scales finite and normal
    assert MIN_SCALE**2 > np.finfo(float).tiny and MAX_SCALE**2 < np.finfo(float).max


def test_the_conjugate_point_test_integrates_in_the_scales():
    """The Jacobi fields were integrated with one absolute tolerance in the scene's units: a rod
    of 1e50 took minutes. Now the tolerances follow the scales, and the test gives the same
    answer in any units, with s* in them:
    the straight cantilever column under 1.3 times its critical load has its first
    conjugate point where a column of that length would be critical, s* sqrt(P/K) = pi/2."""
    from rodopt.stability.conjugate import conjugate_points_of

    P = 1.3 * math.pi**2 / 4
    column = {"name": "column", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0, 0, -P]}},
              "discretisation": {"elements": 20}, "initial_guess": {"amplitude": 0}}  # the straight state
    for a, b in [(1.0, 1.0), (1e50, 1e-70), (1e-40, 1e30)]:
        scene = build_scene(in_units(column, a, b))
        test = conjugate_points_of(scene, solve_variational(scene).equilibrium)
        assert test.applies and test.count == 2  # bending in x and in y
        assert test.points[0]["s"] / a == pytest.approx(math.pi / 2 / math.sqrt(P), rel=1e-8)


def test_the_default_tolerance_yields_to_the_rounding_floor_of_stiff_ratios():
    """With K0 = min K the strains' rounding error eps/h becomes a residual 1e-15 N K_max/K_min
    (5.2e-9 on the issue's 20,000-element strip, K2/K1 = 1600): where Ipopt stops at its
    acceptable level within that floor, the default tol is met as far as the mesh allows and
    the point is the answer; a solver.tol the user asked for is kept (Newton goes on)."""
    from dataclasses import replace as dc_replace

    from rodopt.variational.kkt import polish

    base = {"name": "ribbon", "rod": {"length": 1.0, "stiffness": [1e-3, 1e3, 1.0]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [5e-4, 5e-4, 0]}},
            "discretisation": {"elements": 40}}
    scene = build_scene(base)
    exact = solve_variational(scene)
    rng = np.random.default_rng(0)
    # multipliers off by 1e-8: a residual J^T dlam of ~1e-8 (x itself cannot be moved by less than the
    # stiff direction's rounding: the floor here is 4e-7)
    lam = exact.lam_g + 1e-8 * rng.standard_normal(exact.lam_g.shape)
    stopped = dc_replace(exact, lam_g=lam, status="Solved_To_Acceptable_Level", converged=False)
    r = polish(scene, stopped)
    assert r.converged and 1e-10 < r.optimality["reached"] <= r.optimality["rounding_floor"] == pytest.approx(4e-7)
    assert "at the rounding floor of 40 elements" in r.message
    assert np.allclose(r.equilibrium.end_position, exact.equilibrium.end_position, atol=1e-7)
    asked = build_scene({**base, "solver": {"tol": 1e-10}})
    r = polish(asked, stopped)
    assert r.converged and r.optimality["final"] <= 1e-10 and "Newton iterations" in r.message
