"""Stability of equilibria against theory: the spectrum of the second variation, Euler loads,
the twisted rod, the buckled modes, and the symmetry zero modes."""

import json
import subprocess
import sys

import numpy as np
import pytest
from analytic import euler_load, twisted_rod_critical_moment
from conftest import clamped_clamped, pinned_pinned

import rodopt
from rodopt.continuation.sweep import sweep
from rodopt.scene import build_scene
from rodopt.stability import SECOND_OPINION_MARGIN, stability_of
from rodopt.stability.spectrum import _dense, nearest_eigenpairs
from rodopt.stability.reduced import reduced_hessian
from rodopt.variational.solve import problem_for, solve_variational


def _fitted_order(errors, Ns):
    return -np.polyfit(np.log(Ns), np.log(errors), 1)[0]


def compressed(ends: str, P: float = 0.0, elements: int = 40, K=(1.0, 1.0, 1.0)) -> dict:
    """A straight rod along +z from the origin, its end at s = L sliding along z under the dead
    compressive load P; ``ends`` names what holds the two ends."""
    start = {"position": [0, 0, 0]}
    end = {"force": [0, 0, -P]}
    a, b = ends.split("-")
    if a == "clamped":
        start["rotation"] = "identity"
    if b != "free":
        end["position"] = [0, 0, None]
    if b == "clamped":
        end["rotation"] = "identity"
    return {"name": ends, "rod": {"length": 1.0, "stiffness": list(K)}, "ends": {"start": start, "end": end},
            "discretisation": {"elements": elements}, "initial_guess": {"amplitude": 0}}


def twisted(ends: str, angle: float = 0.0, elements: int = 40) -> dict:
    """A straight rod clamped at s = 0 and at s = L turned by ``angle`` about its axis, the far
    end free to slide along the axis with no tension."""
    return {"name": f"twisted-{ends}", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"position": [0, 0, None], "force": [0, 0, 0],
                             "rotation": {"axis": [0, 0, 1], "angle": angle}}},
            "discretisation": {"elements": elements}, "initial_guess": {"amplitude": 0}}


def solved(mapping, **kw):
    r = solve_variational(build_scene(mapping), **kw)
    assert r.converged, r.message
    return r


# -- the operator ----------------------------------------------------------------------------


def test_spectrum_of_a_compressed_pinned_rod_is_the_jacobi_operators():
    """Pinned-pinned straight rod under P: the second variation in the L2 metric of the frame
    rotation has the bending eigenvalues K (n pi/L)^2 - P (twice: two bending planes) and the
    twisting ones K3 (n pi/L)^2 (n = 0 is the spin, a zero mode); errors fall as h^2."""
    P, K3 = 3.0, 0.6
    Ns = np.array([20, 40, 80])
    errors = []
    for N in map(int, Ns):
        straight = np.tile([0, 0, 0, 1.0], (N + 1, 1))  # along +z, against the load
        r = solved(compressed("pinned-pinned", P, N, K=(1.0, 1.0, K3)), guess=straight)
        st = stability_of(r, count=6)
        exact = np.sort([np.pi**2 - P] * 2 + [4 * np.pi**2 - P] * 2 + [K3 * np.pi**2, 4 * K3 * np.pi**2])
        assert st.stable and st.negative_eigenvalues == 0
        assert [m["symmetry"] for m in st.zero_modes] == ["spin"]  # and the rotation about the chord, the same
        errors.append(np.max(np.abs(np.array(st.smallest_eigenvalues[:6]) - exact) / exact))
    assert errors[-1] < 4 * (np.pi * 2 / Ns[-1]) ** 2
    assert _fitted_order(errors, Ns) == pytest.approx(2, abs=0.1)


