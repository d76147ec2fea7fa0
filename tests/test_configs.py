"""Every shipped scene runs, converges and pins a number against theory."""

from pathlib import Path

import numpy as np
import pytest
from analytic import bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned, heavy_cantilever_bvp, helix_frames

import rodopt
from rodopt.variational.solve import solve_variational

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def run(name, elements=None):
    scene = rodopt.load_scene(CONFIGS / f"{name}.yaml")
    if elements:
        scene = scene.with_elements(elements)
    r = solve_variational(scene)
    assert r.converged, r.message
    return scene, r.equilibrium


def test_every_config_is_pinned_here():
    pinned = {name[len("test_config_"):].replace("_", "-") for name in globals() if name.startswith("test_config_")}
    shipped = {p.stem for p in CONFIGS.glob("*.yaml")}
    assert shipped <= pinned, f"configs without a test: {sorted(shipped - pinned)}"


def test_config_euler_clamped_clamped():
    scene, e = run("euler-clamped-clamped")
    exact = elastica_clamped_clamped(0.9)
    N = scene.discretisation.elements
    assert -e.force[2] == pytest.approx(exact["P"], rel=exact["P"] / N**2)


def test_config_euler_pinned_pinned():
    scene, e = run("euler-pinned-pinned")
    exact = elastica_pinned_pinned(0.9)
    assert -e.force[2] == pytest.approx(exact["P"], rel=2 * exact["P"] / scene.discretisation.elements**2)


def test_config_cantilever():
    scene, e = run("cantilever")
    assert e.end_position[0] == pytest.approx(bisshopp_drucker(2.0)["delta_over_L"], abs=2 / 200**2)


def test_config_natural_helix():
    scene, e = run("natural-helix")
    uhat = np.array(scene.rod.intrinsic_strains.constant)
    exact = helix_frames(e.s, uhat)
    h = scene.rod.length / scene.discretisation.elements
    assert np.max(np.abs(e.r - exact["r"])) < scene.rod.length * (h * np.linalg.norm(uhat)) ** 2
    assert np.max(np.abs(e.m)) < 1e-9


def test_config_twisted_clamped():
    scene, e = run("twisted-clamped")
    angle, K3, L = 6.0, 0.6, 1.0
    theta = angle / scene.discretisation.elements  # rotation per element
    assert np.allclose(e.r[:, :2], 0, atol=1e-9)  # straight
    assert e.end_position[2] == pytest.approx(L, abs=1e-12)
    # m3 = K3 angle / L up to the O(theta^2) of the midpoint strains
    assert np.allclose(e.m[:, 2], K3 * angle / L, rtol=theta**2 / 4)


def test_config_anisotropic_tapered():
    """No closed form: the meshes converge at order 2 towards the Hamiltonian shooting's
    solution, an independent one of the same equations (7.159)."""
    from rodopt.hamiltonian import solve_hamiltonian

    scene, e = run("anisotropic-tapered")
    h = solve_hamiltonian(scene, e)
    assert h.converged, h.message
    exact = h.equilibrium.end_position
    tips = [run("anisotropic-tapered", N)[1].end_position for N in (200, 400, 800)]
    errors = [np.linalg.norm(t - exact) for t in tips]
    assert errors[0] / errors[1] == pytest.approx(4, rel=0.1) and errors[1] / errors[2] == pytest.approx(4, rel=0.1)
    limit = (4 * tips[2] - tips[1]) / 3  # Richardson: order 4, far closer than either mesh
    assert np.linalg.norm(limit - exact) < 0.05 * errors[2]


def test_config_cantilever_alpha3():
    """The study scene of issue 5: its reference: section names the closed form it pins."""
    from rodopt.scene.reference import reference_solution
    from rodopt.study.reference_errors import reference_errors

    scene, e = run("cantilever-alpha3")
    exact = bisshopp_drucker(3.0)
    assert e.end_position[0] == pytest.approx(exact["delta_over_L"], abs=2 / 200**2)
    errors = reference_errors(e, reference_solution(scene))
    assert errors["position"] < 2 / 200**2 and errors["energy"] < 3 * 3 / 200**2


def test_config_stiffening_arc():
    """The arc of any convex W: curvature theta/L, moment dW/dw1 = K1 w + beta w^3 at w = 1.5."""
    scene, e = run("stiffening-arc")
    h = scene.rod.length / scene.discretisation.elements
    w = 1.5
    assert np.allclose(e.u, [w, 0, 0], atol=(w * h) ** 2)
    assert np.allclose(e.start_moment, [w + 2.0 * w**3, 0, 0], rtol=(w * h) ** 2, atol=1e-9)
    assert e.start_moment[0] == pytest.approx(8.25, rel=(w * h) ** 2)


def test_config_coupled_helix():
    """Turned about an eigen-axis a of the coupled stiffness matrix: u = theta a/L, m = lambda u,
    the centre line the helix of a constant rotation rate about a."""
    scene, e = run("coupled-helix")
    K = scene.rod.stiffness.matrices()[0]
    a = np.asarray(scene.ends.end.rotation.rotation_vector) / 2.0
    lam = 1.5 + np.sqrt(0.5)
    assert np.allclose(K @ a, lam * a, atol=1e-12)  # the scene turns it about an eigen-axis
    h, kappa = 1.0 / scene.discretisation.elements, 2.0
    assert np.allclose(e.u, kappa * a, atol=(kappa * h) ** 2)
    assert np.allclose(e.moment_fixed, lam * kappa * a, atol=lam * (kappa * h) ** 2)
    ez = np.array([0.0, 0.0, 1.0])
    tip = (np.sin(kappa) / kappa * ez + (1 - np.cos(kappa)) / kappa * np.cross(a, ez)
           + (1 - np.sin(kappa) / kappa) * np.dot(a, ez) * a)
    assert np.allclose(e.end_position, tip, atol=(kappa * h) ** 2)


