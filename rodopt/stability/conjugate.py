"""The conjugate-point test: a second opinion on stability from the Hamiltonian side.

Along a solution x(s) = (r, q, n, nu) of (7.159) the Jacobi fields are the solutions of the
linearised system dx' = (df/dx) dx. The start conditions of the scene leave a 6-dimensional
family of them (for each position component: dr = 0 where held, dn = 0 where a dead load
sets n; at a clamp dq = 0 with the moment free, at a moment-free end dm = 0 with the frame
free; nu follows from m through nu = 2 sum m_i B_i q - 2 (r.n) q, the gauge of 7.162). A
point s* is conjugate to 0 when some Jacobi field of that family also meets the linearised
end conditions of the scene at s* (the same rules, 6 conditions): det D(s*) = 0 for the
6 x 6 matrix D(s) = B(s) Phi(s) Y0. With the Legendre condition d2W/dw2 > 0 (strict convexity, checked
before any solve), the Morse index of
the equilibrium is the number of conjugate points in (0, L) counted with multiplicity
(Jacobi, Morse): the same number the inertia of the reduced Hessian gives, from the other
formulation. Where a symmetry leaves a Jacobi field meeting every end condition for every
s* (the spin of an isotropic rod between moment-free ends, a free rigid rotation), D(s) is
singular everywhere and the test does not apply.

Conjugate points are found on a fine grid of s as sign changes of det D and as local minima
of its smallest singular value (a double point, as for the straight isotropic rod, does not
change the sign), each refined by Brent's method; the multiplicity is the number of
singular values that vanish there.

Loads along the rod (rodopt.hamiltonian.loads): the solution obeys n' = -f and jumps by -P at
a point load; a dead load does not depend on the state, so the Jacobi equations keep the
linearisation of (7.159) with n = n(s), and dn does not jump. The start family and the end
conditions are unchanged (a free end's n(L) = F(L) is fixed, so dn(L) = 0 there).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from ..geometry import quaternion as quat

STATE = 14
MAX_GROWTH = 20.0  # L sqrt(|n|/K) beyond which single integration loses the Jacobi fields
R, Q, N, NU = slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 14)
METHOD = ("conjugate points of the Jacobi equations (linearised 7.159) along the solution, "
          "integrated from s = 0 (DOP853); det and singular values of the 6 x 6 end-condition matrix")


@lru_cache(maxsize=None)
def _functions(law) -> dict[str, ca.Function]:
    """The vector field of (7.159) (rodopt.hamiltonian.system) with a dead load per length, and
    its Jacobian in x (which the load does not enter)."""
    from ..hamiltonian.system import vector_field_sx

    x = ca.SX.sym("x", STATE)
    K, uhat, load = ca.SX.sym("K", law.size), ca.SX.sym("uhat", 3), ca.SX.sym("f", 3)
    f, _ = vector_field_sx(x, K, uhat, load, law)
    return {"f": ca.Function("hamiltonian_field", [x, K, uhat, load], [f]),
            "df": ca.Function("hamiltonian_field_jacobian", [x, K, uhat, load], [ca.jacobian(f, x)])}


@dataclass
class ConjugateTest:
    applies: bool
    reason: str = ""
    points: list[dict] = field(default_factory=list)  # {"s": s*, "multiplicity": k}
    count: int = 0
    closure: float = float("nan")  # |x(L) from the integration - the end state of the solution|
    seconds: float = 0.0
    method: str = METHOD

    def to_dict(self) -> dict:
        return {"applies": self.applies, "reason": self.reason, "conjugate_points": self.points,
                "count": self.count, "closure": self.closure, "seconds": self.seconds, "method": self.method}


# -- the start family and the end conditions --------------------------------------------------


def _conjugate_momentum_jacobian(r, q, n, m):
    """d nu / d(dr, dtheta, dn, dm) for nu = 2 sum m_i B_i q - 2 (r.n) q, dq = 1/2 sum th_i B_i q."""
    Bq = np.einsum("ijl,l->ji", quat.B, q)  # (4, 3): columns B_i q
    dq_dtheta = 0.5 * Bq
    Bm = np.einsum("i,ijl->jl", m, quat.B)  # sum m_i B_i (4 x 4)
    d_r = -2 * np.outer(q, n)
    d_theta = (2 * Bm - 2 * np.dot(r, n) * np.eye(4)) @ dq_dtheta
    d_n = -2 * np.outer(q, r)
    d_m = 2 * Bq
    return dq_dtheta, d_r, d_theta, d_n, d_m


def start_family(x0: np.ndarray, held: tuple[bool, bool, bool], clamped: bool) -> np.ndarray:
    """Y0 (14 x 6): the Jacobi fields' initial values that the start conditions allow."""
    r, q, n, nu = x0[R], x0[Q], x0[N], x0[NU]
    m = 0.5 * np.einsum("j,ijl,l->i", nu, quat.B, q)
    dq_dth, d_r, d_th, d_n, d_m = _conjugate_momentum_jacobian(r, q, n, m)
    cols = []
    for j in range(3):  # position pair (r_j, n_j): the one not held is free
        v = np.zeros(STATE)
        if held[j]:
            v[N.start + j] = 1.0
            v[NU] = d_n[:, j]
        else:
            v[R.start + j] = 1.0
            v[NU] = d_r[:, j]
        cols.append(v)
    for i in range(3):  # frame pair (theta_i, m_i): the frame at a clamp, the moment at a free end
        v = np.zeros(STATE)
        if clamped:
            v[NU] = d_m[:, i]
        else:
            v[Q] = dq_dth[:, i]
            v[NU] = d_th[:, i]
        cols.append(v)
    return np.column_stack(cols)


