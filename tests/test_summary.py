"""The engineering summary against independent values: closed forms, Fuller's writhe, the
Gauss linking number, the Călugăreanu–White theorem, and statics."""

import math

import numpy as np
import pytest
from analytic import bisshopp_drucker, helix_frames
from conftest import cantilever, clamped_clamped, natural_helix
from scipy.integrate import quad

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.summary import engineering_summary, topology
from rodopt.summary.ends import unstressed_tip
from rodopt.variational.solve import solve_variational

QUICK = {"hamiltonian": {"enabled": False}, "solver": {"stability": False}}


def solved(mapping):
    scene = rodopt.load_scene({**mapping, **QUICK})
    r = solve_variational(scene)
    assert r.converged, r.message
    return scene, r.equilibrium


# -- writhe, link, twist on curves ----------------------------------------------------------


def _bump(s, L=1.0, A=0.15, k=4 * np.pi):
    """A helical bump on the z axis, z monotone: ends on the axis, tangents along it."""
    s = np.asarray(s, float)
    w = np.sin(np.pi * s / L) ** 3
    return np.stack([A * w * np.cos(k * s), A * w * np.sin(k * s), s], -1)


def _fuller(curve, L=1.0) -> float:
    """Fuller's writhe relative to the straight axis (exact for a z-monotone curve closed by
    the axis): (1/2π) ∫ (e3 × t)·t' / (1 + e3·t) ds, by adaptive quadrature."""
    def integrand(s, h=1e-4):
        rp = (curve(s + h) - curve(s - h)) / (2 * h)
        rpp = (curve(s + h) - 2 * curve(s) + curve(s - h)) / h**2
        n = np.linalg.norm(rp)
        t = rp / n
        dt = (rpp - t * (t @ rpp)) / n
        return np.cross([0, 0, 1.0], t) @ dt / (1 + t[2])
    return quad(integrand, 0, L, limit=400, epsabs=1e-12)[0] / (2 * np.pi)


def test_open_writhe_on_the_axis_matches_fullers_formula_at_second_order():
    exact = _fuller(_bump)
    assert exact == pytest.approx(0.592, abs=1e-3)  # not a small number: a real test
    Ns = np.array([100, 200, 400])
    errors = [abs(topology.open_writhe_on_axis(_bump(np.linspace(0, 1, N + 1)), [0, 0, 1]) - exact) for N in Ns]
    slope = np.polyfit(np.log(1.0 / Ns), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.15)
    assert errors[-1] < 2e-4
    # the mirror image has the opposite writhe
    curve = _bump(np.linspace(0, 1, 201))
    assert topology.open_writhe_on_axis(curve * [1, -1, 1], [0, 0, 1]) == pytest.approx(
        -topology.open_writhe_on_axis(curve, [0, 0, 1]), abs=1e-13)


def test_gauss_linking_numbers_are_integers():
    th = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    ring = np.c_[np.cos(th), np.sin(th), 0 * th]
    hopf = np.c_[1 + np.cos(th), 0 * th, np.sin(th)]
    apart = np.c_[3 + np.cos(th), 0 * th, np.sin(th)]
    assert abs(topology.linking_number(ring, hopf)) == pytest.approx(1.0, abs=1e-12)
    assert topology.linking_number(ring, apart) == pytest.approx(0.0, abs=1e-12)
    assert topology.writhe(ring, closed=True) == pytest.approx(0.0, abs=1e-14)  # planar


def _trefoil(t):
    return np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], -1)