def test_config_heavy_cantilever():
    """Clamped along +x, weight 3 and a tip load 1 along -z: the planar elastica of
    analytic.heavy_cantilever_bvp (clamp along z, loads along +x there) turned onto the scene."""
    scene, e = run("heavy-cantilever")
    tip, m0 = heavy_cantilever_bvp(-3.0, np.array([1.0, 0.0, 0.0]))
    exact = np.array([tip[2], 0.0, -tip[0]])  # the rotation about y by pi/2: z -> x, x -> -z
    assert np.allclose(e.force, [0, 0, -4.0], atol=1e-12)  # n(0) = F + w L e_z: the clamp's reaction is -n(0)
    assert np.max(np.abs(e.end_position - exact)) < 2e-5  # O(h^2): 1.1e-5 on 100 elements
    assert np.max(np.abs(e.start_moment - m0)) < 2e-5 * np.linalg.norm(m0)


def _strip_elastica(P, EI, L):
    """The planar elastica of a cantilever under a dead tip force P perpendicular to its clamp,
    solved here: theta' = M/EI, M' = -P cos(theta) (M = P (z(L) - z(s))), y' = sin, z' = cos."""
    from scipy.integrate import solve_bvp

    s = np.linspace(0, L, 101)
    sol = solve_bvp(lambda x, y: np.vstack([y[1] / EI, -P * np.cos(y[0]), np.sin(y[0]), np.cos(y[0])]),
                    lambda a, b: np.array([a[0], b[1], a[2], a[3]]), s,
                    np.vstack([P * L**2 / (2 * EI) * s / L, P * (L - s), 0 * s, s]), tol=1e-12, max_nodes=100000)
    assert sol.status == 0
    theta, M, y, z = sol.sol(L)
    return {"y": y, "z": z, "theta": theta, "root_moment": sol.sol(0.0)[1]}


def test_config_steel_strip():
    """SI units, a section and a material: the tip load of the strip against the planar
    elastica solved here, and small-deflection beam theory to its O(alpha^2)."""
    scene = rodopt.load_scene(CONFIGS / "steel-strip.yaml")
    E, G, w, t, L, P = 2.0e11, 8.0e10, 0.02, 0.0005, 0.3, 0.1
    EI = E * w * t**3 / 12
    assert scene.rod.stiffness.constant[:2] == pytest.approx((EI, E * t * w**3 / 12), rel=1e-15)
    # Saint-Venant's J (Roark's approximation agrees to 1e-4), not the thin strip's w t^3/3
    a, b = w / 2, t / 2
    assert scene.rod.stiffness.constant[2] == pytest.approx(G * a * b**3 * (16 / 3 - 3.36 * b / a), rel=1e-4)
    s = rodopt.solve(scene.replace("hamiltonian.enabled", False)).summary
    ref = _strip_elastica(P, EI, L)
    # relative, the mesh's O(h^2); measured: -0.24/N^2 (y), -0.61/N^2 (z), 0.0067/N^2 (tip
    # angle), 0.0019/N^2 (root moment), asserted with some room
    N = scene.discretisation.elements
    tol, tol_moment = 1 / N**2, 0.02 / N**2
    d = s["tip_displacement"]["value"]
    assert d[0] == 0.0
    assert d[1] == pytest.approx(ref["y"], rel=tol)
    assert d[2] == pytest.approx(ref["z"] - L, rel=tol)
    assert s["tip_rotation"]["angle"] == pytest.approx(ref["theta"], rel=tol_moment)
    assert s["max_bending_moment"]["value"] == pytest.approx(ref["root_moment"], rel=tol_moment)
    assert s["stresses"]["max_bending_stress"]["value"] == pytest.approx(ref["root_moment"] * (t / 2) / (w * t**3 / 12),
                                                                        rel=tol_moment)
    assert s["stresses"]["max_bending_stress"]["s"] == 0.0
    assert s["reactions"]["start"]["force"] == pytest.approx([0, -P, 0], abs=1e-15)
    # the clamp's couple balances the load's moment about it: -(r(L) - r(0)) x F = [P z(L), 0, 0]
    assert s["reactions"]["start"]["moment"] == pytest.approx([P * (L + d[2]), 0, 0], rel=1e-10, abs=1e-18)
    # small-deflection theory: 21.6 mm, 0.108 rad, 36 MPa, each high by O(alpha^2)
    alpha = P * L**2 / EI
    for value, beam in ((d[1], P * L**3 / (3 * EI)), (s["tip_rotation"]["angle"], P * L**2 / (2 * EI)),
                        (s["stresses"]["max_bending_stress"]["value"], P * L * (t / 2) / (w * t**3 / 12))):
        assert 0 < beam / value - 1 < alpha**2 / 4
    assert d[1] == pytest.approx(0.021486, abs=1e-6)  # the numbers the scene's comments quote
