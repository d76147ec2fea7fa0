"""Default starts for columns above their critical load, and the far-from-the-guess note.

A pinned column (start held, moment-free; end held on the axis, free along it) under a dead
compression P > pi^2 K/L^2, or a clamped-free column above pi^2 K/(4 L^2): the straight
column is a critical point with zero gradient (Ipopt stays on it, unstable), and a rod
hanging along the load is the tension state; neither is the column that was meant. The
default start is the buckled first mode, and the answer is the upright elastica (the closed
form of rodopt.references: pinned-pinned P L^2/K = 4 K(m)^2 at D/L = 2E/K - 1; the
clamped-free column is half of a pinned-pinned one of length 2 L).
"""

import contextlib
import io
import math

import numpy as np
import pytest

import rodopt
from rodopt.cli import main
from rodopt.geometry import quaternion as quat
from rodopt.references import elastica_pinned_pinned
from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational


def column(kind, P, elements=40, K=(1.0, 1.0, 1.0), direction=-1.0):
    start = {"position": [0, 0, 0]}
    end = {"force": [0, 0, direction * P]}
    if kind == "pinned":
        end["position"] = [0, 0, None]
    else:
        start["rotation"] = "identity"
    if kind == "clamped-clamped":  # the end clamp slides along the axis
        end.update(position=[0, 0, None], rotation="identity")
    return {"name": f"{kind}-column", "rod": {"length": 1.0, "stiffness": list(K)},
            "ends": {"start": start, "end": end}, "discretisation": {"elements": elements},
            "hamiltonian": {"enabled": False}}


def elastica_load(kind, eq) -> float:
    """P of the first-mode elastica with the end distance this solution reached."""
    D = float(eq.end_position[2])
    if kind == "pinned":
        return elastica_pinned_pinned(D, L=1.0)["P"]
    if kind == "clamped-clamped":
        # theta' = 0 at L/4 and 3L/4: the middle half is a pinned-pinned elastica of length
        # L/2, and so are the two outer quarters put end to end; each spans half of D
        return elastica_pinned_pinned(D / 2, L=0.5)["P"]
    return elastica_pinned_pinned(2 * D, L=2.0)["P"]  # the clamped-free column: half of one of length 2 L


@pytest.mark.parametrize("kind, P", [("pinned", 1.5 * math.pi**2), ("clamped", 4.0), ("clamped-clamped", 6 * math.pi**2)])
def test_a_column_above_its_critical_load_buckles_upright(kind, P):
    errors = []
    for N in (40, 80):
        r = rodopt.solve(build_scene(column(kind, P, N))).variational
        e = r.equilibrium
        assert r.converged and r.guess["buckled"] == {"pinned": "pinned-pinned", "clamped": "clamped-free"}.get(kind, kind)
        assert r.stability.stable, r.stability.describe()
        assert 0 < e.end_position[2] < 0.9  # upright, shortened: not hanging along the load (z < 0)
        assert np.max(np.abs(e.r[:, 0])) > 0.2 and abs(e.end_position[0]) < (1.0 if kind == "clamped" else 1e-9)
        assert not r.guess["distance"]["far"]
        errors.append(abs(elastica_load(kind, e) - P) / P)
    # the discretisation error of the end distance, O(h^2), and a fraction of (lambda h)^2 =
    # P h^2/K (0.17 to 0.21 measured on the three: the same per wavelength, whichever the ends)
    assert errors[1] < 0.3 * P / 80**2 and errors[0] / errors[1] == pytest.approx(4, rel=0.15)


def test_below_its_critical_load_the_column_stays_straight_and_upright():
    for kind, P in (("pinned", 0.8 * math.pi**2), ("clamped", 0.8 * math.pi**2 / 4), ("clamped-clamped", 3.2 * math.pi**2)):
        r = rodopt.solve(build_scene(column(kind, P))).variational
        assert r.converged and r.stability.stable and "buckled" not in r.guess
        assert np.allclose(r.equilibrium.r[:, :2], 0, atol=1e-12)
        assert r.equilibrium.end_position[2] == pytest.approx(1.0, abs=1e-12)


def test_a_pinned_rod_under_tension_stands_along_the_load():
    r = solve_variational(build_scene(column("pinned", 5.0, direction=+1.0)))
    assert r.converged and r.equilibrium.end_position[2] == pytest.approx(1.0, abs=1e-12)


def test_an_anisotropic_column_buckles_about_its_weak_axis():
    """K1 = 1 < K2 = 4: the critical load is pi^2 K1/(4 L^2); it bends about d1, toward d2 = y."""
    r = rodopt.solve(build_scene(column("clamped", 4.0, K=(1.0, 4.0, 1.0)))).variational
    e = r.equilibrium
    assert r.converged and r.stability.stable
    assert e.end_position[1] > 0.5 and abs(e.end_position[0]) < 1e-9
    assert abs(elastica_load("clamped", e) - 4.0) / 4.0 < 5e-3