def test_sparse_inertia_and_lanczos_agree_with_a_dense_decomposition():
    r = rodopt.solve(build_scene(clamped_clamped(0.5, elements=80, initial_guess={"mode": 2},
                                                 solver={"method": "newton"}, hamiltonian={"enabled": False}))).variational
    assert r.converged
    st = stability_of(r, count=5)
    problem, _ = problem_for(r.layout)
    red = reduced_hessian(problem, r.x, r.p, r.lam_g)
    from rodopt.stability.inertia import orthonormal_rows
    from rodopt.stability.symmetries import zero_modes

    _, Xi = zero_modes(r.gauges, red, problem, r.p)
    C = orthonormal_rows(np.vstack([red.C, Xi.T]))
    dense_vals, _ = _dense(red.A, C, 0.0, red.size - C.shape[0])
    assert st.negative_eigenvalues == np.count_nonzero(dense_vals < 0) >= 1
    assert np.allclose(st.smallest_eigenvalues, dense_vals[: len(st.smallest_eigenvalues)], rtol=1e-8, atol=1e-8)
    sparse_vals, _ = nearest_eigenpairs(red.A, C, 5.0, 4)
    dense_near = np.sort(dense_vals[np.argsort(np.abs(dense_vals - 5.0))[:4]])
    assert np.allclose(sparse_vals, dense_near, rtol=1e-9)


# -- zero modes ------------------------------------------------------------------------------


def test_zero_modes_of_an_isotropic_pinned_rod_are_identified_and_not_counted():
    bent = solved(pinned_pinned(0.8, elements=60))
    st = stability_of(bent)
    names = [m["symmetry"] for m in st.zero_modes]
    assert names == ["spin", "rigid rotation"]
    scale = np.pi**2
    for m in st.zero_modes:
        assert abs(m["eigenvalue"]) < 1e-8 * scale and m["residual"] < 1e-10
    assert st.stable and min(st.smallest_eigenvalues) > 0.5  # the modes are out, nothing else is near zero
    d = rodopt.solve(build_scene(pinned_pinned(0.8, elements=60))).to_dict()["variational"]["stability"]
    assert d["stable"] is True and d["negative_eigenvalues"] == 0 and len(d["zero_modes"]) == 2
    assert set(d) >= {"stable", "negative_eigenvalues", "zero_modes", "smallest_eigenvalues", "method"}


def test_counter_spin_zero_mode_of_a_bent_isotropic_rod_between_clamps_on_one_axis():
    """Turning a bent rod about the common axis of its clamps while spinning it back leaves both
    clamps and the isotropic energy unchanged: an exact zero mode the solve does not gauge."""
    st = stability_of(solved(clamped_clamped(0.7, elements=50)))
    assert [m["symmetry"] for m in st.zero_modes] == ["counter-spin"]
    assert abs(st.zero_modes[0]["eigenvalue"]) < 1e-7 and st.stable
    # no such symmetry when K1 != K2; the guess bends the rod about d2 (it bulges along d1 = x):
    soft = stability_of(solved(clamped_clamped(0.7, elements=50, K=(1.3, 1.0, 1.0))))  # K2 the smaller
    stiff = stability_of(solved(clamped_clamped(0.7, elements=50, K=(1.0, 1.3, 1.0))))  # K2 the larger
    assert soft.zero_modes == [] == stiff.zero_modes
    assert soft.stable and stiff.negative_eigenvalues == 1  # it would rather bend about the soft axis


# -- buckled modes ---------------------------------------------------------------------------


def test_first_clamped_mode_is_stable_and_the_s_shaped_second_unstable():
    """Ipopt, a minimiser, walks away from the S-shaped start to the first mode (or lands on
    the S only at its acceptable level, then polished); Newton on the first-order conditions
    (solver.method: newton) goes to the critical point nearest the start: the S."""
    first = rodopt.solve(build_scene(clamped_clamped(0.5, elements=80)))
    second = rodopt.solve(build_scene(clamped_clamped(0.5, elements=80, initial_guess={"mode": 2},
                                                      solver={"method": "newton", "second_opinion": "always"})))
    assert first.converged and second.converged, second.variational.message
    assert second.variational.status == "Newton_Converged" and second.variational.iterations <= 6
    e1, e2 = first.equilibrium, second.equilibrium
    mid = len(e2.s) // 2
    assert abs(e1.r[mid, 0]) > 0.3 and abs(e2.r[mid, 0]) < 1e-6  # symmetric arch, antisymmetric S
    assert e2.energy > e1.energy and e2.force[2] < e1.force[2] < 0  # higher energy, more compression
    assert first.variational.stability.stable
    s2 = second.variational.stability
    assert not s2.stable and s2.negative_eigenvalues == 2  # in its plane, and out of it
    assert s2.conjugate["agrees"] and s2.conjugate["count"] == 2  # along the shooting solution
    assert second.sections["cross_check"] == "agree", second.sections["comparison"]["agreement"]


