"""Multiple shooting where single shooting provably cannot, failures reported as failures,
material tables with jumps, and the scene section."""

import numpy as np
import pytest
from analytic import tension_boundary_layer
from conftest import cantilever, clamped_clamped, tension_cantilever

import rodopt
from rodopt.hamiltonian import diagnose, solve_hamiltonian
from rodopt.scene import SceneError, build_scene
from rodopt.variational.solve import solve_variational


@pytest.fixture(scope="module")
def tension():
    """L sqrt(T/K) = 50: the variational start and the multiple-shooting solution."""
    scene = build_scene(tension_cantilever(T=2500.0, beta=1.0, elements=400))
    v = solve_variational(scene)
    assert v.converged
    return scene, v.equilibrium, solve_hamiltonian(scene, v.equilibrium)


def test_multiple_shooting_solves_the_strong_tension_boundary_layer(tension):
    scene, _, h = tension
    exact = tension_boundary_layer(2500.0, 1.0)
    assert h.converged, h.message
    assert h.tension_parameter == pytest.approx(50.0)
    assert h.segments == 13 and h.shooting == "multiple"  # auto: ceil(50 / 4); the measured growth agrees
    assert 20 < h.segment_growth < 200  # exp(50/13) = 47 in balanced units
    e = h.equilibrium
    assert abs(np.linalg.norm(e.start_moment) - exact["start_moment"]) < 1e-9 * exact["start_moment"]
    assert np.max(np.abs(e.end_position - exact["tip"])) < 1e-9
    theta = np.arctan2(e.r[1:, 0] - e.r[:-1, 0], e.r[1:, 2] - e.r[:-1, 2])  # chord angles: O(h^2) of theta
    assert np.max(np.abs(theta - exact["theta"](0.5 * (e.s[1:] + e.s[:-1])))) < 0.1 * (exact["lambda"] / 400) ** 2


def test_single_shooting_cannot_certify_it(tension):
    """Started on the exact solution, single shooting already misses m(L) = 0 by far more than
    its tolerance: m(0) to double precision, amplified by the unstable mode, is not enough. From
    the variational start Newton lands on another equilibrium (the rod bent back against its
    load), which the cross-check calls a disagreement."""
    from rodopt.checks.crosscheck import assess

    scene, v, h = tension
    tol = scene.hamiltonian.tol
    single = diagnose(scene, h.equilibrium, segments=1)
    assert single["residual"] > 10 * tol
    s1 = solve_hamiltonian(scene, v, segments=1)
    exact = tension_boundary_layer(2500.0, 1.0)
    assert s1.converged, s1.message  # a solution of (7.159) ...
    assert np.max(np.abs(s1.equilibrium.end_position - exact["tip"])) > 0.1  # ... but not this one
    agreement = assess(scene, v, s1.equilibrium)["agreement"]
    assert agreement["verdict"] == "disagree" and "position" in agreement["exceeded"]


def test_failed_shooting_is_reported_as_failed():
    """No second opinion, and on 40 elements (lambda h = 0.25) no coarser mesh resolved enough
    to check the order of convergence: the answer stands unconfirmed, with the a-priori error bar."""
    scene = build_scene(clamped_clamped(0.5, elements=40, hamiltonian={"max_newton_iterations": 0}))
    result = rodopt.solve(scene)
    d = result.to_dict()
    assert d["variational"]["converged"] and d["status"] == "unconfirmed"
    assert d["message"].startswith("the cross-check failed") and "no coarser mesh resolves" in d["message"]
    assert d["answer"]["source"] == "variational" and d["answer"]["elements"] == [40]
    assert d["answer"]["error_basis"].startswith("the a-priori estimate")
    assert d["hamiltonian"]["status"] == "max_iterations" and d["hamiltonian"]["converged"] is False
    assert d["hamiltonian"]["residual"] > scene.hamiltonian.tol
    assert d["comparison"]["agreement"]["verdict"] == "cross-check failed"
    assert d["cross_check"] == "cross-check failed"
    assert "max_position_difference" not in d["comparison"]  # no comparison against a non-solution


def test_cross_check_sections_and_keys():
    d = rodopt.solve(build_scene(cantilever(2.0, elements=80))).to_dict()
    h, c = d["hamiltonian"], d["comparison"]
    for key in ("status", "force", "start_moment", "end_position", "end_quaternion", "residual", "seconds", "segments"):
        assert key in h, key
    assert "nu.q + 2 r.n = 0" in h["gauge"]
    for key in ("max_position_difference", "max_rotation_difference", "force_difference", "balance_residual",
                "integrals_drift", "agreement"):
        assert key in c, key
    assert set(c["balance_residual"]) == {"variational", "hamiltonian"}
    assert c["integrals_drift"]["m3"] is not None and c["integrals_drift"]["H"] is not None
    assert c["agreement"]["verdict"] == "agree" and "thresholds" in c["agreement"]
    anisotropic = rodopt.solve(build_scene(cantilever(2.0, elements=40) | {"rod": {"length": 1.0, "stiffness": [1, 2, 1]}}))
    assert anisotropic.to_dict()["comparison"]["integrals_drift"]["m3"] is None


def test_disabled_cross_check():
    d = rodopt.solve(build_scene(cantilever(1.0, elements=40, ) | {"hamiltonian": {"enabled": False}})).to_dict()
    assert d["hamiltonian"]["status"] == "disabled" and d["cross_check"] == "not run"


