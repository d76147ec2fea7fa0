"""Loads along the rod (issue 15): self-weight, distributed and interior point forces through
both formulations, against small-deflection beam theory, an independent solution of the
Kirchhoff equations, Greenhill's heavy column and the inextensible catenary."""

import numpy as np
import pytest
from analytic import greenhill_weight, heavy_cantilever_bvp, planar_cantilever_bvp
from scipy.optimize import brentq

import rodopt
from rodopt.continuation import sweep
from rodopt.geometry import quaternion as quat
from rodopt.scene import SceneError, build_scene
from rodopt.scene.loads import load_model
from rodopt.stability import second_opinion, stability_of
from rodopt.variational.mesh import scene_mesh
from rodopt.variational.solve import solve_variational


def scene(loads, *, start=None, end=None, N=40, K=1.0, L=1.0, hamiltonian=False, **more):
    d = {"rod": {"length": L, "stiffness": [K, K, K]},
         "ends": {"start": start if start is not None else {"position": [0, 0, 0], "rotation": "identity"},
                  "end": end if end is not None else {}},
         "loads": loads, "discretisation": {"elements": N}, "hamiltonian": {"enabled": hamiltonian}, **more}
    return build_scene(d)


ALWAYS = {"second_opinion": "always"}  # tests of the conjugate-point test itself: by default it is skipped far from zero


def slope(h, err):
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# -- scenes ------------------------------------------------------------------------------------


@pytest.mark.parametrize("loads, key", [
    ({"point": [{"s": 1.0, "force": [1, 0, 0]}]}, "loads.point[0].s"),
    ({"point": [{"s": 0.0, "force": [1, 0, 0]}]}, "loads.point[0].s"),
    ({"point": [{"s": 0.5, "force": [1, 0, float("nan")]}]}, "loads.point[0].force"),
    ({"distributed": [{"force_per_length": [1, 0, 0], "from": 0.6, "to": 0.2}]}, "loads.distributed[0].to"),
    ({"distributed": [{"force_per_length": [1, 0, 0], "from": 0.5, "to": 0.5}]}, "loads.distributed[0].to"),
    ({"distributed": [{"force_per_length": [1, 0, 0], "to": 1.5}]}, "loads.distributed[0].to"),
    ({"distributed": [{"force_per_length": [1, 0, float("inf")]}]}, "loads.distributed[0].force_per_length"),
    ({"distributed": [{"force_per_length": {"s": [0, 0.5], "values": [[1, 0, 0], [2, 0, 0]]}}]},
     "loads.distributed[0].force_per_length.s"),
    ({"distributed": [{"force_per_lenght": [1, 0, 0]}]}, "loads.distributed[0].force_per_lenght"),
    ({"gravity": {"weight_per_length": -1.0}}, "loads.gravity.weight_per_length"),
    ({"gravity": {"weight_per_length": 1.0, "direction": [0, 0, 0]}}, "loads.gravity.direction"),
    ({"gravity": {"weight_per_length": True}}, "loads.gravity.weight_per_length"),
])
def test_bad_loads_are_refused_naming_the_key(loads, key):
    with pytest.raises(SceneError) as e:
        scene(loads)
    assert e.value.path == key and "\n" not in str(e.value)


def test_a_mesh_too_coarse_for_its_load_positions_is_refused():
    loads = {"point": [{"s": 0.3, "force": [1, 0, 0]}, {"s": 0.6, "force": [1, 0, 0]}]}
    with pytest.raises(SceneError) as e:
        scene(loads, N=2)
    assert e.value.path == "discretisation.elements"
    assert len(scene_mesh(scene(loads, N=3)).nodes) == 4


def test_the_mesh_has_nodes_at_point_loads_and_range_ends_and_stays_uniform_where_it_can():
    sc = scene({"point": [{"s": 0.37, "force": [1, 0, 0]}],
                "distributed": [{"force_per_length": [0, 0, -1], "from": 0.1, "to": 0.75}]}, N=50)
    nodes = scene_mesh(sc).nodes
    for s in (0.1, 0.37, 0.75):
        assert np.min(np.abs(nodes - s)) == 0.0
    assert len(nodes) == 51 and np.all(np.diff(nodes) > 0)
    h = np.diff(nodes)
    assert h.max() / h.min() < 1.3  # pieces in proportion to their lengths
    on_grid = scene({"point": [{"s": 0.5, "force": [1, 0, 0]}]}, N=40)
    assert np.allclose(scene_mesh(on_grid).nodes, np.linspace(0, 1, 41), atol=1e-15)


def test_load_model_integrates_a_table_and_a_range_exactly():
    sc = scene({"distributed": [{"force_per_length": {"s": [0.2, 0.6], "values": [[0, 0, 1], [0, 0, 3]]},
                                 "from": 0.2, "to": 0.6}],
                "gravity": {"weight_per_length": 2.0, "direction": [0, 0, -5]},
                "point": [{"s": 0.5, "force": [1, 0, 0]}]})
    m = load_model(sc)
    # int_0.2^0.6 (1 + 5 (s - 0.2)) ds = 0.8, gravity -2, the point force
    assert np.allclose(m.total(), [1.0, 0.0, 0.8 - 2.0], rtol=0, atol=1e-15)
    nodes = np.linspace(0, 1, 11)
    F, G = m.element_integrals(nodes)
    # element [0.2, 0.3]: gravity -0.2 (half at the far node), the ramp h (1 + 0.25) and h (1/2 + 0.5/3)
    assert F[2, 2] == pytest.approx(-0.2 + 0.125, abs=1e-15)
    assert G[2, 2] == pytest.approx(-0.1 + 0.1 * (0.5 + 0.5 / 3), abs=1e-15)
    n = m.force_along(np.zeros(3), np.array([0.5, 0.5]), side="left")[0]
    n_right = m.force_along(np.zeros(3), np.array([0.5]), side="right")[0]
    assert np.allclose(n - n_right, [1, 0, 0])  # n(s_p+) = n(s_p-) - P