def test_calugareanu_white_on_a_closed_ribbon():
    """A trefoil framed by e_z projected normal to the tangent (never vertical here): Lk of the
    centre line and its push-off (Gauss, an integer), the twist (1/2π) ∫ d1'·d2 ds by a fine
    trapezoid rule, and the polygon writhe satisfy Lk = Tw + Wr to the polygon's O(h^2)."""
    def frame(t):
        r = _trefoil(t)
        dr = (_trefoil(t + 1e-6) - _trefoil(t - 1e-6)) / 2e-6
        tan = dr / np.linalg.norm(dr, axis=-1, keepdims=True)
        d1 = np.array([0, 0, 1.0]) - tan[:, 2:3] * tan
        d1 /= np.linalg.norm(d1, axis=-1, keepdims=True)
        return r, tan, d1, np.linalg.norm(dr, axis=-1)

    fine = np.linspace(0, 2 * np.pi, 20001)[:-1]
    r, tan, d1, speed = frame(fine)
    d2 = np.cross(tan, d1)
    dd1 = (np.roll(d1, -1, 0) - np.roll(d1, 1, 0)) / (2 * (fine[1] - fine[0]))
    twist = np.sum(np.einsum("ij,ij->i", dd1, d2)) * (fine[1] - fine[0]) / (2 * np.pi)  # periodic trapezoid
    t = np.linspace(0, 2 * np.pi, 401)[:-1]
    r, tan, d1, _ = frame(t)
    link = topology.linking_number(r, r + 0.01 * d1)
    assert link == pytest.approx(round(link), abs=1e-9)
    writhe = topology.writhe(r, closed=True)
    assert abs(writhe) > 3  # a trefoil writhes
    assert link == pytest.approx(twist + writhe, abs=2e-5)  # 6e-6 at 400 edges, 1.7e-6 at 800


# -- the summary of solved rods ---------------------------------------------------------------


def test_cantilever_summary_matches_bisshopp_drucker():
    alpha, N = 2.0, 100
    scene, e = solved(cantilever(alpha, elements=N))
    s = engineering_summary(scene, e)
    bd = bisshopp_drucker(alpha)
    # the mesh's O(h^2), measured: 0.019/N^2 (deflection), 0.010/N^2 (height), 0.020/N^2 (root
    # moment), 0.199/N^2 (tip angle); asserted with some room
    tol, tol_angle = 0.05 / N**2, 0.3 / N**2
    d = s["tip_displacement"]
    assert d["tip"] == "end"
    assert d["value"] == pytest.approx([bd["delta_over_L"], 0.0, bd["along_over_L"] - 1.0], abs=tol)
    assert s["tip_rotation"]["angle"] == pytest.approx(bd["tip_angle"], abs=tol_angle)
    assert s["tip_rotation"]["angle_deg"] == pytest.approx(math.degrees(bd["tip_angle"]), abs=math.degrees(tol_angle))
    assert np.allclose(s["tip_rotation"]["axis"], [0, 1, 0])  # d3 turns from z towards the force along x
    # the root carries the largest moment, P times the tip's height above the clamp
    assert s["max_bending_moment"]["s"] == 0.0
    assert s["max_bending_moment"]["value"] == pytest.approx(alpha * bd["along_over_L"], abs=tol)
    react = s["reactions"]["start"]
    assert np.allclose(react["force"], [-alpha, 0, 0], atol=1e-12)
    assert np.linalg.norm(react["moment"]) == pytest.approx(alpha * bd["along_over_L"], abs=tol)
    assert "end" not in s["reactions"]
    assert s["twist_angle"]["angle"] == 0.0 and s["max_twisting_moment"]["value"] == 0.0
    assert set(s["not_applicable"]) == {"stresses", "link_twist_writhe"}