def end_conditions(x: np.ndarray, held: tuple[bool, bool, bool], clamped: bool) -> np.ndarray:
    """B (6 x 14): the linearised end conditions at a point x (dr_j or dn_j, dq or dm)."""
    q, nu = x[Q], x[NU]
    rows = []
    for j in range(3):
        b = np.zeros(STATE)
        b[(R if held[j] else N).start + j] = 1.0
        rows.append(b)
    Bq = np.einsum("ijl,l->ij", quat.B, q)  # rows B_i q
    Bnu = np.einsum("ijl,l->ij", quat.B, nu)
    for i in range(3):
        b = np.zeros(STATE)
        if clamped:  # dq . B_i q = 0: no small rotation of the frame
            b[Q] = Bq[i]
        else:  # dm_i = (dnu . B_i q + nu . B_i dq) / 2 = 0
            b[NU] = 0.5 * Bq[i]
            b[Q] = -0.5 * Bnu[i]  # nu . B_i dq = -(B_i nu) . dq (B_i skew)
        rows.append(b)
    return np.vstack(rows)


# -- integration and the search ---------------------------------------------------------------


class _Pieces:
    """solve_ivp results on consecutive pieces of [0, L], read as one dense output."""

    def __init__(self, results, starts):
        self.results, self.starts = results, np.asarray(starts)
        self.status = max(r.status for r in results)
        self.message = "; ".join(r.message for r in results if r.status != 0)

    def sol(self, s):
        i = int(np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.results) - 1))
        return self.results[i].sol(s)


