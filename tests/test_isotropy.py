"""One isotropy tolerance (rodopt.scene.supports.ISOTROPY_RTOL) for every place that asks.

A rod within the tolerance of isotropic is treated as isotropic everywhere, with a note, so
its Morse index is the isotropic rod's; outside it the spin of the bending plane is a real
mode, whose eigenvalue is linear in the anisotropy (the elastic energy of the buckled shape
bent about the stiffer axis falls by (K2 - K1) int u2^2 / 2 as the plane turns toward the
softer one)."""

from __future__ import annotations

import numpy as np
import pytest

import rodopt
from rodopt.constitutive import constitutive_of
from rodopt.scene.supports import ISOTROPY_RTOL, supports_of
from rodopt.stability import stability_of
from rodopt.variational.solve import solve_variational

CLAMPED = {"start": {"position": [0, 0, 0], "rotation": "identity"},
           "end": {"position": [0, 0, 0.9], "rotation": "identity"}}
PINNED = {"start": {"position": [0, 0, 0]}, "end": {"position": [0, 0, 0.9]}}


def _scene(eps: float, ends=CLAMPED, stiffness=None):
    K = stiffness if stiffness is not None else [1.0, 1.0 + eps, 1.0]
    return rodopt.load_scene({"name": "iso", "rod": {"length": 1.0, "stiffness": K}, "ends": ends,
                              "discretisation": {"elements": 40}})


def _stability(scene):
    r = solve_variational(scene)
    assert r.converged
    return stability_of(r)


@pytest.mark.parametrize("ends, mode", [(CLAMPED, "counter-spin"), (PINNED, "spin")])
def test_within_the_tolerance_the_rod_is_isotropic_with_a_note(ends, mode):
    exact, near = _scene(0.0, ends), _scene(1e-9, ends)
    assert near.rod.isotropic
    notes = supports_of(near).notes
    assert any("within the isotropy tolerance" in n and "1.0e-09" in n for n in notes)
    assert not any("isotropy tolerance" in n for n in supports_of(exact).notes)
    a, b = _stability(exact), _stability(near)
    assert a.negative_eigenvalues == b.negative_eigenvalues == 0
    assert [m["symmetry"] for m in a.zero_modes] == [m["symmetry"] for m in b.zero_modes]
    assert mode in [m["symmetry"] for m in b.zero_modes]
    assert np.allclose(a.smallest_eigenvalues[:3], b.smallest_eigenvalues[:3], rtol=1e-7)


def test_outside_the_tolerance_the_spin_of_the_plane_is_a_mode_linear_in_the_anisotropy():
    lows = {}
    for eps in (1e-6, 1e-5):
        s = _scene(eps)
        assert not s.rod.isotropic and supports_of(s).counter_axis is None
        assert not any("isotropy tolerance" in n for n in supports_of(s).notes)
        st = _stability(s)
        assert st.negative_eigenvalues == 1  # bent about the stiffer axis: a saddle
        lows[eps] = st.smallest_eigenvalues[0]
    assert lows[1e-5] / lows[1e-6] == pytest.approx(10.0, rel=0.02)


@pytest.mark.parametrize("stiffness, isotropic", [
    ([1.0, 1.0, 0.7], True),
    ([1.0, 1.0 + 0.5 * ISOTROPY_RTOL, 0.7], True),
    ([1.0, 1.0 + 2 * ISOTROPY_RTOL, 0.7], False),
    ([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0.7]], True),  # a matrix, no coupling
    ([[1.0, 1e-6, 0], [1e-6, 1.0, 0], [0, 0, 0.7]], False),  # K12
    ([[1.0, 0, 0], [0, 1.0, 3e-9], [0, 3e-9, 0.7]], True),  # K23 within the tolerance
])
def test_the_scene_the_law_and_the_supports_agree(stiffness, isotropic):
    s = _scene(0.0, stiffness=stiffness)
    law = constitutive_of(s.rod)
    rows, _ = law.element(np.linspace(0, 1, 5))
    assert s.rod.isotropic is isotropic
    assert law.law.isotropic(rows) is isotropic
    assert (supports_of(s).counter_axis is not None) is isotropic


def test_clamp_axis_reads_each_of_its_conditions_from_p():
    """rodopt.variational.symmetry.clamp_axis (the counter-spin's axis, read from the NLP's p):
    the rod clamped at both ends along e3 has it; each condition broken alone in p takes it away
    (an intrinsic bending, an anisotropic section, a dead load across the axis, an end clamp
    turned off it), and a dead load along the axis keeps it. Its conditions are tested in an
    order chosen for speed, so each must be seen whichever comes first."""
    import numpy as np

    import rodopt
    from rodopt.geometry import quaternion as quat
    from rodopt.variational.mesh import scene_mesh
    from rodopt.variational.solve import discrete_problem
    from rodopt.variational.symmetry import clamp_axis

    scene = rodopt.load_scene("configs/euler-clamped-clamped.yaml").with_elements(20)
    N = len(scene_mesh(scene).nodes) - 1
    setup = discrete_problem(scene, np.tile([0, 0, 0, 1.0], (N + 1, 1)))
    problem, p = setup.problem, np.asarray(setup.p, float)
    off = problem.params.offsets
    assert np.array_equal(clamp_axis(problem, p), [0.0, 0.0, 1.0])

    def changed(name, change):
        q = p.copy()
        block = q[off[name]].copy()
        q[off[name]] = change(block)
        return clamp_axis(problem, q)

    size = problem.layout.law.size

    def anisotropic(rows):
        rows = rows.reshape(-1, size).copy()
        rows[:, 0] *= 1.5  # K1 != K2
        return rows.ravel()

    def bent(u):
        u = u.reshape(-1, 3).copy()
        u[:, 0] = 0.1
        return u.ravel()

    def across(w):
        w = w.reshape(-1, 3).copy()
        w[:, 0] += 0.1
        return w.ravel()

    def along(w):
        w = w.reshape(-1, 3).copy()
        w[:, 2] += 0.3
        return w.ravel()

    turned = quat.multiply(np.asarray(p[off["q_end"]]), quat.from_rotation_vector(np.array([0.05, 0.0, 0.0])))
    assert changed("uhat", bent) is None
    assert changed("material", anisotropic) is None
    assert changed("w", across) is None
    assert changed("q_end", lambda q: turned) is None
    assert np.array_equal(changed("w", along), [0.0, 0.0, 1.0])