def test_reactions_are_what_statics_requires():
    """The supports' forces and couples balance the applied loads on the whole rod, compared
    with the statics of the loads (not with the solver's own end moments): a 3-D cantilever
    (the clamp's couple is -(r(L) - r(0)) x F), the same rod clamped at its end only and loaded
    at its start (the tip is then the start), and a pin at the start with the end clamped off
    the axis, where the chord's moment does not vanish, so that a couple of the wrong sign
    cannot balance (a buckled rod clamped on its axis has r(L) - r(0) parallel to n: there
    -m(0) + m(L) = 0 holds with either sign, and the force sum -n + n is true by construction).
    Measured: within 7e-13 and 1.1e-10 of the statics (the discrete balance is exact)."""
    F = np.array([1.2, -0.7, 0.4])
    rod = {"length": 1.1, "stiffness": [1.0, 1.4, 0.8], "intrinsic_strains": [0.3, -0.2, 0.5]}
    clamp = {"position": [0.1, 0.0, -0.2], "rotation": {"axis": [1, 2, 3], "angle": 0.4}}
    scene, e = solved({"rod": rod, "ends": {"start": clamp, "end": {"force": F.tolist()}}, "discretisation": {"elements": 20}})
    r = engineering_summary(scene, e)["reactions"]
    assert list(r) == ["start"]
    assert np.allclose(r["start"]["force"], -F, rtol=0, atol=1e-12)
    assert np.allclose(r["start"]["moment"], -np.cross(e.r[-1] - e.r[0], F), rtol=0, atol=1e-11)

    scene, e = solved({"rod": rod, "ends": {"start": {"force": F.tolist()}, "end": clamp}, "discretisation": {"elements": 20}})
    s = engineering_summary(scene, e)
    r = s["reactions"]
    assert list(r) == ["end"] and s["tip_displacement"]["tip"] == "start"
    assert np.allclose(r["end"]["force"], -F, rtol=0, atol=1e-12)
    assert np.allclose(r["end"]["moment"], -np.cross(e.r[0] - e.r[-1], F), rtol=0, atol=1e-11)  # about r(L)

    scene, e = solved({"rod": {"length": 1.0, "stiffness": [1.0, 1.3, 1.0]},
                       "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0.3, 0, 0.8], "rotation": "identity"}},
                       "discretisation": {"elements": 40}})
    s = engineering_summary(scene, e)
    r = s["reactions"]
    # the tip (the start) is pinned: its displacement is what the pin imposes, and the summary says so
    assert s["tip_displacement"]["tip"] == "start" and "position xyz is held" in s["tip_displacement"]["reference"]
    assert s["tip_displacement"]["value"] == pytest.approx([-0.3, 0, 0.2], abs=1e-12)  # r(0) - (r(L) - L e_z)
    arm = np.cross(e.r[-1] - e.r[0], r["end"]["force"])
    assert np.linalg.norm(arm) > 1  # a real test: the couple must cancel this
    assert np.allclose(r["start"]["moment"], 0) and "rotation" not in r["start"]["holds"]
    assert np.allclose(r["end"]["moment"] + arm, 0, rtol=0, atol=1e-9)  # moments about r(0)


def test_unstressed_shape_is_the_natural_helix():
    """The unstressed shape in closed form (constant û) and by integration (the same û as a
    table) agree with each other and with the helix; an unloaded rod barely leaves it."""
    scene, e = solved(natural_helix(elements=80))
    uhat = np.array(scene.rod.intrinsic_strains.constant)
    L = scene.rod.length
    as_table = natural_helix(elements=80)
    as_table["rod"]["intrinsic_strains"] = {"s": [0.0, L], "values": [list(uhat), list(uhat)]}
    table_scene = rodopt.load_scene(as_table)
    exact = helix_frames(np.array([L]), uhat)
    for sc in (scene, table_scene):
        r, q = unstressed_tip(sc, np.zeros(3), quat.IDENTITY)
        assert np.allclose(r, exact["r"][0], atol=1e-10)
        assert np.allclose(quat.directors(q), exact["R"][0], atol=1e-10)
        # placed at a clamped end instead, back to s = 0
        back, q0 = unstressed_tip(sc, exact["r"][0], quat.from_matrix(exact["R"][0]), backwards=True)
        assert np.allclose(back, 0, atol=1e-10) and quat.frame_angle(q0, quat.IDENTITY) < 1e-10
    h = L / 80
    assert engineering_summary(scene, e)["tip_displacement"]["magnitude"] < L * (h * np.linalg.norm(uhat)) ** 2


def test_an_unloaded_rod_with_varying_intrinsic_strains_stays_unstressed():
    """û varying along s (the integrated path): the solved unloaded rod is the unstressed shape,
    so its tip displacement is the mesh's error, falling at second order."""
    tips = []
    for N in (40, 80):
        m = natural_helix(elements=N)
        m["rod"]["intrinsic_strains"] = {"s": [0.0, 1.5, 3.0], "values": [[2.0, 0.0, 1.5], [0.5, 1.0, 0.0], [1.0, -1.0, 2.0]]}
        scene, e = solved(m)
        tips.append(engineering_summary(scene, e)["tip_displacement"]["magnitude"])
    assert tips[1] < 1e-3 and tips[0] / tips[1] == pytest.approx(4, rel=0.15)