def _integrate(scene, x0: np.ndarray, Y0: np.ndarray, rtol: float):
    from ..constitutive import constitutive_of
    from ..scene.loads import load_model
    from ..scene.scales import scales_of

    law = constitutive_of(scene.rod)
    fns = _functions(law.law)
    loads = load_model(scene)
    L = scene.rod.length
    uniform = scene.rod.uniform
    K0, u0 = law.at(np.array([0.0]))
    K0, u0 = K0[0], u0[0]

    def material(s):
        if uniform:
            return K0, u0
        K, u = law.at(np.array([s]))
        return K[0], u[0]

    k = Y0.shape[1]

    def rhs(s, z, side):
        K, u = material(s)
        load = loads.density(np.array([s]), side=side(s))[0]
        x = z[:STATE]
        f = np.asarray(fns["f"](x, K, u, load)).ravel()
        J = np.asarray(fns["df"](x, K, u, load))
        Y = z[STATE:].reshape(STATE, k)
        return np.concatenate([f, (J @ Y).ravel()])

    z0 = np.concatenate([x0, Y0.ravel()])
    # absolute tolerances in the scene's units, component by component (rodopt.scene.scales):
    # one number for all would be lost on a rod of 1e50 or 1e-50 (hours, or no accuracy)
    state = scales_of(scene.rod).state()
    atol = rtol * 1e-2 * np.concatenate([state, (state[:, None] / units(scene)[1][None, :k]).ravel()])
    # One piece between consecutive breakpoints (the field is smooth on each, so no step size
    # limit is needed: a limit of the shortest piece made a point load at s = 1e-6 L cost 1e6
    # steps); at a point load n (not the Jacobi fields) jumps by -P.
    cuts = np.unique(np.concatenate([[0.0, L], scene.rod.stiffness.breakpoints(), scene.rod.intrinsic_strains.breakpoints(),
                                     loads.breakpoints()]))
    jumps: dict[float, np.ndarray] = {}
    for s, P in zip(loads.point_s, loads.point_forces):  # several loads at one s add up
        jumps[float(s)] = jumps.get(float(s), 0.0) - P
    results = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        side = lambda s, b=b: "left" if s >= b else "right"  # noqa: E731  f of this piece at its end
        res = solve_ivp(rhs, (a, b), z0, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                        t_eval=None, first_step=None, args=(side,))
        results.append(res)
        if res.status != 0:
            break
        z0 = res.y[:, -1].copy()
        z0[N] += jumps.get(float(b), 0.0)
    return results[0] if len(results) == 1 else _Pieces(results, cuts[:len(results)])


def units(scene) -> tuple[np.ndarray, np.ndarray]:
    """Fixed scalings that make D dimensionless: the columns are start perturbations of unit
    size (dn in K/L^2, dr in L, dm in K/L, dtheta in radians), the rows end conditions in the
    same units. A conjugate point can make whole rows vanish, so no scaling may depend on s."""
    L = scene.rod.length
    K = float(np.mean(scene.rod.stiffness.sample(np.array([0.0, L]))[:, :2]))
    ends = scene.ends
    cols = [K / L**2 if h else L for h in ends.start.held] + [K / L if ends.start.clamped else 1.0] * 3
    rows = [1 / L if h else L**2 / K for h in ends.end.held] + [1.0 if ends.end.clamped else L / K] * 3
    return np.array(rows), np.array(cols)


def _matrix(sol, s: float, end_held, end_clamped, k: int, scaling) -> np.ndarray:
    z = sol.sol(s)
    D = end_conditions(z[:STATE], end_held, end_clamped) @ z[STATE:].reshape(STATE, k)
    rows, cols = scaling
    return rows[:, None] * D * cols[None, :]


