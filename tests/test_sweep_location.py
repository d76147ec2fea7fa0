"""How a sweep locates a change of the Morse index (rodopt.continuation.locate) and how it
takes p(v) without revalidating the scene (rodopt.continuation.parameter's shortcut).

The physics: a straight clamped rod under a tension T, its end turned about its axis (hard
case 3's scene), loses stability where the linearised Kirchhoff equations have a non-trivial
solution: w = x + i y obeys K w'''' - i M w''' - T w'' = 0 with w = w' = 0 at both clamps
(M = K3 phi / L the twisting moment of the straight rod), solved here in closed form
(``clamped_twist_critical``). The located twist converges to it as h^2."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from analytic import twisted_rod_critical_moment
from scipy.optimize import brentq

import rodopt
from rodopt.scene.build import build_scene
from rodopt.continuation import locate as loc
from rodopt.continuation.parameter import ParameterPath
from rodopt.continuation.sweep import sweep
from rodopt.scene.paths import twist_quaternion
from rodopt.variational.solve import solve_variational

SCENE = {
    "name": "clamped-twisted-under-tension",
    "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
             "end": {"position": [0, 0, None], "rotation": {"axis": [0, 0, 1], "angle": 0.0}, "force": [0, 0, 1.0]}},
    "discretisation": {"elements": 20},
    "render": {"enabled": False},
}


def clamped_twist_critical(T: float, K: float = 1.0, C: float = 1.0, L: float = 1.0) -> float:
    """The end twist phi at which the straight clamped rod under tension T buckles: the first
    M > 2 sqrt(K T) at which the 4 x 4 clamped-clamped conditions on w = a + b s + c e^{i k1 s}
    + d e^{i k2 s} (K k^2 - M k + T = 0) are singular. Their determinant is
    e^{i (M L / 2K - pi/2)} times a real function of M, whose root is taken; phi = M L / C."""
    def real_part(M):
        d = np.sqrt(complex(M * M - 4 * K * T))
        k1, k2 = (M + d) / (2 * K), (M - d) / (2 * K)
        e1, e2 = np.exp(1j * k1 * L), np.exp(1j * k2 * L)
        A = np.array([[1, 0, 1, 1], [0, 1, 1j * k1, 1j * k2], [1, L, e1, e2], [0, 1, 1j * k1 * e1, 1j * k2 * e2]])
        return float((np.linalg.det(A) * np.exp(-0.5j * M * L / K) * 1j).real)

    M = brentq(real_part, 2 * np.sqrt(K * T) / L + 1e-9 + 2 * np.pi, 4 * np.pi + 2 * np.sqrt(K * T), xtol=1e-14)
    return M * L / C


def test_the_closed_form_is_the_clamped_greenhill_condition_at_zero_tension_and_grows_with_tension():
    # T -> 0: 2x with tan x = x (8.98682), the clamped twisted rod without tension (d phi/dT ~ 0.15)
    assert clamped_twist_critical(1e-4) == pytest.approx(twisted_rod_critical_moment("clamped"), abs=3e-5)
    assert clamped_twist_critical(1.0) == pytest.approx(9.134730089, abs=1e-8)  # hard case 3's 9.135
    assert clamped_twist_critical(2.0) > clamped_twist_critical(1.0)


def _first_bifurcation(elements: int, **options) -> dict:
    scene = build_scene({**SCENE, "discretisation": {"elements": elements}})
    r = sweep(scene, param="ends.end.rotation.angle", to=10.0, steps=4, **options)
    assert r.completed, r.message
    assert [(b["kind"], b["negative_eigenvalues_before"], b["negative_eigenvalues_after"]) for b in r.bifurcations] \
        == [("bifurcation", 0, 2)]  # the isotropic rod: a double crossing (the buckling plane is free)
    return r.bifurcations[0]


def test_secant_locates_the_critical_twist_as_bisection_does_and_converges_as_h2_to_the_closed_form():
    exact = clamped_twist_critical(1.0)
    found = {N: _first_bifurcation(N) for N in (10, 20, 40)}
    for b in found.values():
        assert b["location"] == "secant" and "note" not in b
        assert b["probes"] <= 8  # bisection to 1e-7 of the range takes about 20
        assert b["bracket"][1] - b["bracket"][0] <= 1e-7 * 10.0
    by_bisection = _first_bifurcation(20, location="bisection")
    assert by_bisection["location"] == "bisection" and by_bisection["probes"] >= 15
    assert found[20]["parameter"] == pytest.approx(by_bisection["parameter"], abs=1e-7 * 10.0)
    h = np.array([1 / 10, 1 / 20, 1 / 40])
    err = np.array([abs(found[N]["parameter"] - exact) for N in (10, 20, 40)])
    order = np.polyfit(np.log(h), np.log(err), 1)[0]
    assert order == pytest.approx(2.0, abs=0.2), err
    assert err[-1] < 10 * h[-1] ** 2  # the mesh error (about 5 h^2), not a location stuck short of it


@dataclass
class _Label:
    """What locate reads of a label: the count, the ascending eigenvalues, the zero tolerance."""
    negative_eigenvalues: int
    smallest_eigenvalues: list
    zero_tolerance: float = 1e-12


def _synthetic(root: float, slope: float = 3.0, curve: float = 0.8):
    """A step on which the one eigenvalue lambda(f) = slope (root - f) (1 + curve f) crosses
    zero at ``root``: the index goes from 0 to 1. Returns the probe and the labels at both ends."""
    def label(f):
        lam = slope * (root - f) * (1 + curve * f)
        return _Label(int(lam < -1e-12), sorted([lam, 5.0]))

    calls = []

    def probe(f):
        calls.append(f)
        return loc.Probe(f, None, label(f))

    return probe, label(0.0), label(1.0), calls


def test_secant_closes_the_bracket_in_few_probes_where_bisection_takes_twenty():
    for root in (0.013, 0.37, 0.5, 0.81, 0.9991):
        probe, a, b, calls = _synthetic(root)
        found = loc.locate(probe, a, b, 0, 1, length=1.0, tol=1e-7)
        assert found.lo <= root <= found.hi and found.hi - found.lo <= 1e-7
        assert found.method == "secant" and found.note == "" and found.probes <= 7, calls
        probe, a, b, _ = _synthetic(root)
        halved = loc.locate(probe, a, b, 0, 1, length=1.0, tol=1e-7, method="bisection")
        assert halved.lo <= root <= halved.hi and halved.probes >= 23
        assert abs(0.5 * (found.lo + found.hi) - 0.5 * (halved.lo + halved.hi)) <= 1e-7


def test_a_test_function_of_the_wrong_sign_is_detected_and_the_location_stays_right():
    """Mutations of the test function: its sign turned (it then disagrees with the Morse
    indices at the ends of the step) or its root moved (a probe finds the disagreement). The
    count brackets the change either way: the answer stays the count's, and the record says
    how it was found."""
    root = 0.62
    probe, a, b, _ = _synthetic(root)
    wrong_sign = loc.locate(probe, a, b, 0, 1, length=1.0, tol=1e-7, value=lambda st, k: -loc.crossing_value(st, k))
    assert wrong_sign.method == "bisection" and "disagrees" in wrong_sign.note
    assert wrong_sign.lo <= root <= wrong_sign.hi and wrong_sign.hi - wrong_sign.lo <= 1e-7
    probe, a, b, _ = _synthetic(root)
    moved = loc.locate(probe, a, b, 0, 1, length=1.0, tol=1e-7,
                       value=lambda st, k: loc.crossing_value(st, k) - 0.3 * (st.smallest_eigenvalues[k] > -0.5))
    assert moved.method == "bisection" and "disagrees" in moved.note
    assert moved.lo <= root <= moved.hi and moved.hi - moved.lo <= 1e-7
    # an index that falls: the eigenvalue that leaves the negative ones first is lambda_{before-1}
    assert loc.crossing_index(2, 0) == 1 and loc.crossing_index(0, 2) == 0


def test_a_sweep_with_a_wrong_test_function_reports_it_and_locates_where_bisection_does(monkeypatch):
    monkeypatch.setattr(loc, "crossing_value", lambda st, k: -(st.smallest_eigenvalues[k] + st.zero_tolerance))
    b = _first_bifurcation(10)
    assert b["location"] == "bisection" and "disagrees" in b["note"]
    monkeypatch.undo()
    right = _first_bifurcation(10)
    assert b["parameter"] == pytest.approx(right["parameter"], abs=1e-7 * 10.0)


def _path(axis=(0, 0, 1), elements=12, interval=(0.0, 12.0)):
    scene = build_scene({**SCENE, "discretisation": {"elements": elements},
                                "ends": {**SCENE["ends"], "end": {**SCENE["ends"]["end"],
                                                                  "rotation": {"axis": list(axis), "angle": 0.3}}}})
    q = solve_variational(scene).equilibrium.q
    return scene, q, ParameterPath(scene, "ends.end.rotation.angle", q, interval=interval)


def test_the_twist_shortcut_gives_the_revalidated_scenes_parameters_bit_for_bit():
    scene, q, fast = _path()
    slow = ParameterPath(scene, "ends.end.rotation.angle", q)  # no interval: every value revalidated
    assert slow._shortcut is None and fast._shortcut is not None
    bent = q.copy()
    bent[len(q) // 2] = [np.cos(0.2), np.sin(0.2), 0.0, 0.0]  # another gauge choice
    for reference in (q, bent):
        fast.rechoose_gauges(reference)
        slow.rechoose_gauges(reference)
        for v in (0.0, 0.3, 1.0 / 3.0, 9.1347, 4 * np.pi, 12.0):
            assert np.array_equal(fast.p(v), slow.p(v)), v
            assert fast.nlp(v).layout == slow.setup(v).layout
        assert fast._shortcut is not None  # it was used, not dropped
        assert np.array_equal(fast.dp(5.0, scale=12.0), slow.dp(5.0, scale=12.0))
    # outside the sweep's interval every value is revalidated (the schema decides there)
    assert np.array_equal(fast.p(12.5), slow.p(12.5))


def test_the_shortcut_is_refused_where_the_twist_would_move_the_clamps_axis_or_disagrees_with_the_scene(monkeypatch):
    scene, _, _ = _path()
    assert twist_quaternion(scene, "ends.end.rotation.angle") is not None
    assert twist_quaternion(scene, "ends.end.force[2]") is None
    tilted, _, path = _path(axis=(1, 0, 0))  # turning about x swings d3: the symmetries may change
    assert twist_quaternion(tilted, "ends.end.rotation.angle") is None and path._shortcut is None
    # a shortcut that is wrong in the last bit is caught by the check at the ends and dropped
    import rodopt.continuation.parameter as parameter

    def off_by_a_bit(scene, key):
        exact = twist_quaternion(scene, key)
        return lambda v: (exact(v)[0], np.nextafter(exact(v)[1], 2.0))

    monkeypatch.setattr(parameter, "twist_quaternion", off_by_a_bit)
    scene, q, wrong = _path()
    slow = ParameterPath(scene, "ends.end.rotation.angle", q)
    assert np.array_equal(wrong.p(3.0), slow.p(3.0)) and wrong._shortcut is None


def _twist_sweep_through_regauging(monkeypatch, *, stale_base: bool = False):
    """A twist sweep of the clamped rod under tension switched onto its buckled branch (the
    gauges chosen again after every point), with every gauge choice compared bit for bit
    with the revalidated scene's at the newest point's value and at the ends of the sweep.
    ``stale_base``: a mutation, the re-choice keeping the problem the shortcut started from."""
    from rodopt.variational.solve import discrete_problem

    checked = []  # (value, gauges of the new choice, whether the shortcut's p and layout are the revalidated ones)
    original = ParameterPath.rechoose_gauges

    def rechoose(self, q):
        base = self._base
        original(self, q)
        if stale_base:
            self._base = base
        if self._shortcut is None:
            return
        for v in (*self.interval, self._newest):
            if min(self.interval) <= v <= max(self.interval):
                full = discrete_problem(self.scene_at(v), self.reference_q, scales=self.scales)
                fast = self.nlp(v)
                checked.append((v, [(g["symmetry"], g.get("node")) for g in full.gauges],
                                fast.layout == full.layout and np.array_equal(fast.p, full.p)))

    from rodopt.continuation.sweep import Sweeper

    accept = Sweeper._accept

    def remember(self, B):  # the value the gauges are about to be chosen again at
        self.path._newest = B.value
        return accept(self, B)

    monkeypatch.setattr(ParameterPath, "rechoose_gauges", rechoose)
    monkeypatch.setattr(ParameterPath, "_newest", 0.0, raising=False)
    monkeypatch.setattr(Sweeper, "_accept", remember)
    scene = build_scene({**SCENE, "discretisation": {"elements": 12}})
    r = sweep(scene, param="ends.end.rotation.angle", to=12.0, steps=6, switch_branch=True, max_points=28)
    return scene, r, checked


def test_the_twist_shortcut_stays_right_after_the_gauges_are_chosen_again(monkeypatch):
    """On the straight rod the counter-spin about the clamps' axis is trivial (no gauge); past
    the bifurcation the sweep follows the buckled branch, and choosing the gauges again on its
    shapes holds the counter-spin at an interior node: another layout, whose p the shortcut
    gives (only q_end replaced) without the check at the ends being made again. Its p is the
    revalidated one bit for bit at every re-choice, and every point of the buckled branch is
    the equilibrium a fresh solve of the revalidated scene at that twist finds from its shape
    (gauges chosen afresh: Ipopt has nothing left to do)."""
    scene, r, checked = _twist_sweep_through_regauging(monkeypatch)
    assert r.status == "max_points" and r.bifurcations[0]["switched"], r.message
    buckled = [pt for pt in r.points if pt.branch == 1]
    assert len(buckled) >= 10
    held = [c for c in checked if c[1] == [("counter-spin", 6)]]
    assert {tuple(g) for _, g, _ in checked} == {(("counter-spin", None),), (("counter-spin", 6),)}
    assert len(held) >= 20 and all(same for *_, same in checked)
    for pt in buckled[::3]:
        assert 0.0 <= pt.value <= 12.0  # inside the interval: the corrector took p by the shortcut
        fresh = solve_variational(scene.replace("ends.end.rotation.angle", pt.value), guess=pt.result.equilibrium.q)
        assert fresh.converged and fresh.iterations <= 1, fresh.message
        assert np.max(np.abs(fresh.equilibrium.r - pt.result.equilibrium.r)) < 1e-9
        assert np.max(np.abs(fresh.equilibrium.q - pt.result.equilibrium.q)) < 1e-9
        assert np.max(np.abs(pt.result.equilibrium.r[:, :2])) > 0.05  # buckled, off the axis


def test_a_shortcut_that_kept_the_old_gauges_would_be_seen(monkeypatch):
    """Mutation: a re-choice that kept the problem the shortcut started from (the old gauge
    choice's p with the new layout): the comparison above sees it where the gauge changes."""
    _, _, checked = _twist_sweep_through_regauging(monkeypatch, stale_base=True)
    assert any(not same for *_, same in checked)
