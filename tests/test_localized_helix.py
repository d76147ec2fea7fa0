"""Issue 10 case 5, scaled down: a long clamped-clamped rod held at D = 0.97 L and twisted 16
turns localizes into a helix in the middle (L sqrt(T/K) = 53). Before the gauge-free shooting
coordinates the cross-check stopped at line_search_failed (residual 3.9e-8 against 1e-10 on
this 400-element start, 14 segments); the lowest eigenvalue of the second variation (the helix
sliding along the rod) was labelled plainly stable. `python scripts/issue10_cases.py --case 5`
runs the full 1,600-element case."""

import math

import numpy as np
import pytest

import rodopt
from rodopt.geometry import quaternion as quat
from rodopt.variational.solve import solve_variational

D, TURNS = 0.97, 16


def scene(turns=TURNS, elements=400, **extra):
    return rodopt.load_scene({
        "name": "localized-helix",
        "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"position": [0, 0, D], "rotation": {"axis": [0, 0, 1], "angle": 2 * math.pi * turns}}},
        "discretisation": {"elements": elements},
        **extra,
    })


def twisted_start(elements=200):
    """Natural continuation in the twist, a turn a step, each start the last solution with the
    extra turn spread along it (q_k * exp(2 pi s_k e3 / 2))."""
    guess = None
    for turns in range(2, TURNS + 1):
        v = solve_variational(scene(turns, elements), guess=guess)
        assert v.converged, (turns, v.message)
        extra = quat.from_rotation_vector(np.outer(v.equilibrium.s, [0.0, 0.0, 2 * math.pi]))
        guess = quat.multiply(v.equilibrium.q, extra)
    return v.equilibrium.q


@pytest.fixture(scope="module")
def localized():
    return rodopt.solve(scene(), guess=twisted_start())


def test_the_cross_check_converges_and_agrees(localized):
    r = localized
    h = r.sections["hamiltonian"]
    assert h.tension_parameter == pytest.approx(53, abs=1.5) and h.segments == 14
    assert h.converged, h.message
    assert h.residual < r.scene.hamiltonian.tol
    assert r.sections["cross_check"] == "agree", r.sections["comparison"]["agreement"]
    assert r.status == "converged" and r.answer.source == "hamiltonian"
    # the helix is localized in the middle: the ends are straight, on the axis
    e = h.equilibrium
    radius = np.hypot(e.r[:, 0], e.r[:, 1])
    assert radius[np.argmin(np.abs(e.s - 0.5))] > 100 * max(radius[np.abs(e.s - 0.5) > 0.35])


def test_the_sliding_helix_is_marginal_not_stable(localized):
    st = localized.variational.stability
    assert st.label == "marginal" and st.marginal["mode"] == "sliding", st.to_dict()
    assert st.marginal["sliding_overlap"] > 0.9
    a, b = st.marginal["mode_extent"]
    assert 0.3 < a < 0.5 < b < 0.7  # the mode lives where the helix is
    assert "sliding along the rod" in st.describe()


def test_a_marginal_mode_goes_into_the_units_of_the_eigenvalues_next_to_it(localized):
    """in_units converts the marginal block with the eigenvalues (and its extent with the
    lengths): the marginal eigenvalue stays one of the smallest eigenvalues, its tolerance the
    label's, and the explanation quotes the converted numbers."""
    import copy

    st = copy.deepcopy(localized.variational.stability)
    before = dict(st.marginal)
    st.in_units(7.0, 3.0)
    m = st.marginal
    assert m["eigenvalue"] == pytest.approx(7.0 * before["eigenvalue"], rel=1e-15)
    assert min(abs(v - m["eigenvalue"]) for v in st.smallest_eigenvalues) <= 1e-12 * abs(m["eigenvalue"])
    assert m["zero_tolerance"] == pytest.approx(st.zero_tolerance, rel=1e-15)
    assert m["mode_extent"] == pytest.approx([3.0 * a for a in before["mode_extent"]], rel=1e-15)
    assert f"{m['eigenvalue']:.3g}" in m["explanation"] and f"{m['mode_extent'][1]:.3g}" in m["explanation"]