# -- critical loads and twists against theory ------------------------------------------------


def _critical(mapping, param, to, steps=4):
    result = sweep(build_scene(mapping), param=param, to=to, steps=steps, method="arclength")
    assert result.completed, result.message
    first = result.bifurcations[0]
    assert first["negative_eigenvalues_before"] == 0 and first["negative_eigenvalues_after"] >= 1
    # stable up to it, unstable beyond it
    for row in result.rows:
        before = (row["parameter"] - first["parameter"]) * np.sign(to) < 0
        assert bool(row["stable"]) == before
    return first


@pytest.mark.parametrize("ends", ["clamped-clamped", "pinned-pinned", "clamped-free", "clamped-pinned"])
def test_euler_loads_for_each_end_type_converge_as_h2(ends):
    exact = euler_load(ends)
    Ns = np.array([16, 32, 64])
    errors = []
    for N in Ns:
        b = _critical(compressed(ends, 0.0, int(N)), "ends.end.force[2]", -1.3 * exact)
        assert b["kind"] == "bifurcation"
        errors.append(abs(-b["parameter"] - exact) / exact)
    assert errors[-1] < 2 * (np.sqrt(exact) / Ns[-1]) ** 2  # (lambda h)^2, lambda = sqrt(P/K)
    assert _fitted_order(errors, Ns) == pytest.approx(2, abs=0.15)


def test_twisted_clamped_rod_loses_stability_at_8_98682():
    exact = twisted_rod_critical_moment("clamped")
    Ns = np.array([16, 32, 64])
    errors = []
    for N in Ns:
        b = _critical(twisted("clamped", 0.0, int(N)), "ends.end.rotation.angle", 1.2 * exact)
        M = b["end_moment"][2]  # the twisting moment at the loss of stability, K3 = K = L = 1
        errors.append(abs(M - exact) / exact)
    assert errors[-1] < (exact / Ns[-1]) ** 2
    assert _fitted_order(errors, Ns) == pytest.approx(2, abs=0.15)


# -- the hook in solve, result.json and the CLI ---------------------------------------------


def test_stability_can_be_switched_off_and_is_reported_in_plain_words(tmp_path, root):
    scene = build_scene(clamped_clamped(0.8, elements=40, solver={"stability": False}))
    assert rodopt.solve(scene).variational.stability is None
    assert "stability" not in rodopt.solve(scene).to_dict()["variational"]
    path = tmp_path / "s.yaml"
    path.write_text("rod: {length: 1, stiffness: [1, 1, 1]}\nends:\n  start: {position: [0,0,0], rotation: identity}\n"
                    "  end: {position: [0,0,0.5], rotation: identity}\ndiscretisation: {elements: 80}\n"
                    "initial_guess: {mode: 2}\nsolver: {method: newton, second_opinion: always}\n")
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-m", "rodopt", "run", str(path), "--out", str(tmp_path / "run"), "--no-render"],
                         cwd=root, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "UNSTABLE" in out.stdout and "Morse index" in out.stdout
    saved = json.loads((tmp_path / "run" / "result.json").read_text())["variational"]["stability"]
    assert saved["stable"] is False and saved["negative_eigenvalues"] >= 1
    assert saved["conjugate_points"]["agrees"] and "shooting" in saved["conjugate_points"]["along"]
    report = (tmp_path / "run" / "report.md").read_text()
    assert "## Stability" in report and "Unstable:" in report and "conjugate points in (0, L)" in report
    with pytest.raises(rodopt.SceneError, match="solver.stability"):
        build_scene(clamped_clamped(0.8, solver={"stability": "yes"}))