def conjugate_points(scene, x0: np.ndarray, *, x_end: np.ndarray | None = None, gauges=(), rtol: float = 1e-11,
                     samples: int = 1200, vanish: float = 1e-6) -> ConjugateTest:
    """Conjugate points in (0, L) of the solution of (7.159) from the state x0 at s = 0."""
    t0 = time.perf_counter()
    # spin and rigid rotations give Jacobi fields meeting every end condition at every s*; the
    # counter-spin's meets the clamp's only where d3 lies along its axis (at s = L)
    everywhere = [g["symmetry"] for g in gauges if g["symmetry"] in ("spin", "rigid rotation")]
    if everywhere:
        names = ", ".join(everywhere)
        return ConjugateTest(False, f"a symmetry ({names}) gives a Jacobi field meeting every end condition")
    from ..scene.loads import load_model

    L = scene.rod.length
    Kmin = float(np.min(scene.rod.stiffness.sample(np.linspace(0.0, L, 9))))
    n_along = load_model(scene).force_along(np.asarray(x0)[N], np.linspace(0.0, L, 65))
    growth = L * np.sqrt(np.max(np.linalg.norm(n_along, axis=1)) / Kmin)
    if growth > MAX_GROWTH:
        return ConjugateTest(False, f"the Jacobi fields grow like exp(L sqrt(|n|/K)) = exp({growth:.3g}): one "
                                    "integration from s = 0 cannot resolve them")
    ends = scene.ends
    start_held, end_held = ends.start.held, ends.end.held
    Y0 = start_family(np.asarray(x0, float), start_held, ends.start.clamped)
    sol = _integrate(scene, np.asarray(x0, float), Y0, rtol)
    if sol.status != 0:
        return ConjugateTest(False, f"the integration failed: {sol.message}", seconds=time.perf_counter() - t0)
    k = Y0.shape[1]
    closure = float(np.max(np.abs(sol.sol(L)[:STATE][:7] - x_end[:7]))) if x_end is not None else float("nan")
    lo, hi = 1e-3 * L, (1 - 1e-3) * L
    grid = np.linspace(lo, hi, samples)
    scaling = units(scene)
    svals, dets = [], []
    for s in grid:
        D = _matrix(sol, s, end_held, ends.end.clamped, k, scaling)
        svals.append(np.linalg.svd(D, compute_uv=False))
        dets.append(np.linalg.det(D))
    svals, dets = np.array(svals), np.array(dets)
    smallest = svals[:, -1]
    candidates = set(np.nonzero(np.sign(dets[:-1]) != np.sign(dets[1:]))[0])
    minima = np.nonzero((smallest[1:-1] <= smallest[:-2]) & (smallest[1:-1] <= smallest[2:]))[0] + 1
    candidates |= {int(i) for i in minima if smallest[i] < 1e-2 * svals[i, 0]}
    points = []
    sigma = lambda s: np.linalg.svd(_matrix(sol, s, end_held, ends.end.clamped, k, scaling), compute_uv=False)  # noqa: E731
    for i in sorted(candidates):
        a, b = grid[max(i - 1, 0)], grid[min(i + 2, len(grid) - 1)]
        res = minimize_scalar(lambda s: sigma(s)[-1], bounds=(a, b), method="bounded",
                              options={"xatol": 1e-12 * L})
        sv = sigma(res.x)
        # the vanishing singular values: within a factor of the smallest one (a double point,
        # by symmetry, has two of the same size), not merely small
        mult = int(np.count_nonzero(sv <= min(1e3 * sv[-1], 1e-4 * sv[0])))
        if sv[-1] < vanish * sv[0] and not any(abs(p["s"] - res.x) < 1e-6 * L for p in points):
            points.append({"s": float(res.x), "multiplicity": max(mult, 1), "smallest_singular_value": float(sv[-1])})
    return ConjugateTest(True, "", points, sum(p["multiplicity"] for p in points), closure, time.perf_counter() - t0)


def state_of(equilibrium, index: int = 0) -> np.ndarray:
    """(r, q, n, nu) of an equilibrium at one of its nodes (nu in the gauge of 7.162)."""
    q = equilibrium.q[index] / np.linalg.norm(equilibrium.q[index])
    return np.concatenate([equilibrium.r[index], q, equilibrium.n_along[index], equilibrium.nu[index]])


def conjugate_points_of(scene, equilibrium, gauges=(), **options) -> ConjugateTest:
    """The test along the solution from the state of ``equilibrium`` at s = 0."""
    return conjugate_points(scene, state_of(equilibrium, 0), x_end=state_of(equilibrium, -1), gauges=gauges, **options)