def test_far_from_the_guess_is_said():
    """A cantilever (P L^2/K = 2 toward +x) started bent the other way: Ipopt finds the right
    state, 180 deg of frame and 1.4 L of tip away from the start, and says so."""
    scene = build_scene({"name": "far", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                         "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [2.0, 0, 0]}},
                         "discretisation": {"elements": 40}})
    s = np.linspace(0, 1, 41)
    backwards = quat.from_rotation_vector(np.outer(-3.0 * s, [0, 1, 0]))
    r = solve_variational(scene, guess=backwards)
    d = r.guess["distance"]
    assert r.converged and d["far"] and d["max_rotation"] > 2 * math.pi / 3 and d["max_displacement"] > 1.0
    assert any(w.startswith("far from the guess") and "solver.method: newton" in w and "rodopt sweep" in w
               for w in r.warnings)
    near = solve_variational(scene)  # the default straight start: 45 deg and 0.52 L at the tip
    assert near.converged and not near.guess["distance"]["far"] and not near.warnings
    assert np.allclose(r.equilibrium.end_position, near.equilibrium.end_position, atol=1e-9)


def test_the_cli_summary_says_far_from_the_guess(tmp_path):
    guess = tmp_path / "backwards.npz"
    s = np.linspace(0, 1, 41)
    np.savez(guess, s=s, q=quat.from_rotation_vector(np.outer(-3.0 * s, [0, 1, 0])))
    path = tmp_path / "far.yaml"
    path.write_text(f"""name: far
rod: {{length: 1.0, stiffness: [1.0, 1.0, 1.0]}}
ends:
  start: {{position: [0, 0, 0], rotation: identity}}
  end: {{force: [2.0, 0, 0]}}
discretisation: {{elements: 40}}
initial_guess: {{from: {guess}}}
hamiltonian: {{enabled: false}}
""")
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["run", "--no-render", str(path), "--out", str(tmp_path / "out")])
    assert code == 0
    assert any(line.startswith("  warning: far from the guess") for line in out.getvalue().splitlines())


def _pinned_clamped_elastica(theta_guess, s_guess, chord=0.8, angle=0.5, K=1.0):
    """The planar elastica of the pinned start and the end clamped at ``angle`` about y, its
    end held at (0, 0, chord), by scipy's solve_bvp (written here, independent of rodopt):
    theta the tangent's angle from z toward x, m_y = K theta', K theta'' = n_z sin theta -
    n_x cos theta (the y component of m' = n x d3 with n constant); theta'(0) = 0, r(0) = 0,
    theta(L) = angle, r(L) = (0, 0, chord); n = (n_x, 0, n_z) the unknown parameters."""
    from scipy.integrate import solve_bvp

    def f(s, y, p):
        nx, nz = p
        return np.vstack([y[1], (nz * np.sin(y[0]) - nx * np.cos(y[0])) / K, np.sin(y[0]), np.cos(y[0])])

    def bc(a, b, p):
        return np.array([a[1], a[2], a[3], b[0] - angle, b[2], b[3] - chord])

    y0 = np.vstack([theta_guess, np.gradient(theta_guess, s_guess), np.zeros_like(s_guess), s_guess * chord])
    sol = solve_bvp(f, bc, s_guess, y0, p=[0.0, 0.0], tol=1e-10, max_nodes=100_000)
    assert sol.success, sol.message
    return sol


def test_a_pinned_start_and_an_end_clamp_off_the_chord_converge_to_the_elastica():
    """Found by a reviewer: a pinned start and an end clamped 0.5 rad about y, its end held on
    the axis at 0.8 L, ended Search_Direction_Becomes_Too_Small on 20 elements. The default
    start did not meet the chord (0.87 L off): Gauss-Newton inverted singular values of
    rounding size into steps of 1e8. Now the start meets the chord and Ipopt converges; the
    force converges to the elastica's at the order 2 of the midpoint rule."""
    def scene(N):
        return build_scene({"name": "pinned-clamped", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                            "ends": {"start": {"position": [0, 0, 0]},
                                     "end": {"position": [0, 0, 0.8], "rotation": {"axis": [0, 1, 0], "angle": 0.5}}},
                            "discretisation": {"elements": N}, "hamiltonian": {"enabled": False}})

    results = {N: solve_variational(scene(N)) for N in (20, 40, 80)}
    r20 = results[20]
    assert r20.converged and r20.status == "Solve_Succeeded" and r20.guess["chord_residual"] < 1e-12
    d3 = quat.d3(r20.equilibrium.q)
    sol = _pinned_clamped_elastica(np.arctan2(d3[:, 0], d3[:, 2]), r20.equilibrium.s)
    exact = np.array([sol.p[0], 0.0, sol.p[1]])
    errors = [np.max(np.abs(results[N].equilibrium.force - exact)) for N in results]
    assert np.max(np.abs(exact)) > 1.0  # a bent rod with a force worth measuring
    order = np.polyfit(np.log([1 / N for N in results]), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.2) and errors[-1] < 1e-2 * np.max(np.abs(exact))
