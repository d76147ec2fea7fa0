"""Shooting against the closed forms: the Hamiltonian solution is exact up to the
integrator (1e-9 or better in force, end moment and shape), far below the O(h^2) error of
the variational solution it started from."""

import numpy as np
import pytest
from analytic import bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned, helix_frames
from conftest import cantilever, clamped_clamped, natural_helix, pinned_pinned

from rodopt.geometry import quaternion as quat
from rodopt.hamiltonian import solve_hamiltonian
from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational

EXACT = 1e-9
INTEGRATOR = {"name": "cvodes"}


@pytest.fixture(params=["cvodes", "rk8"], autouse=True)
def integrator(request):
    """Every closed form is met by both integrators: CVODES and the fixed-step order 8."""
    INTEGRATOR["name"] = request.param
    yield request.param
    INTEGRATOR["name"] = "cvodes"


def shoot(mapping, **options):
    scene = build_scene(mapping)
    v = solve_variational(scene)
    assert v.converged, v.message
    options.setdefault("integrator", INTEGRATOR["name"])
    h = solve_hamiltonian(scene, v.equilibrium, **options)
    assert h.converged, h.message
    assert h.residual <= scene.hamiltonian.tol
    assert h.equilibrium.method == "hamiltonian" and np.array_equal(h.equilibrium.s, v.equilibrium.s)
    return v.equilibrium, h


@pytest.mark.parametrize("D, segments", [(0.8, 1), (0.5, 3), (0.1, "auto"), (-0.2, "auto")])
def test_clamped_clamped_elastica(D, segments):
    exact = elastica_clamped_clamped(D)
    v, h = shoot(clamped_clamped(D, elements=60), segments=segments)
    e = h.equilibrium
    assert abs(-e.force[2] - exact["P"]) < EXACT * exact["P"]
    assert np.linalg.norm(e.force[:2]) < EXACT * exact["P"]
    assert abs(np.linalg.norm(e.start_moment) - exact["end_moment"]) < EXACT * exact["end_moment"]
    assert abs(np.linalg.norm(e.end_moment) - exact["end_moment"]) < EXACT * exact["end_moment"]
    # the clamped-clamped isotropic elastica can turn about its chord with a counter-spin:
    # compare the shape in its own plane
    r = e.r
    radial = np.linalg.norm(r[:, :2], axis=1) * np.sign(r[len(r) // 2, :2] @ r[:, :2].T + 1e-300)
    ref = exact["shape"](e.s)
    assert np.max(np.abs(radial - ref[:, 0])) < EXACT and np.max(np.abs(r[:, 2] - ref[:, 2])) < EXACT
    assert "counter-spin" in h.symmetries
    # the variational start was only O(h^2) accurate
    assert abs(-v.force[2] - exact["P"]) > 1e4 * abs(-e.force[2] - exact["P"])


@pytest.mark.parametrize("D", [0.9, 0.6, 0.2])
def test_pinned_pinned_elastica(D):
    exact = elastica_pinned_pinned(D)
    v, h = shoot(pinned_pinned(D, elements=60))
    e = h.equilibrium
    assert abs(-e.force[2] - exact["P"]) < EXACT * exact["P"]
    ref = exact["shape"](e.s)
    ref[:, 0] *= np.sign(e.r[len(e.s) // 2, 0])
    assert np.max(np.abs(e.r - ref)) < EXACT
    assert np.max(np.abs(e.m[[0, -1]])) < EXACT
    assert set(h.symmetries) == {"spin", "rotation"}


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0, 5.0])
def test_bisshopp_drucker_cantilever(alpha):
    exact = bisshopp_drucker(alpha)
    v, h = shoot(cantilever(alpha, elements=60))
    e = h.equilibrium
    assert abs(e.end_position[0] - exact["delta_over_L"]) < EXACT
    assert np.array_equal(e.force, [alpha, 0.0, 0.0])
    assert np.allclose(e.start_moment, np.cross(e.end_position - e.start_position, e.force), atol=EXACT)
    assert np.max(np.abs(e.end_moment)) < EXACT
    assert abs(v.end_position[0] - exact["delta_over_L"]) > 1e3 * abs(e.end_position[0] - exact["delta_over_L"])


def test_natural_helix():
    uhat = np.array([2.0, 0.0, 1.5])
    v, h = shoot(natural_helix(elements=60, uhat=tuple(uhat)))
    e = h.equilibrium
    exact = helix_frames(e.s, uhat)
    assert np.max(np.abs(e.m)) < EXACT and np.max(np.abs(e.u - uhat)) < EXACT
    assert np.max(np.abs(e.r - exact["r"])) < EXACT
    assert np.max(np.abs(e.directors - exact["R"])) < EXACT
    assert np.max(np.abs(np.linalg.norm(e.q, axis=1) - 1)) < EXACT


def test_starts_from_a_rough_coarse_solution():
    """Issue 5 refines coarse variational solutions: 12 elements are enough of a start."""
    scene = build_scene(clamped_clamped(0.5, elements=12))
    v = solve_variational(scene)
    exact = elastica_clamped_clamped(0.5)
    fine_s = np.linspace(0, 1, 201)
    h = solve_hamiltonian(scene, v.equilibrium, samples=fine_s, integrator=INTEGRATOR["name"])
    assert h.converged, h.message
    assert len(h.equilibrium.s) == 201
    assert abs(-h.equilibrium.force[2] - exact["P"]) < EXACT * exact["P"]
    assert abs(-v.equilibrium.force[2] - exact["P"]) > 0.1


def test_literal_end_angle_is_kept():
    """Twisting by a and a + 2 pi: q(L) = Q and -Q, two equilibria; each shooting keeps its own."""
    twist = []
    for angle in (0.5, 0.5 + 2 * np.pi):
        mapping = clamped_clamped(0.9, elements=60)
        mapping["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": angle}
        v, h = shoot(mapping)
        assert np.allclose(h.equilibrium.q[-1], quat.from_axis_angle([0, 0, 1], angle), atol=1e-10)
        twist.append(h.equilibrium.m[0, 2])
    assert abs(twist[1] - twist[0]) > 1.0
