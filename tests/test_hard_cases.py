"""The hard-case suite (configs/hard/): each scene converges or fails honestly, and its
number is pinned against theory where theory exists."""

from pathlib import Path

import numpy as np
import pytest
from analytic import elastica_clamped_clamped

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.variational.solve import solve_variational

HARD = Path(__file__).resolve().parents[1] / "configs" / "hard"


def run(name, *, stable=None, negative=0, zero_modes=(), **replace):
    """The whole pipeline on a hard scene: converged, the Hamiltonian cross-check agreeing,
    and the stability label expected (None: not checked); returns (scene, the Result)."""
    scene = rodopt.load_scene(HARD / f"{name}.yaml")
    for path, value in replace.items():
        scene = scene.replace(path, value)
    result = rodopt.solve(scene)
    r = result.variational
    assert r.converged, f"{name}: {r.message}"
    assert result.sections["hamiltonian"].converged, result.sections["hamiltonian"].message
    assert result.sections["cross_check"] == "agree", result.sections["comparison"]["agreement"]
    assert result.status == "converged" and result.answer.source == "hamiltonian", result.why
    if stable is not None:
        st = r.stability
        assert (st.stable, st.negative_eigenvalues) == (stable, negative), st.to_dict()
        assert sorted(z["symmetry"] for z in st.zero_modes) == sorted(zero_modes)
        if st.conjugate and st.conjugate.get("applies"):
            assert st.conjugate["agrees"], st.conjugate
    return scene, result


def solve(name, **kwargs):
    """``run``, returning (scene, the variational result)."""
    scene, result = run(name, **kwargs)
    return scene, result.variational


def test_every_hard_scene_states_what_makes_it_hard():
    for path in HARD.glob("*.yaml"):
        text = path.read_text()
        assert "# HARD:" in text and "# RIGHT OUTCOME:" in text, path.name


def test_01_nearly_straight_enormous_tension():
    scene, r = solve("01-nearly-straight-tension", stable=True, zero_modes=["rigid rotation"])
    e = r.equilibrium
    kappa0, K, L = np.pi, 1.0, 1.0
    lam = (kappa0**2 * L / (2 * 1e-6)) ** (1 / 3)  # small-deflection theory: excess length 1e-6
    assert e.force[2] == pytest.approx(lam**2 * K, rel=3 * (kappa0 / lam) ** 2)
    assert np.max(np.hypot(e.r[:, 0], e.r[:, 1])) < 1.5 * kappa0 / lam**2
    assert [g["symmetry"] for g in r.gauges] == ["rigid rotation"]


def test_02_long_rod_strong_tension_boundary_layer():
    scene, r = solve("02-long-rod-strong-tension", stable=True)
    e = r.equilibrium
    lam, a = 50.0, 0.5
    h_end = scene.rod.length / scene.discretisation.elements * (1 - scene.discretisation.grading)
    tol = 4 * (lam * h_end) ** 2
    assert np.linalg.norm(e.end_moment) == pytest.approx(2 * lam * np.sin(a / 2), rel=tol)
    assert e.end_position[1] == pytest.approx(-2 / lam * np.sin(a / 2), rel=tol)
    assert e.end_position[2] == pytest.approx(1 - 2 / lam * (1 - np.cos(a / 2)), abs=tol / lam)


def test_04_same_frame_by_a_and_a_plus_2pi_are_distinct():
    _, ra = solve("04-same-frame-a", stable=True, zero_modes=["counter-spin"])
    _, rb = solve("04-same-frame-a-plus-2pi", stable=True, zero_modes=["counter-spin"])
    a, b = ra.equilibrium, rb.equilibrium
    assert np.allclose(quat.directors(a.q[-1]), quat.directors(b.q[-1]), atol=1e-12)
    assert np.allclose(a.q[-1], -b.q[-1], atol=1e-12)
    assert abs(a.energy - b.energy) > 1.0
    assert np.linalg.norm(a.force - b.force) > 1.0


@pytest.mark.parametrize("name, D, negative", [("05-ends-touching", 0.0, 1), ("05-past-touching", -0.3, 2)])
def test_05_compression_to_and_past_touching(name, D, negative):
    scene, r = solve(name, stable=False, negative=negative, zero_modes=["counter-spin"])
    exact = elastica_clamped_clamped(D)
    N = scene.discretisation.elements
    assert -r.equilibrium.force[2] == pytest.approx(exact["P"], rel=exact["P"] / N**2)
    assert np.max(np.abs(r.equilibrium.r - exact["shape"](r.equilibrium.s))) < exact["P"] / N**2