def test_twisted_rod_between_joints_that_hold_only_the_twist_semi_tangential_greenhill():
    """Moment-free pins cannot carry a twisting moment (m3 is constant and vanishes at such
    ends), and Greenhill's 2 pi belongs to a dead axial couple, which has no potential. The
    conservative ball joint that transmits torque holds the end's twist and lets it swing
    (v.q(end) = 0 with v = Q (e3, 0): the swing-twist split of a constant-velocity joint); its
    reaction couple turns by half the end's tilt, a semi-tangential couple. Scenes have no
    such end, so the NLP is built by hand here, and the inertia of the same reduced Hessian
    against the linearised theory, h^2."""
    from rodopt.variational.kkt import KKTSystem, newton
    from rodopt.geometry import quaternion as quat
    from rodopt.stability.inertia import count_below, orthonormal_rows
    from rodopt.variational.sparsity import to_scipy
    from rodopt.variational.mesh import uniform_mesh
    from rodopt.variational.nlp import Layout, Problem

    def critical(N):
        layout = Layout(elements=N, clamp_start=False, clamp_end=False, chord=(0, 1), frame_gauges=(0, N))
        problem, mesh = Problem(layout), uniform_mesh(1.0, N)

        def unstable(phi):
            v = [quat.multiply(quat.from_rotation_vector([0, 0, a]), [0, 0, 1.0, 0]) for a in (0.0, phi)]
            p = problem.params.pack({"h": mesh.h, "material": np.ones((3, N)), "uhat": np.zeros((3, N)), "w": np.zeros((3, N)),
                                     "chord_target": np.zeros(2), "frame_gauge": np.column_stack(v)})
            straight = quat.from_rotation_vector(np.outer(mesh.nodes * phi, [0, 0, 1.0])).ravel()
            sol = newton(KKTSystem.of(problem), straight, np.zeros(layout.n_g), p, tol=1e-12)
            assert sol.converged
            red = reduced_hessian(problem, sol.x, p, sol.lam)
            _, J = problem.derivatives["jac_g"](sol.x, p)
            joints = np.asarray((to_scipy(J).tocsr()[layout.row_slices()["frame_gauge"]] @ red.basis).todense())
            return count_below(red.A, orthonormal_rows(np.vstack([red.C, joints])), -1e-9) > 0

        lo, hi = 3.0, 8.0
        assert not unstable(lo) and unstable(hi)
        while hi - lo > 1e-9:
            lo, hi = (lo, 0.5 * (lo + hi)) if unstable(0.5 * (lo + hi)) else (0.5 * (lo + hi), hi)
        return lo  # -> M L/K as h -> 0: K3 = K = L = 1, and the straight rod twists uniformly

    exact = twisted_rod_critical_moment("semi-tangential")
    Ns = np.array([16, 32, 64])
    errors = [abs(critical(int(N)) - exact) / exact for N in Ns]
    assert errors[-1] < (exact / Ns[-1]) ** 2
    assert _fitted_order(errors, Ns) == pytest.approx(2, abs=0.15)
    assert exact < twisted_rod_critical_moment("ball-jointed") < twisted_rod_critical_moment("clamped")


# -- the Hamiltonian side: conjugate points -----------------------------------------------------


def always(mapping: dict) -> dict:
    """The scene with the conjugate-point test forced (solver.second_opinion: always)."""
    return {**mapping, "solver": {**mapping.get("solver", {}), "second_opinion": "always"}}