def test_stiffness_table_with_a_jump():
    """Integration segment-wise between the table's breakpoints: the integrals hold across the
    jump, the moment is continuous and the strain jumps by m (1/K+ - 1/K-)."""
    mapping = clamped_clamped(0.6, elements=80)
    mapping["rod"]["stiffness"] = {"s": [0, 0.3, 0.5, 0.5, 1], "values": [[1, 1, 1], [2, 1.5, 1], [2, 2, 1], [1, 1, 0.5], [1.5, 1, 0.5]]}
    result = rodopt.solve(build_scene(mapping))
    h = result.sections["hamiltonian"]
    assert h.converged, h.message
    assert h.intervals >= 3
    c = result.to_dict()["comparison"]
    for name in ("moment", "q_norm", "gauge"):
        assert c["integrals_drift_by_solution"][name]["hamiltonian"] < 1e-9, name
        flat = c["integrals_drift"][name]
        assert isinstance(flat, float) and flat == max(c["integrals_drift_by_solution"][name].values())
    assert c["integrals_drift"]["H"] is None and c["integrals_drift"]["m3"] is None
    assert c["agreement"]["verdict"] == "agree"
    scene = result.scene
    at = np.array([0.5 - 1e-10, 0.5, 0.5 + 1e-10])
    e = solve_hamiltonian(scene, result.equilibrium, samples=at).equilibrium
    assert np.max(np.abs(e.m[2] - e.m[0])) < 1e-8
    K = scene.rod.stiffness.sample(at)
    assert np.allclose(e.u[2] - e.u[0], e.m[1] * (1 / K[2] - 1 / K[0]), atol=1e-8)
    assert np.max(np.abs(e.u[1] - e.u[2])) < 1e-8  # at the jump itself: the right limit


@pytest.mark.parametrize("bad, message", [
    ({"segments": 0}, "hamiltonian.segments"), ({"segments": "many"}, "hamiltonian.segments"),
    ({"enabled": "yes"}, "hamiltonian.enabled"), ({"rtol": 0}, "hamiltonian.rtol"), ({"segmets": 2}, "did you mean 'segments'"),
])
def test_scene_section_is_validated(bad, message):
    with pytest.raises(SceneError, match=message.replace("'", ".")):
        build_scene(cantilever() | {"hamiltonian": bad})


def test_unknown_option_is_refused():
    scene = build_scene(cantilever(elements=20))
    v = solve_variational(scene)
    with pytest.raises(TypeError, match="segmnts"):
        solve_hamiltonian(scene, v.equilibrium, segmnts=2)


def test_disagreement_beyond_the_thresholds_is_unconfirmed():
    """Thresholds far below the mesh error: the verdict says disagree and names what exceeded
    (every measure that carries a discretisation error), the answer is unconfirmed."""
    d = rodopt.solve(build_scene(cantilever(2.0, elements=40) | {"hamiltonian": {"agreement_factor": 1e-6}})).to_dict()
    assert d["variational"]["converged"] and d["hamiltonian"]["status"] == "converged"
    assert d["cross_check"] == "disagree" and d["status"] == "unconfirmed"
    exceeded = set(d["comparison"]["agreement"]["exceeded"])
    assert {"position", "rotation", "quaternion", "start_moment", "energy", "variational balance"} <= exceeded


def test_gauge_free_node_coordinates_and_their_jacobians():
    """y = (r, q, n, nu + 2 (r.n) q/|q|^2) and back, with the Jacobians the multiple-shooting
    matrix is assembled from, against central differences."""
    from rodopt.hamiltonian.shooting import _gauge_jacobian, gauge_free, with_gauge

    rng = np.random.default_rng(3)
    x = rng.standard_normal(14) * np.r_[np.ones(7), 100 * np.ones(3), 50 * np.ones(4)]
    y = gauge_free(x)
    assert np.allclose(with_gauge(y), x, rtol=1e-14, atol=1e-12)
    q, nu, r, n = x[3:7], x[10:14], x[0:3], x[7:10]
    assert np.dot(y[10:14], q) == pytest.approx(np.dot(nu, q) + 2 * np.dot(r, n), rel=1e-12)
    for f, z, sign in ((gauge_free, x, 1.0), (with_gauge, y, -1.0)):
        J = _gauge_jacobian(z, sign)
        eps = 1e-6
        fd = np.column_stack([(f(z + eps * e) - f(z - eps * e)) / (2 * eps) for e in np.eye(14)])
        assert np.allclose(J, fd, rtol=1e-7, atol=1e-6)


def test_dense_output_into_numpy_is_the_integrators_call():
    """The samples written into numpy arrays by CasADi's buffer interface are the integrator's
    own output (its DM, converted), state by state and the energy, on a bent clamped rod."""
    from rodopt.hamiltonian.shooting import Sampler
    from rodopt.hamiltonian.solve import set_up

    scene = build_scene(clamped_clamped(0.7, elements=40, K=(1.0, 1.3, 0.8)))
    v = solve_variational(scene)
    sh = set_up(scene, v.equilibrium)
    starts, _ = sh.problem.states(sh.w0, sh.p)
    sampler = Sampler(1e-10, 1e-12, sh.law.law)
    taus = np.r_[np.linspace(0.0, 1.0, 17)[1:], 0.5, 1e-14]  # repeated and tiny taus too
    x0, material = np.asarray(starts)[:, 0], sh.material[0]
    xs, energy = sampler.interval(x0, material, taus)
    rounded = np.round(np.r_[taus, 1.0], 15)
    unique, cols = np.unique(rounded, return_inverse=True)
    out = sampler._integrator(tuple(unique.tolist()))(x0=x0, p=material)
    assert xs.shape == (14, len(taus))
    assert np.array_equal(xs, np.asarray(out["xf"])[:, cols.ravel()[:-1]])
    assert energy == float(np.asarray(out["qf"]).ravel()[-1])
    with pytest.raises(RuntimeError):
        sampler.interval(x0[:-1], material, taus)