def converges_to_the_shooting_solution(scene, result, measures=("start_moment", "end_moment", "force", "end_position")):
    """No closed form: the variational solutions on N/2 and N converge at order 2 towards the
    Hamiltonian one (an independent solution of 7.159), which only the continuous solution
    can make happen (the discrete balance m(0) = (r(L) - r(0)) x n holds at any stationary
    point of the discrete energy, right or wrong)."""
    from rodopt.answer.values import values_of

    exact = values_of(result.sections["hamiltonian"].equilibrium)
    fine = values_of(result.equilibrium)
    half = values_of(solve_variational(scene.with_elements(scene.discretisation.elements // 2),
                                       guess=result.equilibrium.q).equilibrium)
    checked = 0
    for m in measures:
        e_half, e_fine = np.linalg.norm(half[m] - exact[m]), np.linalg.norm(fine[m] - exact[m])
        if e_half < 1e-9 * max(1.0, np.linalg.norm(exact[m])):
            continue  # exact on both meshes (a prescribed value)
        assert e_half / e_fine == pytest.approx(4, rel=0.15), (m, e_half, e_fine)
        checked += 1
    assert checked >= 2


def test_06_ribbon_converges_at_order_two_to_the_shooting_solution():
    scene, result = run("06-ribbon", stable=True)
    converges_to_the_shooting_solution(scene, result)


def test_07_intrinsic_turns_converge_at_order_two_to_the_shooting_solution():
    scene, result = run("07-intrinsic-turns", stable=True)
    assert np.max(np.abs(result.equilibrium.m[-1])) < 1e-8  # the free end: m(L) = 0 (a natural boundary condition)
    converges_to_the_shooting_solution(scene, result, ("start_moment", "end_position", "end_quaternion"))


def test_08_jumps_keep_second_order():
    solve("08-jumps", stable=True)
    tips = [solve_variational(rodopt.load_scene(HARD / "08-jumps.yaml").with_elements(N)).equilibrium.end_position
            for N in (100, 200, 400)]
    ratio = np.linalg.norm(tips[0] - tips[1]) / np.linalg.norm(tips[1] - tips[2])
    assert ratio == pytest.approx(4, rel=0.1)


def test_09_hundred_thousand_elements():
    scene, r = solve("09-100k-elements", stable=True, zero_modes=["counter-spin"])
    coarse = solve_variational(scene.with_elements(200))
    assert coarse.converged
    # the 200-element force differs from the fine one by its O(h^2) error
    diff = np.linalg.norm(coarse.equilibrium.force - r.equilibrium.force) / np.linalg.norm(r.equilibrium.force)
    assert 1e-7 < diff < 20 / 200**2


@pytest.mark.parametrize("name, stable, negative", [("10-below-buckling", True, 0), ("10-above-buckling", False, 2)])
def test_10_straight_state_near_threshold(name, stable, negative):
    # above the threshold the straight state is reached from a straight start (amplitude 0);
    # the default start there is the buckled column (below)
    _, r = solve(name, stable=stable, negative=negative, **({"initial_guess.amplitude": 0.0} if negative else {}))
    e = r.equilibrium
    assert np.allclose(e.r[:, :2], 0, atol=1e-12) and e.energy < 1e-20


def test_10_above_the_threshold_the_default_start_is_the_buckled_column():
    """The column a laboratory sees: the first-mode elastica, stable, its end distance that
    of the closed form (the middle half, between the points where theta' = 0, is a
    pinned-pinned elastica of length L/2 spanning D/2), to O(h^2)."""
    from rodopt.references import elastica_pinned_pinned

    scene, r = solve("10-above-buckling", stable=True, zero_modes=["counter-spin"])
    assert r.guess["buckled"] == "clamped-clamped"
    P, N = 39.8732, scene.discretisation.elements
    D = float(r.equilibrium.end_position[2])
    assert 0.9 < D < 1.0 - 1e-3 and np.max(np.abs(r.equilibrium.r[:, 0])) > 0.02
    assert abs(elastica_pinned_pinned(D / 2, L=0.5)["P"] - P) / P < 0.3 * P / N**2


def test_03_twisted_until_it_loops(tmp_path):
    """Continuation in the end angle: the straight branch loses stability, the sweep switches
    to the looped branch and follows it through its folds until it closes on itself."""
    from rodopt.continuation import sweep

    # a filament of radius L/100 (the radius changes nothing in the solve, only what is reported)
    scene = rodopt.load_scene(HARD / "03-twisted-loops.yaml").with_elements(40).replace("rod.radius", 0.01)
    result = sweep(scene)
    assert result.completed and result.status == "closed", result.message
    kinds = [b["kind"] for b in result.bifurcations]
    first = next(b for b in result.bifurcations if b["kind"] == "bifurcation")
    # the straight twisted rod under a small tension: above the tensionless 8.98682, h^2 close
    assert 8.98682 < first["parameter"] < 9.3
    assert kinds.count("fold") >= 2
    looped = [p for p in result.points if p.branch == 1]
    assert any(p.result.stability.stable for p in looped) and any(not p.result.stability.stable for p in looped)
    assert all(p.result.converged for p in result.points)
    # no contact is modelled: on the looped branch the rod passes through itself, also where
    # it is labelled stable, and every such row says so (checked by a dense search on a subset)
    from test_self_intersection import flags_agree_with_the_geometry

    subset = [(row, p.result.equilibrium.s, p.result.equilibrium.r) for row, p in zip(result.rows, result.points)][::12]
    flagged, through = flags_agree_with_the_geometry(subset, 0.01, samples=1000)
    assert [r["index"] for r in flagged] == [r["index"] for r in through] and len(flagged) >= 5
    hit = [r for r in result.rows if r["self_intersects"]]
    assert all(r["branch"] == 1 for r in hit) and sum(r["stable"] for r in hit) >= 0.5 * len(hit)
    folds = [b for b in result.bifurcations if b["kind"] == "fold"]
    assert sum("image_of" not in b for b in folds) * 2 <= len(folds)  # each fold met again as its image