def test_the_conjugate_point_test_runs_where_the_label_is_near_a_zero_eigenvalue():
    """auto: skipped, and said so, where the eigenvalue nearest zero is far from it (a column
    at 60 % of Euler's load); run at 99 % of it, where the label is in doubt; always and
    never do as they say."""
    far = rodopt.solve(build_scene(compressed("clamped-free", 0.6 * np.pi**2 / 4, 40))).variational.stability
    assert far.stable and far.conjugate["skipped"] and not far.conjugate["applies"]
    assert "far from zero" in far.conjugate["reason"] and "second_opinion: always" in far.conjugate["reason"]
    assert abs(min(far.smallest_eigenvalues, key=abs)) > SECOND_OPINION_MARGIN * far.scale
    near = rodopt.solve(build_scene(compressed("clamped-free", 0.99 * np.pi**2 / 4, 40))).variational.stability
    assert near.conjugate["applies"] and near.conjugate["agrees"] and near.conjugate["count"] == 0
    forced = rodopt.solve(build_scene(always(compressed("clamped-free", 0.6 * np.pi**2 / 4, 40)))).variational.stability
    assert forced.conjugate["applies"] and forced.conjugate["agrees"]
    never = compressed("clamped-free", 0.99 * np.pi**2 / 4, 40)
    never["solver"] = {**never.get("solver", {}), "second_opinion": "never"}
    assert rodopt.solve(build_scene(never)).variational.stability.conjugate["skipped"]
    with pytest.raises(rodopt.SceneError, match="solver.second_opinion"):
        build_scene({**never, "solver": {"second_opinion": "sometimes"}})


@pytest.mark.parametrize("name, mapping", [
    ("first clamped mode", clamped_clamped(0.5, elements=80)),
    ("S-shaped second mode", clamped_clamped(0.5, elements=80, initial_guess={"mode": 2}, solver={"method": "newton"})),
    ("planar arch past its out-of-plane loss", clamped_clamped(0.1, elements=80)),
    ("planar arch past the ends crossing", clamped_clamped(-0.2, elements=80)),
    ("straight, below 4 pi^2", compressed("clamped-clamped", 0.9 * 4 * np.pi**2, 60)),
    ("straight, above 4 pi^2", compressed("clamped-clamped", 1.1 * 4 * np.pi**2, 60)),
    ("cantilever above pi^2/4", compressed("clamped-free", 1.2 * np.pi**2 / 4, 60)),
    ("twisted below", twisted("clamped", 8.5, 60)),
    ("twisted above", twisted("clamped", 9.4, 60)),
])
def test_conjugate_points_agree_with_the_inertia(name, mapping):
    st = rodopt.solve(build_scene(always(mapping))).variational.stability
    c = st.conjugate
    assert c["applies"] and c["agrees"], (name, c, st.negative_eigenvalues)
    assert c["count"] == st.negative_eigenvalues


def test_first_conjugate_point_of_a_straight_rod_is_where_its_length_would_be_critical():
    """On a straight rod the start state is exact at any mesh, and the first conjugate point
    s* is the length at which this load (or twist) would be the critical one."""
    from analytic import _tan_root
    from rodopt.stability.conjugate import conjugate_points_of

    x = _tan_root()
    for ends, root in (("clamped-free", np.pi / 2), ("clamped-clamped", 2 * np.pi), ("clamped-pinned", x)):
        P = 1.3 * euler_load(ends)
        scene = build_scene(compressed(ends, P, 40))
        test = conjugate_points_of(scene, solved(compressed(ends, P, 40)).equilibrium)
        assert test.points[0]["s"] == pytest.approx(root / np.sqrt(P), rel=1e-8), ends
        assert test.points[0]["multiplicity"] == 2  # bending in x and in y
    e = solved(twisted("clamped", 9.4, 40)).equilibrium
    test = conjugate_points_of(build_scene(twisted("clamped", 9.4, 40)), e)
    M = e.m[0, 2]  # the twisting moment of the state integrated
    assert test.points[0]["s"] * M == pytest.approx(twisted_rod_critical_moment("clamped"), rel=1e-8)
    pinned = rodopt.solve(build_scene(pinned_pinned(0.8, elements=40))).variational.stability.conjugate
    assert not pinned["applies"] and "symmetry" in pinned["reason"]