def test_link_twist_writhe_of_a_buckled_twisted_rod():
    """Clamped on one axis, twisted half a turn and pushed until it buckles out of plane:
    Tw + Wr must be the clamps' half turn; the writhe is a sizeable part of it and the defect
    falls at second order with the mesh."""
    defects = []
    Ns = (50, 100, 200)
    for N in Ns:
        m = clamped_clamped(0.7, elements=N)
        m["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "turns": 0.5}
        scene, e = solved(m)
        k = engineering_summary(scene, e)["link_twist_writhe"]
        assert k["link_expected"] == 0.5 and "ray" in k["closure"]
        assert k["writhe"] > 0.1 and k["twist"] > 0.1
        defects.append(abs(k["defect"]))
    slope = np.polyfit(np.log(1.0 / np.array(Ns)), np.log(defects), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)
    assert defects[-1] < 2e-4


def test_the_straight_twisted_rod_has_its_twist_exactly_and_no_writhe():
    m = clamped_clamped(0.99, elements=40, K=(1.0, 1.0, 0.6))
    m["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": 6.0}
    m["ends"]["end"]["position"] = [0, 0, None]
    m["ends"]["end"]["force"] = [0, 0, 2.0]
    scene, e = solved(m)
    s = engineering_summary(scene, e)
    assert s["twist_angle"]["angle"] == pytest.approx(6.0, abs=1e-12)  # literal turns between frames
    # m3 is uniform (to rounding): its largest is reported at the first node, not where rounding put it (s = 0.79)
    assert s["max_twisting_moment"]["s"] == 0.0
    assert s["link_twist_writhe"]["writhe"] == pytest.approx(0.0, abs=1e-12)
    assert s["link_twist_writhe"]["defect"] == pytest.approx(0.0, abs=1e-12)


def test_torsional_shear_stress_of_a_twisted_wire():
    """A steel wire twisted by 1 rad over 0.2 m: tau = G (D/2) (twist per length), Saint-Venant's
    exact value for a circle, independent of the section helper."""
    D, L, G = 0.002, 0.2, 8.0e10
    m = clamped_clamped(0.999 * L, elements=40, L=L)
    del m["rod"]["stiffness"]
    m["rod"]["section"] = {"shape": "circle", "diameter": D}
    m["rod"]["material"] = {"youngs_modulus": 2.0e11, "shear_modulus": G}
    m["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": 1.0}
    m["ends"]["end"]["position"] = [0, 0, None]
    m["ends"]["end"]["force"] = [0, 0, 1.0]
    scene, e = solved(m)
    st = engineering_summary(scene, e)["stresses"]
    theta = 1.0 / 40
    assert st["max_shear_stress"]["value"] == pytest.approx(G * D / 2 * 1.0 / L, rel=theta**2 / 4)
    assert st["max_shear_stress"]["s"] == 0.0  # uniform: the first node, not where rounding put the largest
    assert st["max_bending_stress"]["value"] < 1e-6 * st["max_shear_stress"]["value"]
    assert st["max_axial_stress"]["value"] == pytest.approx(1.0 / (np.pi * D**2 / 4), rel=1e-9)


def test_normal_stress_of_a_strip_under_an_oblique_tip_load():
    """A steel strip clamped at its root, its tip pulled along its length and through its
    thickness: at the root the fibre stress is N/A + |M| c/I1 with N = F.d3(0) the tension and
    M = |(r(L) - r(0)) x F| the load's moment about the clamp (statics, not the solver's m),
    the bending and axial parts there as well."""
    w, t, L, F = 0.02, 0.0005, 0.3, np.array([0.0, 0.05, 40.0])
    m = {"rod": {"length": L, "section": {"shape": "rectangle", "width": w, "thickness": t},
                 "material": {"youngs_modulus": 2.0e11, "shear_modulus": 8.0e10}},
         "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": F.tolist()}},
         "discretisation": {"elements": 40}}
    scene, e = solved(m)
    st = engineering_summary(scene, e)["stresses"]
    A, I1 = w * t, w * t**3 / 12
    M = np.linalg.norm(np.cross(e.r[-1] - e.r[0], F))
    assert M < 0.2 * F[1] * L  # the tension straightens it: the moment is far from P L
    bending, axial = M * (t / 2) / I1, F[2] / A
    assert axial > 0.05 * bending  # both parts count
    assert st["max_normal_stress"] == pytest.approx({"value": bending + axial, "s": 0.0}, rel=1e-9)
    assert st["max_bending_stress"] == pytest.approx({"value": bending, "s": 0.0}, rel=1e-9)


