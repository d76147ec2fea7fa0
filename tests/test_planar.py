"""The planar model: the restriction of (7.137) to one plane gives the spatial model's answer,
and its stability label still sees the out-of-plane modes (lateral-torsional buckling)."""

import numpy as np
import pytest
from conftest import clamped_clamped, pinned_pinned

import rodopt
from rodopt.planar import planar_setup, solve_planar
from rodopt.planar.spatial import hessian_blocks
from rodopt.scene import build_scene
from rodopt.stability import stability_of
from rodopt.stability.reduced import node_weights, reduced_from_blocks, reduced_hessian
from rodopt.variational.solve import problem_for, solve_variational


def cantilever(P=3.0, K=(1.0, 1.0, 1.0), elements=60, uhat=(0.0, 0.0, 0.0), **extra):
    return {"rod": {"length": 1.0, "stiffness": list(K), "intrinsic_strains": list(uhat)},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [P, 0, 0]}},
            "discretisation": {"elements": elements}, **extra}


def spatial(scene):
    """The spatial model's answer, finished by Newton on its first-order conditions so that it
    is exact to rounding (Ipopt's tol leaves ~1e-10)."""
    from rodopt.variational.kkt import KKTSystem, newton
    from rodopt.variational.solve import setup_of
    from rodopt.variational.solve import result_at

    result = solve_variational(scene)
    assert result.converged, result.message
    setup = setup_of(scene, result)
    nr = newton(KKTSystem.of(setup.problem), result.x, result.lam_g, result.p, tol=1e-14, gauges=result.gauges)
    F, _ = KKTSystem.of(setup.problem).residual(nr.x, nr.lam, result.p)
    assert np.max(np.abs(F)) < 1e-12, np.max(np.abs(F))  # rounding: the last Newton steps change nothing
    return result_at(scene, setup, nr.x, nr.lam, status="reference", converged=True, iterations=0, seconds=0.0)


PLANAR_SCENES = {
    "cantilever alpha = 3": cantilever(3.0),
    "tapered anisotropic cantilever": {**cantilever(2.0, elements=50),
                                        "rod": {"length": 1.0, "stiffness": {"s": [0, 1], "values": [[3.0, 2.0, 1.0],
                                                                                                  [1.0, 0.5, 0.7]]}}},
    "intrinsically curved cantilever": cantilever(-1.5, uhat=(0.0, 2.0, 0.0)),
    "clamped elastica": clamped_clamped(0.7, elements=60),
    "pinned elastica": pinned_pinned(0.8, elements=60),
    "heavy cantilever (gravity and a tip force)": {
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": {"axis": [0, 1, 0], "angle": 1.5707963267948966}},
                 "end": {"force": [0, 0, -1.0]}},
        "loads": {"gravity": {"weight_per_length": 3.0, "direction": [0, 0, -1]}},
        "discretisation": {"elements": 60}},
}


@pytest.mark.parametrize("name", list(PLANAR_SCENES))
def test_planar_and_spatial_models_give_the_same_answer_to_1e_12(name):
    scene = build_scene(PLANAR_SCENES[name])
    planar = solve_planar(scene)
    assert planar is not None and planar.converged, planar and planar.message
    full = spatial(scene)
    a, b = planar.equilibrium, full.equilibrium
    L, K0 = scene.rod.length, 3.0
    assert np.max(np.abs(a.r - b.r)) < 1e-12 * L
    assert np.max(np.abs(a.directors[..., 2] - b.directors[..., 2])) < 1e-12  # d3, whatever the spin gauge
    assert np.max(np.abs(a.moment_fixed - b.moment_fixed)) < 1e-12 * K0 / L
    assert np.max(np.abs(a.force - b.force)) < 1e-12 * max(1.0, np.linalg.norm(b.force))
    assert abs(a.energy - b.energy) < 1e-12 * max(1.0, b.energy)
    if scene.ends.start.clamped:  # frames are gauge-free: the same to rounding
        assert np.max(np.abs(a.q - b.q)) < 1e-12
    # the embedding is a critical point of the spatial discretisation: its KKT residual vanishes
    from rodopt.variational.kkt import KKTSystem

    problem, _ = problem_for(planar.layout)
    F, _ = KKTSystem.of(problem).residual(planar.x, planar.lam_g, planar.p)
    assert np.max(np.abs(F)) < 1e-11 * K0