def test_greenhill_two_pi_from_adjacent_equilibria_of_the_jacobi_equations():
    """Ball-jointed ends with a dead axial couple M (Greenhill): a load without potential,
    so no energy and no reduced Hessian exist for it, but adjacent equilibria do. Along the
    straight twisted state, the Jacobi fields of (7.159) that leave s = 0 with the position
    held and the fixed-frame moment unchanged (dm_body = -dtheta x m) reach, at the first s*
    where the same conditions can be met again, s* M/K = 2 pi. The rigid turn about the axis
    meets them everywhere (a symmetry), and so does an axial force on the inextensible
    straight rod (its tension is indeterminate): their start fields (dtheta_3, dn_3) and the
    rows they satisfy identically (the axial moment, by the m3 integral, and dr_3, second
    order) are left out: a 4 x 4 problem in the lateral deflections."""
    from rodopt.geometry import quaternion as quat
    from rodopt.stability.conjugate import NU, Q, STATE, _conjugate_momentum_jacobian, _integrate

    M, K = 3.0, 1.0
    scene = build_scene({"rod": {"length": 4.0, "stiffness": [K, K, K]},
                         "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}}})
    q0 = np.array([0.0, 0.0, 0.0, 1.0])
    m0 = np.array([0.0, 0.0, M])
    nu0 = 2 * np.einsum("i,ijl,l->j", m0, quat.B, q0)
    x0 = np.concatenate([np.zeros(3), q0, np.zeros(3), nu0])
    dq_dth, d_r, d_th, d_n, d_m = _conjugate_momentum_jacobian(np.zeros(3), q0, np.zeros(3), m0)
    cols = []
    for j in range(2):  # position held: the force is free
        v = np.zeros(STATE)
        v[7 + j] = 1.0
        v[NU] = d_n[:, j]
        cols.append(v)
    for i in range(2):  # the frame is free and the dead couple keeps its fixed-frame components
        v = np.zeros(STATE)
        v[Q] = dq_dth[:, i]
        v[NU] = d_th[:, i] + d_m @ (-np.cross(np.eye(3)[i], m0))
        cols.append(v)
    Y0 = np.column_stack(cols)
    sol = _integrate(scene, x0, Y0)
    assert sol.status == 0

    def smallest_singular_value(s):
        z = sol.sol(s)
        x, Y = z[:STATE], z[STATE:].reshape(STATE, 4)
        q, nu = x[Q], x[NU]
        m = 0.5 * np.einsum("j,ijl,l->i", nu, quat.B, q)
        Bq = np.einsum("ijl,l->ij", quat.B, q)
        Bnu = np.einsum("ijl,l->ij", quat.B, nu)
        rows = [np.eye(STATE)[j] for j in range(2)]  # dr = 0
        for i in range(2):  # d(mbar) = R (dm + dtheta x m) = 0, dtheta_j = 2 (B_j q).dq
            b = np.zeros(STATE)
            b[NU] = 0.5 * Bq[i]
            b[Q] = -0.5 * Bnu[i]
            for j in range(3):
                for k in range(3):
                    eps = np.linalg.det(np.eye(3)[[i, j, k]])
                    b[Q] += eps * m[k] * 2 * Bq[j]
            rows.append(b)
        D = np.vstack(rows) @ Y
        return np.linalg.svd(D * np.r_[[1.0] * 2, [1 / K] * 2][:, None], compute_uv=False)[-1]

    from scipy.optimize import minimize_scalar

    grid = np.linspace(0.5, 3.5, 301)
    values = [smallest_singular_value(s) for s in grid]
    i = int(np.argmin(values))
    s_star = minimize_scalar(smallest_singular_value, bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                             options={"xatol": 1e-12}).x
    assert smallest_singular_value(s_star) < 1e-8 * max(values)
    assert s_star * M / K == pytest.approx(twisted_rod_critical_moment("ball-jointed"), rel=1e-8), s_star * M / K
    before = [v for v, s in zip(values, grid) if s < s_star - 0.05]
    assert min(before) > 1e-3 * max(values)  # no adjacent equilibrium before s*