# -- small deflections ---------------------------------------------------------------------


def cantilever(w, N):
    """Clamped along +z at s = 0, a uniform transverse load w along x, the tip free."""
    return scene({"distributed": [{"force_per_length": [w, 0, 0]}]}, N=N)


def test_cantilever_under_a_uniform_load_small_deflection():
    """Tip w L^4/(8K), clamp moment w L^2/2, deflection curve w (s^4 - 4 L s^3 + 6 L^2 s^2)/(24 K)
    with w L^3/K = 1e-3, where the nonlinear correction (order (w L^3/K)^2, ~1e-8) is far below
    the mesh error of the curve. The tip itself comes out exact in linear theory at every N
    (nodal superconvergence of this determinate beam): its error is the nonlinear correction,
    which extrapolation in the load removes."""
    w, L, K = 1e-3, 1.0, 1.0
    Ns = (8, 16, 32, 64)
    curve = []
    for N in Ns:
        e = solve_variational(cantilever(w, N)).equilibrium
        exact = w * (e.s**4 - 4 * L * e.s**3 + 6 * L**2 * e.s**2) / (24 * K)
        curve.append(np.max(np.abs(e.r[:, 0] - exact)) / (w * L**4 / (8 * K)))
        assert e.end_position[0] == pytest.approx(w * L**4 / (8 * K), rel=3e-8)
        assert e.start_moment[1] == pytest.approx(w * L**2 / 2, rel=1e-8)
        assert np.allclose(e.force, [w * L, 0, 0], atol=1e-15) and np.allclose(e.n_along[-1], 0, atol=1e-15)
    assert slope(1 / np.array(Ns), curve) == pytest.approx(2.0, abs=0.05)
    assert curve[-1] < 1e-3
    tips = [solve_variational(cantilever(a, 16)).equilibrium.end_position[0] / a for a in (w, 2 * w)]
    assert (4 * tips[0] - tips[1]) / 3 == pytest.approx(L**4 / (8 * K), rel=1e-9)


def pin_roller(loads, N):
    """Pinned at s = 0, a roller at s = L (x and y held, free along the axis z)."""
    return scene(loads, start={"position": [0, 0, 0]}, end={"position": [0, 0, None]}, N=N,
                 initial_guess={"bend_direction": [1, 0, 0]})