def test_planar_results_say_so_and_the_model_can_be_chosen():
    scene = build_scene(cantilever(3.0, elements=40))
    result = rodopt.solve(scene)
    d = result.to_dict()["variational"]
    assert d["model"] == "planar" and d["planar"]["plane"]["normal"] == [0.0, 1.0, 0.0]
    assert d["planar"]["plane"]["bending_axis"] == "d2"
    forced = rodopt.solve(scene.replace("solver.model", "spatial")).to_dict()["variational"]
    assert forced["model"] == "spatial"
    assert np.allclose(forced["end_position"], d["end_position"], atol=1e-9)
    twisted = rodopt.load_scene("configs/twisted-clamped.yaml")
    plane, why, *_ = planar_setup(twisted)
    assert plane is None and "twist" in why
    assert rodopt.solve(twisted.with_elements(30)).to_dict()["variational"]["model"] == "spatial"
    with pytest.raises(rodopt.SceneError) as e:
        rodopt.solve(twisted.replace("solver.model", "planar"))
    assert e.value.path == "solver.model" and "not planar" in e.value.message
    out_of_plane = build_scene({**cantilever(3.0, elements=20), "ends": {
        "start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [3.0, 1.0, 0]}}})
    assert planar_setup(out_of_plane)[0] is None


def test_the_numpy_second_variation_is_casadis():
    """The spatial Hessian the planar label is computed on (rodopt.planar.spatial, numpy) is
    the one CasADi differentiates from the element energy, at the planar solution."""
    for mapping in (PLANAR_SCENES["tapered anisotropic cantilever"], PLANAR_SCENES["clamped elastica"]):
        scene = build_scene(mapping)
        r = solve_planar(scene)
        problem, _ = problem_for(r.layout)
        A = reduced_hessian(problem, r.x, r.p, r.lam_g)
        D, U, Jc = hessian_blocks(r)
        h = np.asarray(r.p[problem.params.offsets["h"]])
        B = reduced_from_blocks(D, U, Jc, r.equilibrium.q[r.layout.free_nodes], node_weights(h)[r.layout.free_nodes])
        assert abs(A.A - B.A).max() < 1e-13 * abs(A.A).max()
        assert A.C.shape == B.C.shape and np.max(np.abs(A.C - B.C), initial=0.0) < 1e-14


def _lowest(P, N, K2):
    r = solve_planar(build_scene(cantilever(P, K=(1.0, K2, 1.0), elements=N)))
    assert r.converged, r.message
    return min(stability_of(r).smallest_eigenvalues)


def test_a_strip_loaded_in_its_stiff_plane_buckles_sideways_at_prandtls_load():
    """A cantilever strip (weak bending B = K1 = 1, torsion C = K3 = 1, stiff K2 = 10^4) with a
    tip load P in its stiff plane: the planar model solves the in-plane bending, and the label
    on the 3-D second variation finds lateral-torsional buckling at Prandtl's (Michell's) load
    P_cr = 4.0126 sqrt(B C)/L^2 (small in-plane deflection; the finite K2 raises it by the
    factor 1/(1 - B/K2)^(1/2) (1 - C/K2)^(1/2) to first order). Located by bisection of the
    lowest eigenvalue at N = 20, 40, Richardson-extrapolated (order 2)."""
    from scipy.optimize import brentq

    K2 = 1e4
    found = [brentq(lambda P: _lowest(P, N, K2), 3.5, 4.5, xtol=1e-9) for N in (20, 40)]
    extrapolated = (4 * found[1] - found[0]) / 3
    exact = 4.0126 / np.sqrt((1 - 1 / K2) * (1 - 1 / K2))
    assert extrapolated == pytest.approx(exact, rel=2e-4)
    assert found[0] > found[1] > extrapolated  # the discrete load converges from above, as h^2
    below = rodopt.solve(build_scene(cantilever(0.9 * 4.0126, K=(1.0, K2, 1.0), elements=30)))
    above = rodopt.solve(build_scene(cantilever(1.1 * 4.0126, K=(1.0, K2, 1.0), elements=30)))
    assert below.variational.model == above.variational.model == "planar"
    assert below.variational.stability.stable
    st = above.variational.stability
    assert not st.stable and st.negative_eigenvalues == 1
    mode = st.vectors[:, 0].reshape(-1, 3)  # theta~ per free node: the mode twists and bends sideways
    assert np.max(np.abs(mode[:, 0])) > 0.1 and np.max(np.abs(mode[:, 2])) > 0.1 and np.max(np.abs(mode[:, 1])) < 1e-8
    # the spatial model's label agrees
    spatial_label = stability_of(solve_variational(build_scene(cantilever(1.1 * 4.0126, K=(1.0, K2, 1.0), elements=30))))
    assert spatial_label.negative_eigenvalues == 1


def test_the_minimiser_walks_away_from_an_s_shaped_start_and_newton_stays_on_it():
    """As Ipopt and solver.method newton do in the spatial model (test_stability): from the
    S-shaped second mode the planar minimiser (inertia correction) lands on the first mode,
    Newton on the S, which the 3-D label counts twice unstable (in its plane and out of it)."""
    first = rodopt.solve(build_scene(clamped_clamped(0.5, elements=60, initial_guess={"mode": 2})))
    second = rodopt.solve(build_scene(clamped_clamped(0.5, elements=60, initial_guess={"mode": 2},
                                                      solver={"method": "newton"})))
    assert first.variational.model == second.variational.model == "planar"
    assert first.variational.stability.stable and first.variational.planar["inertia_corrections"] > 0
    e2 = second.equilibrium
    assert abs(e2.r[len(e2.s) // 2, 0]) < 1e-9  # antisymmetric S
    assert second.variational.stability.negative_eigenvalues == 2


@pytest.mark.parametrize("name", ["tapered anisotropic cantilever", "clamped elastica", "pinned elastica"])
def test_the_planar_shooting_meets_the_spatial_shooting(name):
    """Two integrations of the continuous equations from the same start, four states against
    fourteen: the same solution to the integrators' accuracy; and the planar cross-check of
    the default path agrees with the variational answer."""
    from rodopt.hamiltonian import solve_hamiltonian
    from rodopt.planar.shooting import solve_planar_hamiltonian

    scene = build_scene(PLANAR_SCENES[name])
    v = solve_planar(scene)
    a = solve_planar_hamiltonian(scene, v)
    b = solve_hamiltonian(scene, v.equilibrium)
    assert a.converged and b.converged and a.iterations <= 4
    ea, eb = a.equilibrium, b.equilibrium
    assert np.max(np.abs(ea.r - eb.r)) < 1e-10
    assert np.max(np.abs(ea.moment_fixed - eb.moment_fixed)) < 1e-9
    assert np.max(np.abs(ea.force - eb.force)) < 1e-9 and abs(ea.energy - eb.energy) < 1e-9
    result = rodopt.solve(scene)
    assert result.sections["cross_check"] == "agree"
    assert result.to_dict()["hamiltonian"]["model"] == "planar"


def test_the_planar_model_takes_the_scales_of_the_spatial_one():
    """The alpha = 3 cantilever in four unit systems (tests/test_scaling.py): the planar model
    works in the scene's scales as the spatial NLP does, so each takes the same Newton
    iterations and gives the same dimensionless tip and end moment (to 1e-12), with the
    stability eigenvalues in K0/L^2 (the same numbers divided by K0/L^2)."""
    from test_scaling import UNITS, in_units

    base = {"name": "cantilever", **cantilever(3.0, elements=40)}
    seen = []
    for a, b in UNITS.values():
        scene = build_scene(in_units(base, a, b))
        v = rodopt.solve(scene.replace("hamiltonian.enabled", False)).variational
        assert v.converged and v.model == "planar", v.message
        L, K = a, b * a * a
        e = v.equilibrium
        seen.append((v.iterations, e.end_position / L, e.start_moment / (K / L),
                     np.array(v.stability.smallest_eigenvalues) / (K / L**2)))
    for it, tip, moment, eig in seen[1:]:
        assert it == seen[0][0]
        assert np.allclose(tip, seen[0][1], rtol=0, atol=1e-12) and np.allclose(moment, seen[0][2], rtol=0, atol=1e-12)
        assert np.allclose(eig, seen[0][3], rtol=1e-9)


def test_the_planar_model_takes_the_resolution_guard_and_is_refined_like_the_spatial_one():
    """A clamped end turned by 3 pi / 2 in the plane on 2 elements turns each frame by 135 deg
    (the guard resolves at most 90 deg): not the answer on that mesh; the planar model's solve
    is refined as the spatial one is, to the same mesh and the same discrete arc."""
    arc = {"name": "arc", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                    "end": {"rotation": {"axis": [0, 1, 0], "angle": 1.5 * np.pi}}},
           "discretisation": {"elements": 2}, "hamiltonian": {"enabled": False}}
    planar = rodopt.solve(build_scene(arc)).variational
    spatial_ = rodopt.solve(build_scene({**arc, "solver": {"model": "spatial"}})).variational
    assert planar.model == "planar" and spatial_.model == "spatial"
    # refined by the guard (2 -> 4) and by the answer's error estimate (4 -> 16), both alike
    assert planar.converged and planar.elements == spatial_.elements >= 4 and planar.resolution.resolved
    assert planar.notes[0].startswith("refined from 2 to 4 elements") and planar.notes[:2] == spatial_.notes[:2]
    assert np.allclose(planar.equilibrium.q * np.sign(planar.equilibrium.q[:, 3:]),
                       spatial_.equilibrium.q * np.sign(spatial_.equilibrium.q[:, 3:]), atol=1e-9)
    # on 2 elements the equal-angle arc is no minimum of the discrete energy (d2W ~ cos 135 deg < 0):
    # the planar minimiser does not stop there and hands over; Ipopt's stationary point is refused
    no_refine = rodopt.solve(build_scene({**arc, "discretisation": {"elements": 2, "refine": False}})).variational
    assert not no_refine.converged and no_refine.status == "Under_Resolved", no_refine.message


@pytest.mark.parametrize("resolution", [0.15, 0.6, 1.2])
def test_the_planar_shootings_measured_integration_error_bounds_its_error(resolution, monkeypatch):
    """The answer's error bar of a planar cross-check rests on the shooting's own measurement
    of its integration error (step halving carried through its Newton matrix). Against the
    Bisshopp-Drucker closed form at alpha = 2 (tests/analytic.py) it bounds the true tip error
    on the default grid and on grids 4x and 8x coarser (errors up to 8^8 times larger), and
    lies within 1e3 times it above rounding."""
    from analytic import bisshopp_drucker

    from rodopt.planar import shooting

    monkeypatch.setattr(shooting, "RESOLUTION", resolution)
    monkeypatch.setattr(shooting, "MIN_INTERVALS", 2)
    scene = build_scene({**cantilever(2.0, elements=40), "solver": {"stability": False}})
    result = rodopt.solve(scene)
    ham = result.sections["hamiltonian"]
    assert result.variational.model == "planar" and ham.converged
    error = abs(ham.equilibrium.end_position[0] - bisshopp_drucker(2.0)["delta_over_L"])
    assert error <= ham.integration_error
    assert ham.integration_error <= 1e3 * max(error, 1e-14)
    if resolution > 1:
        assert error > 1e-8  # two intervals: the error is real, and measured


def _rk8_reference(f, z, h):
    """One step of the DOP853 stages of z' = f(s, z) from s = 0, written out generally (every
    stage the full field), as a check on the planar flow's structured step."""
    from rodopt.hamiltonian.rk import dop853_tableau

    A, B, C = dop853_tableau()
    ks = []
    for i in range(len(B)):
        zi = z + h * sum(A[i, j] * ks[j] for j in range(i))
        ks.append(f(C[i] * h, zi))
    return z + h * sum(B[i] * ks[i] for i in range(len(B)))


@pytest.mark.parametrize("r", [0, 1, 2])
def test_the_planar_rk8_step_is_the_general_dop853_step_with_its_exact_jacobian(r):
    """The planar shooting's step integrates only (theta, M) as a pair, takes chi as the
    stages' quadrature and carries its Jacobian as forward sensitivities: it must be the
    general DOP853 step of the four-state field (plus eta' = 0) to rounding, and its Jacobian
    the exact derivative of that step (complex step, exact to rounding: the step is analytic)."""
    from types import SimpleNamespace

    from rodopt.planar.shooting import PlanarFlow

    rng = np.random.default_rng(17 + r)
    R = np.linalg.qr(rng.normal(size=(2, 2)))[0][:r]
    n0 = rng.normal(size=2)
    flow = PlanarFlow(SimpleNamespace(dead_force=n0, rows=R))
    rows = 7
    z = rng.normal(size=(rows, 4 + r))
    h, Ka, Kb = rng.uniform(0.05, 0.3, rows), rng.uniform(0.5, 2, rows), rng.uniform(0.5, 2, rows)
    ua, ub = rng.normal(size=rows), rng.normal(size=rows)
    zn, dz, e = flow.step(z, h, Ka, Kb, ua, ub, jacobian=True, energy=True)
    for k in range(rows):
        def field(s, y, k=k):
            K = Ka[k] + (Kb[k] - Ka[k]) * s / h[k]
            u = ua[k] + (ub[k] - ua[k]) * s / h[k]
            n = n0 - y[4:4 + r] @ R
            th, M = y[0], y[1]
            return np.r_[M / K + u, np.sin(th) * n[0] - np.cos(th) * n[1], np.cos(th), np.sin(th), np.zeros(r),
                         M * M / (2 * K)]

        y0 = np.r_[z[k], 0.0]
        ref = _rk8_reference(field, y0, h[k])
        assert np.allclose(zn[k], ref[:-1], rtol=0, atol=1e-14) and abs(e[k] - ref[-1]) < 1e-14
        eps = 1e-30
        J = np.array([_rk8_reference(field, y0 + 1j * eps * np.eye(len(y0))[c], h[k]).imag / eps
                      for c in range(4 + r)]).T[:-1]
        assert np.allclose(dz[k], J, rtol=0, atol=1e-13), np.max(np.abs(dz[k] - J))


@pytest.mark.parametrize("name", ["tapered anisotropic cantilever", "clamped elastica"])
def test_the_planar_shooting_is_a_solution_of_the_planar_equations_within_its_error_estimate(name, monkeypatch):
    """The planar shooting's samples against an independent integration of the same equations
    (scipy's adaptive DOP853 at rtol 1e-13 from the shooting's state at s = 0, written here):
    on the default grid to 1e-11; on a grid 4x coarser, where the step error is real (1e-9
    and more), within the shooting's own integration_error estimate, which is not loose by
    more than 1e3."""
    from scipy.integrate import solve_ivp

    from rodopt.constitutive import constitutive_of
    from rodopt.planar import shooting
    from rodopt.planar.model import angles

    scene = build_scene(PLANAR_SCENES[name])
    v = solve_planar(scene)
    law = constitutive_of(scene.rod)
    for resolution, limit in ((shooting.RESOLUTION, 1e-11), (4 * shooting.RESOLUTION, None)):
        monkeypatch.setattr(shooting, "RESOLUTION", resolution)
        monkeypatch.setattr(shooting, "MIN_INTERVALS", 2)
        ham = shooting.solve_planar_hamiltonian(scene, v)
        assert ham.converged
        plane, eq = v.plane, ham.equilibrium
        a, t, b = plane.axis, plane.t, plane.b
        n = np.array([eq.force @ t, eq.force @ b])

        def field(s, y):
            K, uhat = law.at(np.array([s]))
            return [y[1] / K[0, a] + plane.sign * uhat[0, a], np.sin(y[0]) * n[0] - np.cos(y[0]) * n[1],
                    np.cos(y[0]), np.sin(y[0])]

        theta, _ = angles(eq.q, plane.q_ref, plane.normal)
        M = plane.sign * eq.m[:, a]
        y0 = [theta[0], M[0], 0.0, 0.0]
        ivp = solve_ivp(field, (0.0, scene.rod.length), y0, method="DOP853", rtol=1e-13, atol=1e-14, t_eval=eq.s)
        rel = eq.r - eq.r[0]
        moment_unit = max(float(np.max(np.abs(M))), float(np.min(law.at(eq.s)[0][:, a])) / scene.rod.length)
        err = max(np.max(np.abs(ivp.y[0] - theta)), np.max(np.abs(ivp.y[1] - M)) / moment_unit,
                  np.max(np.abs(ivp.y[2] - rel @ t)) / scene.rod.length, np.max(np.abs(ivp.y[3] - rel @ b)) / scene.rod.length)
        if limit is not None:
            assert err < limit, err
        else:
            assert 1e-9 < err <= ham.integration_error <= 1e3 * err, (err, ham.integration_error)


def _compressed_cantilever(P):
    """A cantilever under an axial tip load, stiff out of its plane (K1 = K3 = 20, K2 = 1), held
    by Newton on its second mode: unstable in the plane only (1 negative eigenvalue at P = 6,
    2 at P = 25, beyond 9 pi^2/4)."""
    return {"rod": {"length": 1.0, "stiffness": [20.0, 1.0, 20.0]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0, 0, -P]}},
            "discretisation": {"elements": 40}, "solver": {"method": "newton"}, "initial_guess": {"mode": 2}}


SPLIT_SCENES = {**{k: PLANAR_SCENES[k] for k in ("cantilever alpha = 3", "tapered anisotropic cantilever",
                                                 "intrinsically curved cantilever",
                                                 "heavy cantilever (gravity and a tip force)")},
                "compressed cantilever, second mode, P = 6": _compressed_cantilever(6.0),
                "compressed cantilever, second mode, P = 25": _compressed_cantilever(25.0)}


@pytest.mark.parametrize("name", list(SPLIT_SCENES))
def test_the_planar_label_by_its_in_and_out_of_plane_parts_is_the_general_one(name):
    """Where no constraint row or zero mode couples the nodes, the planar label is computed on
    the two parts of the second variation (tridiagonal in-plane, banded out-of-plane, LAPACK):
    the same Morse index as the general path (inertia by LDL^T, Lanczos) on the same reduced
    Hessian, the same lowest eigenvalues (to Lanczos' 1e-12) with their multiplicities, and
    eigenvectors of A for them (residual |A v - lambda v| at rounding, the same as Lanczos'
    up to sign)."""
    from rodopt.stability import PLANAR_METHOD, _planar_reduced, planar_stability, stability_from

    v = solve_planar(build_scene(SPLIT_SCENES[name]))
    assert v is not None and v.converged
    split = planar_stability(v)
    red, problem = _planar_reduced(v)
    general = stability_from(red, problem, v.p, v.gauges)
    assert split.method == PLANAR_METHOD and general.method != PLANAR_METHOD
    assert split.negative_eigenvalues == general.negative_eigenvalues and split.stable == general.stable
    a, b = np.array(general.smallest_eigenvalues), np.array(split.smallest_eigenvalues)
    assert len(a) == len(b) and np.allclose(a, b, rtol=1e-10, atol=1e-10 * general.scale)
    A = red.A
    for j, lam in enumerate(b):
        x = split.vectors[:, j]
        assert abs(np.linalg.norm(x) - 1) < 1e-12
        assert np.linalg.norm(A @ x - lam * x) < 1e-8 * max(1.0, abs(lam))
    overlap = np.abs(general.vectors.T @ split.vectors)
    assert np.allclose(overlap, np.eye(len(b)), atol=1e-6)
    if "P = 25" in name:
        assert split.negative_eigenvalues == 2


def test_the_planar_label_takes_the_general_path_where_the_parts_do_not_separate():
    """A held chord couples every node (and the lateral-torsional strip's out-of-plane part is
    not positive definite): the general path labels them, as before."""
    from rodopt.stability import PLANAR_METHOD, planar_stability

    clamped = solve_planar(build_scene(PLANAR_SCENES["clamped elastica"]))
    assert planar_stability(clamped).method != PLANAR_METHOD
    strip = solve_planar(build_scene(cantilever(1.1 * 4.0126, K=(1.0, 1e4, 1.0), elements=30)))
    label = planar_stability(strip)
    assert label.method != PLANAR_METHOD and label.negative_eigenvalues == 1


MARGINAL_STRIP = cantilever(0.98 * 4.0126, K=(1.0, 1e4, 1.0), elements=30)  # just below its lateral load


@pytest.mark.parametrize("name", ["cantilever alpha = 3", "heavy cantilever (gravity and a tip force)", "marginal strip"])
def test_the_out_of_plane_eigenpairs_of_the_planar_label_are_dense_eighs(name):
    """The split label's out-of-plane eigenpairs (banded eigenvalues, vectors by inverse
    iteration with one banded LU of O - w I) against numpy's dense eigh of the whole reduced
    Hessian A, independently of LAPACK's banded routines: the lowest eigenvalues to 1e-10 of
    |A|, each vector the dense one up to sign. The strip just below its
    lateral-torsional load is the near-marginal case (its lowest eigenvalue a few per cent of
    the in-plane ones, an out-of-plane mode)."""
    from rodopt.stability import PLANAR_METHOD, _planar_reduced, planar_stability

    scene = MARGINAL_STRIP if name == "marginal strip" else SPLIT_SCENES[name]
    v = solve_planar(build_scene(scene))
    assert v is not None and v.converged
    split = planar_stability(v)
    assert split.method == PLANAR_METHOD and split.negative_eigenvalues == 0
    red, _ = _planar_reduced(v)
    A = red.A.toarray()
    w, V = np.linalg.eigh(A)
    k = len(split.smallest_eigenvalues)
    size = np.max(np.abs(A).sum(axis=1))
    assert np.allclose(split.smallest_eigenvalues, w[:k], rtol=0, atol=1e-12 * size)  # both to rounding of |A|
    gaps = np.diff(w[:k + 1])
    assert np.all(gaps > 1e-6 * abs(w[k]))  # simple eigenvalues: the vectors are defined up to sign
    overlap = np.abs(V[:, :k].T @ split.vectors)
    assert np.allclose(overlap, np.eye(k), atol=1e-7), overlap
    if name == "marginal strip":
        lowest = split.vectors[:, 0].reshape(-1, 3)
        axis = v.plane.axis
        assert np.linalg.norm(lowest[:, axis]) < 1e-8  # the lowest mode lies out of the plane
        assert w[0] < 0.1 * w[1]


def _symmetric_band(diagonal, kd, size, rng):
    """(O, its upper band in LAPACK's form): a symmetric matrix with the given diagonal and
    random entries of the given size on its kd off-diagonals."""
    n = len(diagonal)
    O = np.diag(diagonal)
    for off in range(1, kd + 1):
        a = size * rng.standard_normal(n - off)
        O += np.diag(a, off) + np.diag(a, -off)
    band = np.zeros((kd + 1, n))
    for off in range(kd + 1):
        band[kd - off, off:] = np.diag(O, off)
    return O, band


def test_the_out_of_plane_inverse_iteration_refuses_a_shift_off_the_spectrum():
    """Mutation: the inverse iteration at a shift that is not an eigenvalue of O (the lowest one
    moved by 1e-6 of itself) converges to a vector but not to the 1e-9 residual, so it returns
    None (the label would then take the general path), and at the true eigenvalue it accepts."""
    from scipy.linalg import eig_banded

    from rodopt.stability import _inverse_iteration

    n, kd = 40, 3
    O, band = _symmetric_band(np.linspace(1.0, 9.0, n), kd, 0.1, np.random.default_rng(3))
    w = eig_banded(band, eigvals_only=True, select="i", select_range=(0, 0))[0]
    x = _inverse_iteration(band, float(w), 1.0, [])
    assert x is not None and np.linalg.norm(O @ x - w * x) < 1e-9
    assert abs(abs(x @ np.linalg.eigh(O)[1][:, 0]) - 1) < 1e-10
    assert _inverse_iteration(band, float(w) * (1 + 1e-6), 1.0, []) is None


def test_the_planar_newtons_inertia_questions_are_the_scipy_calls_they_stand_for():
    """The planar Newton's inertia correction asks rodopt.band_inertia (LAPACK directly): its
    answers are scipy's cholesky_banded and eigvalsh_tridiagonal ones on the same tridiagonal H +
    shift I, with the shift at an eigenvalue too (H + shift I then singular to rounding), and
    the dense count where the eigenvalues stand clear of zero."""
    from scipy.linalg import cholesky_banded, eigvalsh_tridiagonal

    from rodopt.planar.newton import _definite, _solve, negative_count

    rng = np.random.default_rng(11)
    for n in (2, 3, 17, 40):
        d, e = rng.uniform(-1, 3, n), rng.normal(size=n - 1)
        w = np.linalg.eigvalsh(np.diag(d) + np.diag(e, 1) + np.diag(e, -1))
        for shift in (0.0, -w[0], -w[n // 2], 2.0 - w[0], 5.0):
            ab = np.zeros((2, n))
            ab[0, 1:], ab[1] = e, d + shift
            try:
                cholesky_banded(ab, lower=False, check_finite=False)
                scipy_definite = True
            except np.linalg.LinAlgError:
                scipy_definite = False
            assert _definite(d, e, shift) == scipy_definite, (n, shift)
            for r in (0, 1, 2):
                J = rng.normal(size=(r, n))
                try:
                    *_, S = _solve(d, e, J, np.ones(n), shift)
                except np.linalg.LinAlgError:  # H + shift I exactly singular: no Schur complement to count
                    continue
                neg = len(eigvalsh_tridiagonal(d + shift, e, select="v", select_range=(-np.inf, 0.0), check_finite=False))
                pos = int(np.count_nonzero(np.linalg.eigvalsh(S) > 0)) if r else 0
                assert negative_count(d, e, J, shift, S) == neg + pos - r, (n, shift, r)
            if np.min(np.abs(w + shift)) > 1e-8:
                assert _definite(d, e, shift) == bool(w[0] + shift > 0)
                assert negative_count(d, e, np.zeros((0, n)), shift, np.zeros((0, 0))) == int(np.sum(w + shift < 0))


def test_the_label_s_lapack_calls_are_scipy_s_and_the_dense_spectrum():
    """The planar label calls LAPACK directly (dstebz, dstein, dsbevx: stability.spectrum):
    the numbers scipy's eigh_tridiagonal and eig_banded give bit for bit, and the lowest
    eigenvalues of the dense matrices (numpy's eigh) to rounding; the count below x is the
    dense count."""
    from scipy.linalg import eig_banded, eigh_tridiagonal

    from rodopt.band_inertia import tridiagonal_count_below
    from rodopt.stability.spectrum import band_lowest, tridiagonal_lowest

    rng = np.random.default_rng(5)
    n, kd = 60, 3
    d, e = rng.uniform(-1, 3, n), rng.normal(size=n - 1)
    T = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
    wT = np.linalg.eigvalsh(T)
    for k in (1, 4, 7):
        w, V = tridiagonal_lowest(d, e, k)
        w0, V0 = eigh_tridiagonal(d, e, select="i", select_range=(0, k - 1), check_finite=False)
        assert np.array_equal(w, w0) and np.array_equal(V, V0)
        assert np.allclose(w, wT[:k], rtol=0, atol=1e-13 * np.max(np.abs(wT)))
        assert np.allclose(T @ V, V * w, rtol=0, atol=1e-12)
    for x in (-0.5, 0.0, 1.3):
        assert tridiagonal_count_below(d, e, x) == int(np.count_nonzero(wT < x))
        assert tridiagonal_count_below(d, e, x) == len(eigh_tridiagonal(d, e, eigvals_only=True, select="v",
                                                                       select_range=(-np.inf, x), check_finite=False))
    O, band = _symmetric_band(rng.uniform(1, 9, n), kd, 0.3, rng)
    kept = band.copy()
    w = band_lowest(band, 4)
    assert np.array_equal(band, kept)  # not overwritten: the inverse iterations read it after
    assert np.array_equal(w, eig_banded(band, eigvals_only=True, select="i", select_range=(0, 3), check_finite=False))
    assert np.allclose(w, np.linalg.eigvalsh(O)[:4], rtol=0, atol=1e-13 * np.max(np.abs(O).sum(axis=1)))


@pytest.mark.parametrize("name", ["cantilever alpha = 3", "heavy cantilever (gravity and a tip force)"])
def test_the_split_label_reads_the_node_blocks_of_the_reduced_hessian(name):
    """The split label reads T and O from the reduced Hessian's 3 x 3 node blocks (through the
    pattern A was assembled in): those blocks are A's own entries exactly, and its zero
    tolerance is the general path's (from red.scale(), the largest row sum of |A|) to the
    last bit. Mutation: the same matrix stored in another pattern (its exact zeros dropped) is
    not read by the blocks, and the split returns None (the general path labels it)."""
    import scipy.sparse as sp

    from rodopt.stability import PLANAR_METHOD, _planar_reduced, _split_stability, planar_stability

    v = solve_planar(build_scene(SPLIT_SCENES[name]))
    red, problem = _planar_reduced(v)
    Ad, Au = red.node_blocks()
    A = red.A.toarray()
    nf = len(red.q)
    for k in range(nf):
        assert np.array_equal(Ad[k], A[3 * k:3 * k + 3, 3 * k:3 * k + 3])
        if k < nf - 1:
            assert np.array_equal(Au[k], A[3 * k:3 * k + 3, 3 * k + 3:3 * k + 6])
            assert not np.any(A[3 * k:3 * k + 3, 3 * k + 6:])  # block tridiagonal
    split = planar_stability(v)
    assert split.method == PLANAR_METHOD
    # the general path's tolerance to the bit: its scale the sparse row sum, not the blocks' (ReducedHessian.scale's)
    sparse_scale = float(abs(red.A).sum(axis=1).max())
    assert split.zero_tolerance == max(1e-9 * split.scale, 1e3 * np.finfo(float).eps * sparse_scale)
    other = type(red)(A=sp.csc_matrix(A), C=red.C, basis=red.basis, weights=red.weights, q=red.q)
    assert np.array_equal(other.A.toarray(), A)
    assert other.node_blocks() is None  # its exact zeros dropped: not the pattern A was assembled in
    assert _split_stability(other, problem, v.p, v.gauges, v.plane.axis, 4, 0.0) is None


def test_a_write_into_a_results_plane_cannot_reach_the_next_solve_of_its_scene():
    """The set-up from the default start (its Plane among it) is kept on the scene and shared by
    every solve of it, and so is each result's ``plane``: its arrays, the axes t and b worked
    out from it included, are read-only, so that no caller's in-place write changes what a
    later solve of the scene computes. Mutation: t and b were writeable once cached, and a
    write of t into one result turned the next cross-check of the alpha = 3 cantilever into
    "disagree"."""
    scene = build_scene(cantilever(3.0, elements=40))
    v = solve_planar(scene)
    for name in ("t", "b", "normal", "q_ref", "rows", "target", "dead_force", "theta_guess"):
        with pytest.raises(ValueError, match="read-only"):
            np.asarray(getattr(v.plane, name))[...] = 0.0
    assert solve_planar(scene).plane is v.plane  # shared: the write above would have reached it


def test_a_repeated_solve_is_a_fresh_scene_s_and_a_guess_does_not_touch_the_kept_set_up():
    """A repeated solve of one scene takes its set-up from the scene (not built again) and gives
    a fresh scene's numbers bit for bit, before and after a solve of the scene from a given
    start (whose set-up is its own: not kept, not taken from the kept one); a scene on another
    mesh (refinement builds one) has its own."""
    from rodopt.geometry import quaternion as quat

    doc = PLANAR_SCENES["clamped elastica"]
    scene = build_scene(doc)
    first = solve_planar(scene)
    kept = planar_setup(scene)
    assert planar_setup(scene) is kept  # not built again
    e, a = first.plane.normal, 0.05  # a start off the solution in its plane: the inner frames turned about e
    turn = np.r_[np.sin(a / 2) * e, np.cos(a / 2)]
    start = first.equilibrium.q.copy()
    start[1:-1] = quat.multiply(np.broadcast_to(turn, start[1:-1].shape), start[1:-1])
    given = solve_planar(scene, planar_setup(scene, start))
    assert given.converged and given.guess["source"] == "given" and given.q_guess is not kept[6]
    assert planar_setup(scene) is kept
    again = solve_planar(scene)
    fresh = solve_planar(build_scene(doc))
    for r in (first, again):
        assert np.array_equal(r.x, fresh.x) and np.array_equal(r.lam_g, fresh.lam_g) and np.array_equal(r.p, fresh.p)
        assert r.guess == fresh.guess and r.gauges == fresh.gauges
    finer = scene.with_elements(2 * scene.discretisation.elements)
    assert planar_setup(finer)[3].elements == 2 * kept[3].elements


def test_a_copy_of_a_solved_scene_with_other_fields_does_not_take_its_set_up():
    """pydantic's model_copy(update=...) copies a scene (its private attributes with it) and then
    changes fields: the copy must not take the set-up kept on the scene it was copied from (its
    mesh, start and plane; its supports and loads). Mutation: with the caches carried over, the
    copy on 60 elements was solved on the original's 30 (and kept its old end force)."""
    from rodopt.scene.supports import supports_of

    scene = build_scene(cantilever(3.0, elements=30))
    assert solve_planar(scene).elements == 30
    finer = scene.model_copy(update={"discretisation": scene.discretisation.model_copy(update={"elements": 60})})
    assert solve_planar(finer).elements == 60
    end = scene.ends.end.model_copy(update={"force": (2.0, 0.0, 0.0)})
    softer = scene.model_copy(update={"ends": scene.ends.model_copy(update={"end": end})})
    assert np.array_equal(supports_of(softer).end_force, [2.0, 0.0, 0.0])
    assert np.array_equal(supports_of(scene).end_force, [3.0, 0.0, 0.0])
    assert solve_planar(scene).elements == 30  # the original keeps its own


def test_the_out_of_plane_eigenvalues_come_from_lanczos_confirmed_by_a_count_and_are_closer_than_lapacks(monkeypatch):
    """On the alpha = 3 cantilever (three of its four lowest modes out of the plane) the split
    label's out-of-plane eigenvalues are shift-invert Lanczos values confirmed by an inertia
    count, without LAPACK's banded eigenvalues (made to fail here), and each lies within
    1e-16 |A|_1 of the Rayleigh quotient of its own eigenvector in long double (an eigenvalue to
    second order in the vector's error); the banded reduction's values carry its rounding,
    about 1.5e-15 |A|_1 on this operator, and would not pass."""
    import rodopt.stability.spectrum as spectrum
    from rodopt.stability import PLANAR_METHOD, _planar_reduced, planar_stability

    v = solve_planar(build_scene(SPLIT_SCENES["cantilever alpha = 3"]))
    reference = planar_stability(v)

    def refused(*args, **kwargs):
        raise AssertionError("LAPACK's banded eigenvalues were asked for")

    monkeypatch.setattr(spectrum, "band_lowest", refused)
    split = planar_stability(v)
    assert split.method == PLANAR_METHOD
    assert split.smallest_eigenvalues == reference.smallest_eigenvalues  # the same route both times
    red, _ = _planar_reduced(v)
    A = red.A.toarray().astype(np.longdouble)
    size = float(np.max(np.abs(A).sum(axis=0)))
    out = [c for c in range(3) if c != v.plane.axis]
    outside = 0
    for lam, x in zip(split.smallest_eigenvalues, split.vectors.T):
        xl = x.astype(np.longdouble)
        if np.linalg.norm(x.reshape(-1, 3)[:, out]) < 0.5:
            continue  # an in-plane mode (bisection on the tridiagonal part)
        outside += 1
        rq = (xl @ (A @ xl)) / (xl @ xl)
        assert abs(lam - float(rq)) <= 1e-16 * size, (lam, float(rq), size)
    assert outside == 3


def test_the_count_that_confirms_lanczos_catches_a_missed_copy_of_a_repeated_eigenvalue(monkeypatch):
    """Mutation: an out-of-plane part with every eigenvalue doubled (two equal, uncoupled chains),
    and a Lanczos that returns one copy of each (what one start vector sees in exact arithmetic;
    round-off usually brings the second in, nothing guarantees it): the inertia count just above
    the k-th lowest finds twice as many, and the label takes LAPACK's banded eigenvalues, with
    their multiplicities. Given every copy, the count agrees and the Lanczos values are kept."""
    import rodopt.stability.spectrum as spectrum
    from rodopt.stability import _out_of_plane_band, _out_of_plane_lowest
    from rodopt.stability.ldlt import available
    from rodopt.stability.spectrum import band_lowest, tridiagonal_lowest

    nf, k = 40, 4
    D, U = np.zeros((nf, 3, 3)), np.zeros((nf - 1, 3, 3))
    D[:, 0, 0], U[:, 0, 0] = 2.5, -1.0  # in-plane (axis 0): a Laplacian chain shifted above the rest
    for c in (1, 2):
        D[:, c, c], U[:, c, c] = 2.0, -1.0
    band = _out_of_plane_band(D, U, 0)
    exact = 2 - 2 * np.cos(np.pi * np.arange(1, 6) / (nf + 1))  # each twice in O
    assert np.allclose(band_lowest(band, k), np.repeat(exact[:2], 2), rtol=0, atol=1e-13)
    d, e = D[:, 0, 0].copy(), U[:, 0, 0].copy()
    wt, _ = tridiagonal_lowest(d, e, k)
    assert wt[0] > exact[4]  # T takes none of the k lowest
    asked = []

    def banded(band_, k_):
        asked.append(k_)
        return band_lowest(band_, k_)

    monkeypatch.setattr(spectrum, "band_lowest", banded)
    monkeypatch.setattr(spectrum, "band_lowest_lanczos", lambda b, k_, shift: (exact[:4].copy(), float(exact[4]), None))
    got, ritz = _out_of_plane_lowest(band, k, k, wt, (D, U), 0, 1e-9)
    assert asked == [k] and ritz is None and np.allclose(got, np.repeat(exact[:2], 2), rtol=0, atol=1e-13)
    if available():  # the compiled block LDL^T counts (without it every label takes LAPACK's values)
        asked.clear()
        every = np.repeat(exact[:2], 2)
        monkeypatch.setattr(spectrum, "band_lowest_lanczos", lambda b, k_, shift: (every.copy(), float(exact[2]), None))
        kept, _ = _out_of_plane_lowest(band, k, k, wt, (D, U), 0, 1e-9)
        assert np.array_equal(kept, every) and not asked


def test_lanczos_refuses_a_shift_inside_the_spectrum():
    """band_lowest_lanczos needs its shift below the spectrum (a banded Cholesky factor of
    O - shift I): above the lowest eigenvalue it gives nothing."""
    from rodopt.stability import _out_of_plane_band
    from rodopt.stability.spectrum import band_lowest_lanczos

    nf = 20
    D, U = np.zeros((nf, 3, 3)), np.zeros((nf - 1, 3, 3))
    for c in range(3):
        D[:, c, c], U[:, c, c] = 2.0, -1.0
    band = _out_of_plane_band(D, U, 2)
    low = 2 - 2 * np.cos(np.pi / (nf + 1))
    assert band_lowest_lanczos(band, 2, 0.5 * low) is not None
    assert band_lowest_lanczos(band, 2, 1.5 * low) is None


def test_the_out_of_plane_count_is_the_inertia_of_o_minus_x():
    """The count that confirms the Lanczos values: the negative pivots of the block LDL^T of O's
    node blocks (the in-plane component cut loose and put above x) minus x are O's eigenvalues
    below x, against numpy's dense eigvalsh of O, at shifts between its eigenvalues, on a random
    O whose in-plane rows (here component 1) hold numbers that would change the count were they
    coupled."""
    from rodopt.stability import _out_of_plane_band, _out_of_plane_blocks
    from rodopt.stability.ldlt import available, factored

    if not available():
        pytest.skip("no compiled block LDL^T (no C compiler): the label takes LAPACK's values")
    rng = np.random.default_rng(7)
    nf, axis = 30, 1
    Ad = rng.standard_normal((nf, 3, 3))
    Ad = Ad + Ad.transpose(0, 2, 1) + 6 * np.eye(3)
    Ad[:, axis, axis] = -50.0  # in-plane entries far below: counted, they would add nf negatives
    Au = rng.standard_normal((nf - 1, 3, 3))
    band = _out_of_plane_band(Ad, Au, axis)
    kd, n = band.shape[0] - 1, band.shape[1]
    O = np.diag(band[kd])
    for off in range(1, kd + 1):
        O += np.diag(band[kd - off, off:], off) + np.diag(band[kd - off, off:], -off)
    w = np.linalg.eigvalsh(O)
    for x in [w[0] - 1.0, *(0.5 * (w[1:6] + w[:5])), 0.5 * (w[n // 2] + w[n // 2 + 1])]:
        F = factored(_out_of_plane_blocks(Ad, Au, axis, float(x)), float(x))
        assert F is not None and F.negative == np.count_nonzero(w < x), (x, F and F.negative)


def test_the_count_that_confirms_lanczos_is_not_trusted_within_its_own_error_of_a_candidate(monkeypatch):
    """Mutation: Lanczos candidates that miss a copy of the lowest (doubled) eigenvalue and put the
    k-th at the next double one, with the Ritz value after it a few ulps above (a second copy
    emerging through round-off): the count at x, halfway, lies within rounding of that double
    eigenvalue and, on this operator, the block LDL^T counts both copies above x, which makes up
    for the missed one (2 = 2). x within the count's backward error of a candidate proves nothing:
    the label takes LAPACK's banded eigenvalues, with their multiplicities."""
    import rodopt.stability.spectrum as spectrum
    from rodopt.stability import _out_of_plane_band, _out_of_plane_blocks, _out_of_plane_lowest
    from rodopt.stability.ldlt import available, factored
    from rodopt.stability.spectrum import band_lowest, tridiagonal_lowest

    if not available():
        pytest.skip("no compiled block LDL^T (no C compiler): the label takes LAPACK's values")
    nf, k = 40, 2
    D, U = np.zeros((nf, 3, 3)), np.zeros((nf - 1, 3, 3))
    D[:, 0, 0], U[:, 0, 0] = 2.5, -1.0
    for c in (1, 2):
        D[:, c, c], U[:, c, c] = 2.0, -1.0
    band = _out_of_plane_band(D, U, 0)
    w = band_lowest(band, 4)  # e1, e1, e2, e2
    wt, _ = tridiagonal_lowest(D[:, 0, 0].copy(), U[:, 0, 0].copy(), k)
    assert wt[0] > w[3]
    after = w[2]
    for _ in range(40):
        after = np.nextafter(after, np.inf)
    candidates = np.array([w[0], w[2]])  # one copy of e1 missed
    x = w[2] + 0.5 * (after - w[2])
    blocks = _out_of_plane_blocks(D, U, 0, x)
    F = factored(blocks, x)
    assert F is not None and F.negative == 2  # the count agrees with the wrong candidates ...
    assert 0 < x - w[2] < 1e-15  # ... from 20 ulps of one (its backward error: 1e-13 here)
    monkeypatch.setattr(spectrum, "band_lowest_lanczos", lambda b, k_, shift: (candidates.copy(), float(after), None))
    got, ritz = _out_of_plane_lowest(band, k, k, wt, (D, U), 0, 1e-9)
    assert ritz is None and np.allclose(got, [w[0], w[0]], rtol=0, atol=1e-15)


def test_the_planar_shootings_gradient_is_numpys_to_the_bit():
    """rodopt.planar.shooting._gradient stands for np.gradient(f, x) (the curvature that sets the
    shooting grid's rate): its numbers bit for bit on a uniform grid (its own branch), a graded
    one, one uniform but for one spacing, and three points; both branches are checked, so a
    wrong coefficient or edge (the mutations) fails."""
    from rodopt.planar.shooting import _gradient

    rng = np.random.default_rng(4)
    grids = [np.linspace(0.0, 2.0, 41), np.cumsum(rng.uniform(0.1, 1.0, 30)), np.r_[np.linspace(0.0, 1.0, 10), 1.3],
             np.array([0.0, 0.4, 1.0]), np.array([0.0, 0.5, 1.0])]
    for x in grids:
        f = np.sin(3.0 * x) + rng.normal(size=len(x))
        assert np.array_equal(_gradient(f, x), np.gradient(f, x)), x


def test_the_out_of_plane_counts_growth_is_that_of_o_minus_x_itself():
    """The in-plane component put above x must not dilute the pivots' growth the count is guarded
    by (rodopt.stability.ldlt.MAX_GROWTH): ``Factored.growth`` of ``_out_of_plane_blocks`` is the
    growth of O - x I's own block L Delta L^T (2 x 2 blocks, written here from its definition:
    max of |S_k| and |W|^T |S| |W| over max |O - x I|), and where a near-singular leading block
    makes it large the count is refused (``factored`` gives None) as it would be for O alone.
    Mutation: the in-plane pivot 1e6 times larger passed every other test."""
    from rodopt.block_ldlt import MAX_GROWTH
    from rodopt.stability import _out_of_plane_blocks
    from rodopt.stability.ldlt import Factored, available, factored

    if not available():
        pytest.skip("no compiled block LDL^T (no C compiler): the label takes LAPACK's values")

    def growth_2x2(Ad, Au, o, x):
        D = Ad[np.ix_(range(len(Ad)), o, o)] - x * np.eye(2)
        U = Au[np.ix_(range(len(Au)), o, o)]
        S = D[0]
        big = norm = np.abs(S).max()
        for k in range(1, len(D)):
            W = np.linalg.solve(S, U[k - 1])
            big = max(big, (np.abs(W).T @ np.abs(S) @ np.abs(W)).max())
            S = D[k] - U[k - 1].T @ W
            big, norm = max(big, np.abs(S).max()), max(norm, np.abs(D[k]).max(), np.abs(U[k - 1]).max())
        return big / norm

    rng = np.random.default_rng(8)
    nf, axis = 12, 2
    o = [0, 1]
    Ad = rng.standard_normal((nf, 3, 3))
    Ad = Ad + Ad.transpose(0, 2, 1) + 5 * np.eye(3)
    Au = rng.standard_normal((nf - 1, 3, 3))
    for x in (0.0, 1.5):
        F = Factored(*_out_of_plane_blocks(Ad, Au, axis, x), x)
        want = growth_2x2(Ad, Au, o, x)
        assert abs(F.growth - want) <= 1e-12 * want, (F.growth, want)
    near = Ad.copy()
    near[0][np.ix_(o, o)] = np.diag([1e-6, 1.0])  # a leading pivot near zero: the growth is large
    want = growth_2x2(near, Au, o, 0.0)
    assert want > MAX_GROWTH
    assert factored(_out_of_plane_blocks(near, Au, axis, 0.0), 0.0) is None