def test_no_clamp_means_no_tip_displacement():
    m = {"name": "pp", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
         "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0, 0, 0.9]}}, "discretisation": {"elements": 40}}
    scene, e = solved(m)
    s = engineering_summary(scene, e)
    assert "tip_displacement" not in s and "no end is clamped" in s["not_applicable"]["tip_displacement"]
    assert set(s["reactions"]) == {"start", "end"}
    assert np.allclose(s["reactions"]["start"]["moment"], 0)


def test_a_closed_twisted_ring_links_once():
    """Ends at one point with the same clamp frame, literally (q(L) = +q(0)): the ring with one
    turn of twist. The Gauss linking number of the centre line and its push-off is ±1, and
    Tw + Wr meets it at second order in the mesh."""
    defects = []
    for N in (80, 160):
        m = {"name": "ring", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
             "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                      "end": {"position": [0, 0, 0], "rotation": "identity"}},
             "discretisation": {"elements": N}, "initial_guess": {"mode": 2}}
        scene, e = solved(m)
        s = engineering_summary(scene, e)
        k = s["link_twist_writhe"]
        assert k["closure"].startswith("closed rod")
        assert abs(k["link_expected"]) == pytest.approx(1.0, abs=1e-6)
        assert abs(k["writhe"]) < 1e-4  # a (nearly) planar circle
        assert "note" not in s["twist_angle"]
        defects.append(abs(k["defect"]))
    assert defects[1] < 1e-4 and defects[0] / defects[1] == pytest.approx(4, rel=0.15)
    # the check can fail: the same frames with the quaternions' sign flipped from mid-length on
    # (a phase slip, what an under-resolved solve can land on) carry one more literal turn about
    # the element's rotation axis, whose d3 part (here 1/sqrt(2) of it) spoils the twist
    import dataclasses

    q = e.q.copy()
    q[N // 2:] *= -1
    slipped = engineering_summary(scene, dataclasses.replace(e, q=q))
    assert "1 phase slip" in slipped["twist_angle"]["note"]
    # and the command line and the report say it (they left the note out)
    from rodopt.cli.engineering import engineering_lines
    from rodopt.report.summary_section import _rows

    assert any("note: 1 phase slip" in line for line in engineering_lines(slipped))
    assert any("1 phase slip" in str(row[1]) for row in _rows(slipped))
    assert abs(slipped["link_twist_writhe"]["defect"]) == pytest.approx(2**-0.5, abs=1e-2)


def test_writhe_sums_are_those_of_whole_slices():
    """The solid angles computed a few thousand pairs at a time (in cache) and summed per slice
    of 2^18 pairs give the writhe of one _solid_angles call per slice, bit for bit."""
    from rodopt.summary import topology

    rng = np.random.default_rng(7)
    p = rng.standard_normal((801, 3)).cumsum(0)
    a0, a1 = p[:-1].T, p[1:].T
    i, j = np.triu_indices(a0.shape[1], 2)
    step = 1 << 18
    expected = 0.0
    for k in range(0, len(i), step):
        ii, jj = i[k:k + step], j[k:k + step]
        expected += float(np.sum(topology._solid_angles(a0[:, ii], a1[:, ii], a0[:, jj], a1[:, jj])))
    assert len(i) > step  # more than one slice
    assert topology._pairs(a0, a1, a0, a1, i, j) == expected