@pytest.mark.parametrize("kind, exact", [("point", 1 / 48), ("uniform", 5 / 384)])
def test_pin_roller_beam_small_deflection_converges_with_order_two(kind, exact):
    """Mid-span deflection P L^3/(48 K) under a mid-span point load, 5 w L^4/(384 K) under a
    uniform one (load 1e-3: the nonlinear correction ~1e-9 of the deflection is far below the
    mesh error), reactions P/2 (w L/2) at each support."""
    P = 1e-3
    loads = {"point": [{"s": 0.5, "force": [P, 0, 0]}]} if kind == "point" else {"distributed": [{"force_per_length": [P, 0, 0]}]}
    Ns = np.array([8, 16, 32, 64])
    errors = []
    for N in Ns:
        r = solve_variational(pin_roller(loads, int(N)))
        assert r.converged
        e = r.equilibrium
        mid = e.r[N // 2, 0]
        assert e.s[N // 2] == 0.5
        errors.append(abs(mid / (P * exact) - 1))
        # the reactions are chord multipliers: as exact as Ipopt's tol (1e-10) makes them
        assert np.allclose(e.force, [P / 2, 0, 0], rtol=0, atol=1e-10)
        assert np.allclose(e.n_along[-1], [-P / 2, 0, 0], rtol=0, atol=1e-10)
    assert slope(1 / Ns, errors) == pytest.approx(2.0, abs=0.05)
    assert errors[-1] < 2 / Ns[-1] ** 2


def test_clamped_clamped_beam_under_a_uniform_load_small_deflection():
    """Both ends clamped (the far one free to slide along the axis, as beam theory assumes):
    mid-span w L^4/(384 K), end moments w L^2/12 (hogging at both ends), reactions w L/2 each;
    the mid-span deflection and the end moments converge with order 2 (w L^3/K = 1e-3: the
    nonlinear correction is far below the mesh error)."""
    w = 1e-3
    Ns = np.array([8, 16, 32, 64])
    mid, moment = [], []
    for N in Ns:
        e = solve_variational(scene({"distributed": [{"force_per_length": [w, 0, 0]}]},
                                    end={"position": [0, 0, None], "rotation": "identity"}, N=int(N))).equilibrium
        mid.append(abs(e.r[N // 2, 0] / (w / 384) - 1))
        moment.append(max(abs(e.start_moment[1] / (w / 12) - 1), abs(e.end_moment[1] / (w / 12) - 1)))
        assert np.allclose(e.force, [w / 2, 0, 0], rtol=0, atol=1e-12) and np.allclose(e.n_along[-1], [-w / 2, 0, 0], atol=1e-12)
    assert slope(1 / Ns, mid) == pytest.approx(2.0, abs=0.05) and slope(1 / Ns, moment) == pytest.approx(2.0, abs=0.05)
    assert mid[-1] < 4.4 / Ns[-1] ** 2 and moment[-1] < 1.1 / Ns[-1] ** 2  # leading terms 4 h^2 and h^2 (L = 1)


def test_cantilever_with_a_point_load_at_mid_span_small_deflection():
    """P at s = L/2 on a cantilever: deflection P L^3/(24 K) under the load, 5 P L^3/(48 K) at
    the tip (the free half stays straight), clamp moment P L/2; order 2 on the deflections."""
    P = 1e-3
    Ns = np.array([8, 16, 32, 64])
    tip, under = [], []
    for N in Ns:
        e = solve_variational(scene({"point": [{"s": 0.5, "force": [P, 0, 0]}]}, N=int(N))).equilibrium
        tip.append(abs(e.end_position[0] / (5 * P / 48) - 1))
        under.append(abs(e.r[N // 2, 0] / (P / 24) - 1))
        assert e.start_moment[1] == pytest.approx(P / 2, rel=1e-7)
        assert np.allclose(e.n_along[N // 2 + 1:], 0, atol=1e-15)  # nothing beyond the load
    assert slope(1 / Ns, tip) == pytest.approx(2.0, abs=0.05) and slope(1 / Ns, under) == pytest.approx(2.0, abs=0.05)
    assert tip[-1] < 1 / Ns[-1] ** 2


def test_pin_pin_beam_under_a_triangular_load_from_a_table_both_formulations():
    """f = w0 s/L from a table in s on a pinned-pinned beam (axis free at one pin): mid-span
    5 w0 L^4/(768 K) (half of the uniform load's, by symmetry), reactions w0 L/6 at s = 0 and
    w0 L/3 at s = L (which tell the table's direction); the variational deflection with order 2,
    the Hamiltonian shooting (f linear inside each interval) to linear theory at every mesh."""
    from rodopt.hamiltonian import solve_hamiltonian

    w0 = 1e-3
    loads = {"distributed": [{"force_per_length": {"s": [0, 1], "values": [[0, 0, 0], [w0, 0, 0]]}}]}
    Ns = np.array([8, 16, 32, 64])
    errors = []
    for N in Ns:
        sc = pin_roller(loads, int(N))
        e = solve_variational(sc).equilibrium
        errors.append(abs(e.r[N // 2, 0] / (5 * w0 / 768) - 1))
        assert np.allclose(e.force, [w0 / 6, 0, 0], rtol=0, atol=1e-11)
        assert np.allclose(e.n_along[-1], [-w0 / 3, 0, 0], rtol=0, atol=1e-11)
    assert slope(1 / Ns, errors) == pytest.approx(2.0, abs=0.05) and errors[-1] < 2 / Ns[-1] ** 2
    h = solve_hamiltonian(sc, e)
    assert h.converged, h.message
    x = h.equilibrium.s
    exact = w0 * x * (7 - 10 * x**2 + 3 * x**4) / 360  # the deflection curve of linear theory
    assert np.max(np.abs(h.equilibrium.r[:, 0] - exact)) < 1e-6 * np.max(exact)  # nonlinear: (w0 L^3/K)^2
    assert np.allclose(h.equilibrium.force, [w0 / 6, 0, 0], rtol=0, atol=1e-12)
    assert np.allclose(h.equilibrium.n_along[-1], [-w0 / 3, 0, 0], rtol=0, atol=1e-12)


# -- large deflection: an independent solution --------------------------------------------


def test_heavy_cantilever_large_deflection_both_formulations_against_the_elastica():
    """w L^3/K = 3 with a tip force (0.5, 0, -1): the Hamiltonian shooting meets the independent
    solution to its tolerance, the variational one to its O(h^2), and the cross-check agrees."""
    w, F = 3.0, np.array([0.5, 0.0, -1.0])
    tip, m0 = heavy_cantilever_bvp(w, F)
    sc = scene({"gravity": {"weight_per_length": w, "direction": [-1, 0, 0]}}, end={"force": F.tolist()}, N=40,
               hamiltonian=True)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["cross_check"] == "agree", d["comparison"]["agreement"]
    h = result.sections["hamiltonian"].equilibrium
    v = result.variational.equilibrium
    assert np.max(np.abs(h.end_position - tip)) < 1e-8 and np.max(np.abs(h.start_moment - m0)) < 1e-8
    assert np.allclose(v.force, F + [-w, 0, 0], atol=1e-12) and np.allclose(h.force, v.force, atol=1e-9)
    assert np.allclose(h.n_along[-1], F, atol=1e-9)
    lam_h2 = (np.sqrt(np.linalg.norm(v.force)) / 40) ** 2
    assert np.max(np.abs(v.end_position - tip)) < lam_h2
    assert np.max(np.abs(v.start_moment - m0)) < lam_h2 * np.linalg.norm(m0)
    c = d["comparison"]
    # the shooting's balance measured on its 41 samples: by centred differences (h^2) in the
    # body frame, integrated between samples (Simpson, h^4) in the fixed one
    assert c["balance_residual"]["hamiltonian"] < lam_h2 * np.linalg.norm(v.force)
    assert c["fixed_frame_balance_residual"]["hamiltonian"] < 1e-5 * np.linalg.norm(v.force)
    drift = c["integrals_drift_by_solution"]
    assert drift["n"]["hamiltonian"] < 1e-12  # n + int f, exact for a linear load
    assert drift["H"]["hamiltonian"] < 1e-10  # uniform rod, uniform load: H + f.r conserved
    assert drift["moment"]["hamiltonian"] < 1e-7 and drift["gauge"]["hamiltonian"] < 1e-7  # Simpson in the samples


def test_cantilever_under_a_triangular_load_large_deflection_both_formulations_against_the_elastica():
    """f = -w (s/L) e_x from a table, w L^3/K = 6, clamped along z: n(s) = -w (L^2 - s^2)/(2L) e_x
    in closed form, the planar Kirchhoff equations solved independently (solve_bvp); the
    Hamiltonian shooting meets them to its tolerance (its f is linear inside each interval), the
    variational solve to its O(h^2)."""
    w = 6.0
    tip, m0 = planar_cantilever_bvp(lambda s: (-w * (1 - s**2) / 2, 0 * s))
    sc = scene({"distributed": [{"force_per_length": {"s": [0, 1], "values": [[0, 0, 0], [-w, 0, 0]]}}]}, N=40,
               hamiltonian=True)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["cross_check"] == "agree", d["comparison"]["agreement"]
    h, v = result.sections["hamiltonian"].equilibrium, result.variational.equilibrium
    assert np.max(np.abs(h.end_position - tip)) < 1e-8 and np.max(np.abs(h.start_moment - m0)) < 1e-8
    assert np.allclose(h.n_along[:, 0], -w * (1 - h.s**2) / 2, rtol=0, atol=1e-9)
    coarse = solve_variational(sc.replace("discretisation.elements", 20)).equilibrium
    for name, exact in (("end_position", tip), ("start_moment", m0)):
        errors = [np.linalg.norm(getattr(e, name) - exact) for e in (coarse, v)]
        assert np.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.05), name
        assert errors[1] < (np.sqrt(w / 2) / 40) ** 2 * np.linalg.norm(exact), name  # the (lambda h)^2 model


def test_a_heavy_rod_hanging_from_a_pin_is_straight_with_tension_w_times_the_length_below():
    """Pinned at its top, free below, its own weight w along -z: r(s) = -s e_z and the tension
    n.d3 = w (L - s), exactly on any mesh and in both formulations; stable."""
    w = 2.0
    sc = scene({"gravity": {"weight_per_length": w}}, start={"position": [0, 0, 0]}, N=16, hamiltonian=True)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["variational"]["stability"]["stable"]
    for e in (result.variational.equilibrium, result.sections["hamiltonian"].equilibrium):
        assert np.allclose(e.r, np.column_stack([0 * e.s, 0 * e.s, -e.s]), rtol=0, atol=1e-10)
        tension = np.sum(e.n_along * quat.d3(e.q), axis=1)
        assert np.allclose(tension, w * (1 - e.s), rtol=0, atol=1e-10)


def test_point_loads_next_to_the_ends_are_solved_and_checked_without_a_step_per_gap():
    """Point loads at s = 1e-6 L and L - 1e-6 L: the mesh puts an element of 1e-6 L at each end;
    the conjugate-point test used to limit its step to the shortest gap between breakpoints
    (a million steps: it never finished), it now integrates piecewise. The tip load is
    Bisshopp-Drucker's at alpha = 1 (delta/L = 0.301720773800, THEORY.md) to O(1e-6)."""
    eps = 1e-6
    sc = scene({"point": [{"s": eps, "force": [1.0, 0, 0]}, {"s": 1 - eps, "force": [0, 1.0, 0]}]}, N=20,
               hamiltonian=True, solver=ALWAYS)
    h = np.diff(scene_mesh(sc).nodes)
    assert h[0] == pytest.approx(eps) and h[-1] == pytest.approx(eps)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["cross_check"] == "agree", d["comparison"]["agreement"]
    opinion = result.variational.stability.conjugate
    assert opinion["applies"] and opinion["agrees"] and opinion["count"] == 0, opinion
    assert result.sections["hamiltonian"].equilibrium.end_position[1] == pytest.approx(0.301720773800, abs=1e-5)
    assert result.variational.equilibrium.end_position[1] == pytest.approx(0.301720773800, abs=(1.2 / 20) ** 2)


def test_richardson_extrapolation_keeps_order_four_with_a_point_load_off_the_uniform_nodes():
    """A point load at s = L/3 with N = 25, 50, 100: the pieces either side of it get 8 + 17,
    16 + 34, 32 + 68 elements (N and 2N nested, every h halved), so (4 A_h/2 - A_h)/3 removes
    the h^2 term; with the largest-remainder split of each N (17 + 33 at N = 50) it fell like
    h^3. The reference is the Hamiltonian shooting."""
    from rodopt.hamiltonian import solve_hamiltonian

    loads = {"point": [{"s": 1 / 3, "force": [1.5, 0, 0]}], "gravity": {"weight_per_length": 1.0, "direction": [1, 0, 0]}}
    tips = {}
    for N in (25, 50, 100):
        sc = scene(loads, end={"force": [0, 0, -0.5]}, N=N)
        tips[N] = solve_variational(sc).equilibrium
    assert np.array_equal(scene_mesh(scene(loads, N=50)).nodes[::2], scene_mesh(scene(loads, N=25)).nodes)
    ref = solve_hamiltonian(scene(loads, end={"force": [0, 0, -0.5]}, N=25), tips[25]).equilibrium.end_position
    plain = [np.linalg.norm(tips[N].end_position - ref) for N in (25, 50, 100)]
    extrapolated = [np.linalg.norm((4 * tips[b].end_position - tips[a].end_position) / 3 - ref) for a, b in ((25, 50), (50, 100))]
    assert np.log2(plain[0] / plain[1]) == pytest.approx(2.0, abs=0.05)
    assert np.log2(extrapolated[0] / extrapolated[1]) == pytest.approx(4.0, abs=0.2)


# -- Greenhill's heavy column --------------------------------------------------------------


def column(w, N=40):
    return scene({"gravity": {"weight_per_length": w}}, N=N, solver=ALWAYS)


@pytest.mark.parametrize("share", [0.9, 1.1])
def test_the_upright_heavy_column_is_stable_below_greenhill_and_unstable_above(share):
    """The straight column (the solve started straight stays there: it is a critical point at
    every weight) has Morse index 0 below w L^3/K = 7.8373 and 2 above it (two bending planes),
    and the conjugate points of the Jacobi equations with n' = -f count the same."""
    w = share * greenhill_weight()
    sc = column(w)
    r = solve_variational(sc, guess=np.tile(quat.IDENTITY, (41, 1)))
    assert r.converged and np.allclose(r.equilibrium.r[:, :2], 0, atol=1e-12)
    assert np.allclose(r.equilibrium.n_along[:, 2], -w * (1 - r.equilibrium.s), atol=1e-12)
    st = stability_of(r)
    test = second_opinion(st, sc, r.equilibrium, r.gauges)
    assert st.stable == (share < 1) and st.negative_eigenvalues == (0 if share < 1 else 2)
    assert test["applies"] and test["agrees"] and test["count"] == st.negative_eigenvalues
    if share > 1:
        assert test["conjugate_points"][0]["multiplicity"] == 2


@pytest.mark.parametrize("share", [0.9, 1.1])
def test_a_column_loaded_at_mid_height_buckles_at_the_euler_load_of_its_lower_half(share):
    """An axial point load P at s = L/2 on a column clamped at its foot: the upper half carries
    nothing, so the column buckles at P (L/2)^2/K = pi^2/4. The labels change there, and the
    Jacobi fields, integrated across the jump of n, count the same conjugate points."""
    P = share * np.pi**2  # (pi^2/4) K/(L/2)^2
    sc = scene({"point": [{"s": 0.5, "force": [0, 0, -P]}]}, N=40, solver=ALWAYS)
    r = solve_variational(sc, guess=np.tile(quat.IDENTITY, (41, 1)))
    st = stability_of(r)
    test = second_opinion(st, sc, r.equilibrium, r.gauges)
    assert st.negative_eigenvalues == (0 if share < 1 else 2)
    assert test["applies"] and test["agrees"], test
    assert np.allclose(r.equilibrium.n_along[[0, 20, 21, 40], 2], [-P, -P, 0, 0], atol=1e-12)


def test_a_sweep_in_the_weight_locates_greenhills_load_with_order_two():
    """rodopt.continuation along loads.gravity.weight_per_length: the Morse index changes at the
    discrete critical weight, which approaches 7.8373 like h^2."""
    exact = greenhill_weight()
    found = []
    for N in (20, 40):
        r = sweep(column(7.0, N), param="loads.gravity.weight_per_length", to=8.5, steps=2)
        assert r.completed, r.message
        (b,) = r.bifurcations
        assert b["kind"] == "bifurcation" and b["multiplicity"] == 2
        found.append(b["parameter"])
    errors = np.abs(np.array(found) / exact - 1)
    assert np.all(errors < 1 / np.array([20, 40]) ** 2)
    assert np.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.1)


# -- the catenary --------------------------------------------------------------------------


def catenary(span, length, w):
    """The inextensible catenary between two points at the same height: z = a (cosh((x - D/2)/a)
    - cosh(D/(2a))) with the length 2 a sinh(D/(2a)) = L; sag a (cosh(D/(2a)) - 1)."""
    x = brentq(lambda x: np.sinh(x) / x - length / span, 1e-9, 50.0)
    a = span / (2 * x)
    return a, a * (np.cosh(x) - 1)


def hanging(K, N, span=0.8):
    return scene({"gravity": {"weight_per_length": 1.0}}, start={"position": [0, 0, 0]},
                 end={"position": [span, 0, 0]}, K=K, N=N, initial_guess={"bend_direction": [0, 0, -1]})


def test_a_soft_rod_between_two_pins_hangs_as_the_catenary_as_its_stiffness_goes_to_zero():
    """A rod of weight 1 per length between pins 0.8 L apart: the mid-span sag (each stiffness
    on two meshes resolving its boundary layers sqrt(K/T), Richardson in h) tends to the
    catenary's, the bending correction falling like K; the hanging rod is stable."""
    a, sag = catenary(0.8, 1.0, 1.0)
    Ks, errors = (1e-4, 1e-5, 1e-6), []
    for K, N in zip(Ks, (128, 256, 512)):
        sags = []
        for n in (N, 2 * N):
            r = solve_variational(hanging(K, n))
            assert r.converged
            sags.append(-r.equilibrium.r[n // 2, 2])
        errors.append(abs((4 * sags[1] - sags[0]) / 3 / sag - 1))
    assert errors[-1] < 1e-6 and errors[0] > errors[1] > errors[2]
    assert slope(np.array(Ks), errors) == pytest.approx(1.0, abs=0.1)
    e = r.equilibrium
    shape = a * (np.cosh((e.r[:, 0] - 0.4) / a) - np.cosh(0.4 / a))
    assert np.max(np.abs(e.r[:, 2] - shape)) < 1e-4
    assert stability_of(r).stable


# -- every support combination, both formulations ----------------------------------------------


def test_a_rod_hanging_from_a_clamp_at_its_end_free_start_both_formulations():
    """The start is free (r(0) follows from the held end: the per-element weights carry the
    load before each element), the end clamped above; n(0) = 0, n(L) = w L e_z - P."""
    w, P = 2.0, np.array([0.6, 0.2, 0.0])
    sc = scene({"gravity": {"weight_per_length": w}, "point": [{"s": 0.3, "force": P.tolist()}]},
               start={}, end={"position": [0, 0, 1.0], "rotation": "identity"}, N=40, hamiltonian=True)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["cross_check"] == "agree", d["comparison"]["agreement"]
    v, h = result.variational.equilibrium, result.sections["hamiltonian"].equilibrium
    for e in (v, h):
        assert np.allclose(e.force, 0, atol=1e-9)
        assert np.allclose(e.n_along[-1], [0, 0, w] - P, atol=1e-9)
        k = int(np.argmin(np.abs(e.s - 0.3)))  # the left limit at the point load, then the jump
        assert np.allclose(e.n_along[k + 1] - e.n_along[k], -P + np.array([0, 0, w]) * (e.s[k + 1] - e.s[k]), atol=1e-9)
    assert d["hamiltonian"]["boundary_residual"]["force_balance"] < 1e-12
    assert v.r[0, 0] > 0.05  # the point load near it pushes the free foot along +x


def test_a_pendulum_pinned_at_its_top_hangs_under_its_weight_tilted_by_a_tip_force():
    """Pinned at s = 0, free, weight 2 per length and a sideways tip force 0.5: the guess hangs
    along the loads, the solution is stable, both formulations agree, and the moments of the
    loads about the pin (where m = 0) balance: z(L) F_x + w int x ds = 0."""
    w, F = 2.0, 0.5
    sc = scene({"gravity": {"weight_per_length": w}}, start={"position": [0, 0, 0]}, end={"force": [F, 0, 0]}, N=30,
               hamiltonian=True)
    result = rodopt.solve(sc)
    d = result.to_dict()
    assert d["status"] == "converged" and d["cross_check"] == "agree" and d["variational"]["stability"]["stable"]
    h = result.sections["hamiltonian"].equilibrium
    assert h.end_position[2] < -0.85 and h.end_position[0] > 0.4
    x, slope_x, ds = h.r[:, 0], quat.d3(h.q)[:, 0], np.diff(h.s)
    # the trapezoid corrected by the end slopes (Euler-Maclaurin, x' = d3_x known): O(h^4)
    integral = np.sum(ds * (x[1:] + x[:-1]) / 2 + ds**2 / 12 * (slope_x[:-1] - slope_x[1:]))
    assert h.end_position[2] * F + w * integral == pytest.approx(0.0, abs=1e-6)
    assert np.allclose(h.force, [F, 0, -w], atol=1e-9)


def test_point_loads_are_jumps_at_shooting_nodes_for_single_and_multiple_shooting_alike():
    """A point load at s = L/3 on a heavy cantilever: three segments put it on a segment
    boundary, single shooting with rk8 crosses it inside one segment; both give the same
    solution, which the variational one meets to its O(h^2)."""
    from rodopt.hamiltonian import solve_hamiltonian

    sc = scene({"gravity": {"weight_per_length": 2.0, "direction": [-1, 0, 0]},
                "point": [{"s": 1 / 3, "force": [0.0, 0.5, -1.0]}]}, N=30)
    v = solve_variational(sc)
    multiple = solve_hamiltonian(sc, v.equilibrium, segments=3)
    single = solve_hamiltonian(sc, v.equilibrium, segments=1, integrator="rk8")
    assert multiple.converged and single.converged, (multiple.message, single.message)
    assert 1 / 3 in list(multiple.equilibrium.extras["shooting_nodes"]) or np.min(
        np.abs(multiple.equilibrium.extras["shooting_nodes"] - 1 / 3)) < 1e-12
    for name in ("end_position", "start_moment", "force"):
        assert np.allclose(getattr(single.equilibrium, name), getattr(multiple.equilibrium, name), atol=1e-9), name
    assert np.max(np.abs(v.equilibrium.r - multiple.equilibrium.r)) < 5 * (2.5 / 30) ** 2


def test_loads_enter_the_rigid_motions_the_supports_leave_free():
    """A rod pinned at one end and free at the other is refused (two rotations free) until its
    weight holds it: then only the rotation about the vertical through the pin remains, and a
    sideways point load takes that one away too."""
    base = {"start": {"position": [0, 0, 0]}}
    with pytest.raises(SceneError) as e:
        scene({}, **base)
    assert e.value.path == "ends"
    from rodopt.scene.supports import supports_of

    sup = supports_of(scene({"gravity": {"weight_per_length": 1.0}}, **base))
    assert sup.free_rotations == 1 and np.allclose(np.abs(sup.rotation_axis), [0, 0, 1])
    sup = supports_of(scene({"gravity": {"weight_per_length": 1.0}, "point": [{"s": 0.5, "force": [1, 0, 0]}]}, **base))
    assert sup.free_rotations == 0


def test_discrete_balance_with_loads_falls_like_h2():
    """Moment balance (7.145-7.147) with n(s) on the discrete solution of a heavy cantilever with
    a point load and a load over part of the rod, in integrated form between element midpoints:
    residual O(h^2) at every node but the singular ones of the load (the point load, the ends of
    the range), which are left out of it (their local defect is O(h) there)."""
    from rodopt.checks import balance

    loads = {"distributed": [{"force_per_length": [0.0, 1.0, -2.0], "from": 0.25, "to": 0.75}],
             "gravity": {"weight_per_length": 1.5, "direction": [-1, 0, 0]},
             "point": [{"s": 0.5, "force": [0.5, 0.0, 0.0]}]}
    from rodopt.checks import integrals

    Ns = np.array([16, 32, 64])
    body, moment = [], []
    for N in Ns:
        sc = scene(loads, N=int(N))
        e = solve_variational(sc).equilibrium
        b = balance.balance(e, sc.rod, load_model(sc))
        assert not set(b["s"]) & {0.25, 0.5, 0.75} and len(b["s"]) == N - 4
        body.append(balance.largest(b)["body"])
        drift = integrals.drifts(e, sc.rod, load_model(sc))
        moment.append(drift["moment"])  # the balance of mbar + r x n, over every node
        assert drift["m3"] < 1e-12 and drift["H"] is None  # isotropic: m3 still conserved; point load: no H
    assert slope(1 / Ns, body) == pytest.approx(2.0, abs=0.2)
    assert slope(1 / Ns, moment) == pytest.approx(2.0, abs=0.1)


def test_the_balances_replacing_the_integrals_hold_along_the_flow_and_H_for_a_uniform_load():
    """Along a random trajectory of (7.159) with n' = -f (rodopt's vector field, integrated here
    with the quadratures of f, r x f and r.f as extra states): n + int f, mbar + r x n + int r x f
    and nu.q + 2 r.n + 2 int r.f stay constant; H + f.r only for a constant f; n itself does not."""
    import casadi as ca

    from rodopt.hamiltonian import system

    rng = np.random.default_rng(7)
    x = ca.SX.sym("x", 14 + 7)
    s = ca.SX.sym("s")
    K, uhat = ca.DM([1.0, 1.6, 0.7]), ca.DM([0.2, -0.1, 0.4])

    def flow(f_of_s):
        f = f_of_s(s)
        dx, H = system.vector_field_sx(x[:14], K, uhat, f)
        r = x[0:3]
        rhs = ca.vertcat(dx, f, ca.cross(r, f), ca.dot(r, f))
        F = ca.integrator("loaded", "cvodes", {"x": x, "t": s, "ode": rhs}, 0.0, list(np.linspace(0.1, 1.0, 10)),
                          {"reltol": 1e-13, "abstol": 1e-13})
        Hf = ca.Function("H", [x, s], [H])
        q = rng.normal(size=4)
        x0 = np.r_[rng.normal(size=3), q / np.linalg.norm(q), rng.normal(size=3), rng.normal(size=4), np.zeros(7)]
        X = np.column_stack([x0, np.asarray(F(x0=x0)["xf"])]).T
        S = np.r_[0.0, np.linspace(0.1, 1.0, 10)]
        return X, np.array([float(Hf(X[k], S[k])) for k in range(len(S))])

    def balances(X):
        r, q, n, nu, Cf, Ct, Cw = X[:, 0:3], X[:, 3:7], X[:, 7:10], X[:, 10:14], X[:, 14:17], X[:, 17:20], X[:, 20]
        mbar = 0.5 * np.einsum("kj,ijl,kl->ki", nu, quat.F, q)
        return {"n": n + Cf, "moment": mbar + np.cross(r, n) + Ct,
                "gauge": (np.sum(nu * q, 1) + 2 * np.sum(r * n, 1) + 2 * Cw)[:, None], "plain n": n}

    def drift(v):
        return float(np.max(np.linalg.norm(v - v[0], axis=1)))

    X, H = flow(lambda s: ca.vertcat(0.3 + 0.8 * s, -0.5 * s, 1.1 - 0.4 * s))
    b = balances(X)
    for name in ("n", "moment", "gauge"):
        assert drift(b[name]) < 1e-10, name
    assert drift(b["plain n"]) > 0.1 and np.ptp(H) > 1e-3  # a load that varies along s: H is not one
    X, H = flow(lambda s: ca.DM([0.3, -0.5, 1.1]))
    assert np.ptp(H) < 1e-10  # uniform rod, constant f: H = W* + m.u^ + n.d3 + f.r is conserved


# -- pictures, sweeps, the command line -----------------------------------------------------


def test_the_pictures_draw_the_loads_along_the_rod_and_the_ends_balance_them():
    """Arrows (no OpenGL needed to list them): one at each point load, a row along each loaded
    range labelled once, and the end forces -n(0), n(L), which with all the loads along the rod
    hold the rod in force balance."""
    from rodopt.render.scenery import along_loads, end_loads, loads_of

    sc = scene({"distributed": [{"force_per_length": [0.0, 0.0, -2.0], "from": 0.5, "to": 1.0}],
                "point": [{"s": 0.25, "force": [0.3, 0.0, 0.0]}]}, N=20)
    e = solve_variational(sc).equilibrium
    along = along_loads(e, sc)
    rows = [ld for ld in along if ld.kind == "distributed"]
    points = [ld for ld in along if ld.kind == "force"]
    assert len(rows) == 6 and sum(ld.labelled for ld in rows) == 1 and rows[0].label == "f = 2 /length"
    assert all(np.allclose(ld.vector, [0, 0, -2.0]) for ld in rows)
    (p,) = points
    assert np.allclose(p.vector, [0.3, 0, 0]) and np.allclose(p.point, e.r[5])  # s = 0.25 is node 5
    ends = [ld for ld in end_loads(e, sc) if ld.kind == "force"]
    assert np.linalg.norm(sum(ld.vector for ld in ends) + load_model(sc).total()) < 1e-12
    assert along_loads(e) == [] and len(loads_of(e, sc)) == len(end_loads(e, sc)) + len(along)


def test_overlapping_distributed_loads_are_drawn_each_with_its_own_force_per_length():
    """Gravity on the whole rod and a sideways load on 0.2 <= s <= 0.6: each row of arrows shows
    its own load (the sum where they overlap would draw the overlap twice, and label it wrong)."""
    from rodopt.render.scenery import along_loads

    sc = scene({"gravity": {"weight_per_length": 1.0}, "distributed": [{"force_per_length": [0.5, 0, 0], "from": 0.2, "to": 0.6}]},
               N=10)
    rows = [ld for ld in along_loads(solve_variational(sc).equilibrium, sc) if ld.kind == "distributed"]
    sideways = [ld for ld in rows if ld.vector[0] != 0]
    weight = [ld for ld in rows if ld.vector[2] != 0]
    assert len(sideways) + len(weight) == len(rows) and len(weight) == 12 and len(sideways) == 5
    assert all(np.allclose(ld.vector, [0.5, 0, 0]) for ld in sideways) and all(np.allclose(ld.vector, [0, 0, -1]) for ld in weight)
    assert {ld.label for ld in rows if ld.labelled} == {"f = 0.5 /length", "f = 1 /length"}


def test_two_point_loads_at_one_s_act_as_their_sum_in_both_stability_tests():
    """The mid-height column of the test above with its load split in two at s = L/2 (several
    loads at one s add up): above the lower half's Euler load, Morse index 2 and two conjugate
    points counted across the single jump."""
    P = 1.1 * np.pi**2
    sc = scene({"point": [{"s": 0.5, "force": [0, 0, -0.3 * P]}, {"s": 0.5, "force": [0, 0, -0.7 * P]}]}, N=40, solver=ALWAYS)
    r = solve_variational(sc, guess=np.tile(quat.IDENTITY, (41, 1)))
    st = stability_of(r)
    test = second_opinion(st, sc, r.equilibrium, r.gauges)
    assert st.negative_eigenvalues == 2 and test["applies"] and test["agrees"] and test["count"] == 2, test


def test_any_load_number_is_a_key_path():
    sc = scene({"point": [{"s": 0.5, "force": [1.0, 0, 0]}], "distributed": [{"force_per_length": [0, 0, -1.0]}]})
    moved = sc.replace("loads.point[0].s", 0.3).replace("loads.distributed[0].force_per_length[2]", -2.0)
    m = load_model(moved)
    assert list(m.point_s) == [0.3] and np.allclose(m.total(), [1.0, 0, -2.0])
    assert load_model(sc).point_s[0] == 0.5  # the old scene is unchanged
    with pytest.raises(SceneError):
        sc.replace("loads.point[0].s", 1.2)


def test_rodopt_check_says_what_the_loads_model(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import os

    root = Path(__file__).resolve().parents[1]
    p = subprocess.run([sys.executable, "-m", "rodopt", "check", str(root / "configs" / "heavy-cantilever.yaml")],
                       capture_output=True, text=True, cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(root)))
    assert p.returncode == 0, p.stderr
    assert "loads along the rod: gravity 3 per length; in all [0, 0, -3]" in p.stdout


def test_sensitivity_to_a_distributed_load_is_small_deflection_theory_on_both_routes():
    """At zero load d(tip)/dw = L^4/(8 K2) and d m(0)/dw = L^2/2 e_y for a load along x (K2 the
    stiffness of that bending plane): the variational route is exact here (the tip of this
    determinate beam is, in linear theory), the Hamiltonian one to its integrator."""
    L, K2 = 1.5, 2.0
    sc = build_scene({"rod": {"length": L, "stiffness": [3.0, K2, 1.0]},
                      "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {}},
                      "loads": {"distributed": [{"force_per_length": [0.0, 0.0, 0.0]}]},
                      "discretisation": {"elements": 16}})
    key = "loads.distributed[0].force_per_length[0]"
    d = rodopt.solve(sc).sensitivities([key], hamiltonian=True)[key]
    assert d.hamiltonian_status == "computed", d.hamiltonian_message
    for route in (d, d.hamiltonian):
        assert route["end_position"][0] == pytest.approx(L**4 / (8 * K2), rel=1e-8)
        assert np.allclose(route["start_moment"], [0, L**2 / 2, 0], rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", ["cantilever-alpha3", "euler-pinned-pinned", "euler-clamped-clamped"])
def test_element_weights_without_loads_along_the_rod_are_the_general_sums_to_the_bit(name):
    """rodopt.variational.loads.element_weights takes a short way where nothing acts along the rod
    (no distributed load, no point load): its w_j must be the general formula's numbers bit for
    bit, signed zeros included (the sums turn a -0.0 of the end force into 0.0 before w = -B), which the
    general path computes for a zero distributed load over the whole rod; and with a dead end load
    P at a free end w_j = -P on every element (the seed's one dead-load vector)."""
    from rodopt.scene.loads import LoadModel, Piece
    from rodopt.scene.supports import supports_of
    from rodopt.variational.loads import element_weights

    scene = rodopt.load_scene(f"configs/{name}.yaml")
    sup = supports_of(scene)
    nodes = scene_mesh(scene).nodes
    L = scene.rod.length
    empty = LoadModel(length=L)
    zero = LoadModel(length=L, pieces=(Piece(np.array([0.0, L]), np.zeros((2, 3))),))
    from dataclasses import replace

    negated = replace(sup, end_force=np.where(sup.end_force == 0, -0.0, -sup.end_force))  # -0.0 where 0
    for s in (sup, negated):
        fast, general = element_weights(s, empty, nodes), element_weights(s, zero, nodes)
        assert fast.shape == (len(nodes) - 1, 3)
        assert np.array_equal(fast.view(np.int64), general.view(np.int64))
        if not any(s.held_end):
            assert np.array_equal(fast, np.broadcast_to(-s.end_force, fast.shape))


def test_element_integrals_without_pieces_are_the_general_differences_to_the_bit():
    """rodopt.scene.loads.LoadModel.element_integrals returns zeros at once where no distributed
    load acts: F_j and G_j must be what the general differences of C and D make of a zero load
    over the whole rod on a graded mesh, +0.0 everywhere (the signs of the zeros included), with
    the general path's shapes; and both vanish on the point loads' model too (a point load is no f)."""
    from rodopt.scene.loads import LoadModel, Piece

    L = 1.7
    nodes = L * (np.linspace(0.0, 1.0, 24) ** 2)  # graded, from s = 0
    zero = LoadModel(length=L, pieces=(Piece(np.array([0.0, L]), np.zeros((2, 3))),))
    points = LoadModel(length=L, point_s=np.array([0.5]), point_forces=np.array([[0.0, -1.0, 0.0]]))
    for model in (LoadModel(length=L), points):
        for fast, general in zip(model.element_integrals(nodes), zero.element_integrals(nodes)):
            assert fast.shape == general.shape == (len(nodes) - 1, 3)
            assert np.array_equal(fast.view(np.int64), general.view(np.int64))
            assert not np.signbit(fast).any()
