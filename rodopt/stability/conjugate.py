"""The conjugate-point test: a second opinion on stability from the Hamiltonian side.

Along a solution x(s) = (r, q, n, nu) of (7.159) the Jacobi fields are the solutions of the
linearised system dx' = (df/dx) dx. The start conditions of the scene leave a 6-dimensional
family of them (for each position component: dr = 0 where held, dn = 0 where a dead load
sets n; at a clamp dq = 0 with the moment free, at a moment-free end dm = 0 with the frame
free; nu follows from m through nu = 2 sum m_i B_i q - 2 (r.n) q, the gauge of 7.162). A
point s* is conjugate to 0 when some Jacobi field of that family also meets the linearised
end conditions of the scene at s* (the same rules, 6 conditions): det D(s*) = 0 for the
6 x 6 matrix D(s) = B(s) Phi(s) Y0. With the Legendre condition K > 0, the Morse index of
the equilibrium is the number of conjugate points in (0, L) counted with multiplicity
(Jacobi, Morse): the same number the inertia of the reduced Hessian gives, from the other
formulation. Where a symmetry leaves a Jacobi field meeting every end condition for every
s* (the spin of an isotropic rod between moment-free ends, a free rigid rotation), D(s) is
singular everywhere and the test does not apply.

The state and the six fields are integrated in one call (a CasADi mapaccum of RK8 steps,
the fields the exact derivative of the discrete flow), and D is evaluated on the whole grid
at once. Conjugate points are found on that grid (lambda ds <= 0.15) as sign changes of
det D and as local minima of its smallest singular value (a double point, as for the straight isotropic rod, does not
change the sign), each refined by Brent's method; the multiplicity is the number of
singular values that vanish there.

Loads along the rod (rodopt.hamiltonian.loads): the solution obeys n' = -f and jumps by -P at
a point load; a dead load does not depend on the state, so the Jacobi equations keep the
linearisation of (7.159) with n = n(s), and dn does not jump. The start family and the end
conditions are unchanged (a free end's n(L) = F(L) is fixed, so dn(L) = 0 there). The
integration takes each interval's numbers as the shooting does (law, material, loads:
rodopt.hamiltonian.solve.interval_parameters) and adds the jump of n at a point load.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..geometry import quaternion as quat

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ..equilibrium import Equilibrium
    from ..scene.schema import Scene

STATE = 14
MAX_GROWTH = 20.0  # L sqrt(|n|/K) beyond which single integration loses the Jacobi fields
R, Q, N, NU = slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 14)
METHOD = ("conjugate points of the Jacobi equations (linearised 7.159) along the solution, "
          "integrated from s = 0 (fixed-step RK8, DOP853 tableau, one call); det and singular values "
          "of the 6 x 6 end-condition matrix")


@dataclass
class ConjugateTest:
    """The conjugate-point test along a solution of (7.159): whether it applies (and why not), the
    conjugate points s* with their multiplicity, their count, how well the integration closes at s =
    L."""
    applies: bool
    reason: str = ""
    points: list[dict] = field(default_factory=list)  # {"s": s*, "multiplicity": k}
    count: int = 0
    closure: float = float("nan")  # |x(L) from the integration - the end state of the solution|
    seconds: float = 0.0
    method: str = METHOD

    def to_dict(self) -> dict:
        """result.json's stability.conjugate_points: applies, reason, the points, count, closure,
        seconds and method."""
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
    """B (6 x 14): the linearised end conditions at a point x (dr_j or dn_j, dq or dm);
    x may be (M, 14): then B is (M, 6, 14)."""
    x = np.asarray(x, float)
    X = np.atleast_2d(x)
    q, nu = X[:, Q], X[:, NU]
    out = np.zeros((len(X), 6, STATE))
    for j in range(3):
        out[:, j, (R if held[j] else N).start + j] = 1.0
    Bq = np.einsum("ijl,ml->mij", quat.B, q)  # rows B_i q
    if clamped:  # dq . B_i q = 0: no small rotation of the frame
        out[:, 3:, Q] = Bq
    else:  # dm_i = (dnu . B_i q + nu . B_i dq) / 2 = 0
        out[:, 3:, NU] = 0.5 * Bq
        out[:, 3:, Q] = -0.5 * np.einsum("ijl,ml->mij", quat.B, nu)  # nu . B_i dq = -(B_i nu) . dq
    return out[0] if x.ndim == 1 else out


# -- integration and the search ---------------------------------------------------------------

RESOLUTION = 0.15  # lambda * ds per step of the Jacobi integration (the conjugate points' grid)
MIN_STEPS = 32  # at least this many steps over [0, L]: the grid the sign changes are read on


@lru_cache(maxsize=None)
def jacobi_step(k: int, law=None) -> ca.Function:
    """One RK8 step (rodopt.hamiltonian.rk, the DOP853 tableau) of the state and of k Jacobi
    fields: z = (x, vec Y) -> (x after dt, (d x_next / d x) Y). The fields are the exact
    derivative of the discrete flow (forward AD), so they are the Jacobi fields to the order
    of the flow; the interval's numbers in p (rodopt.hamiltonian.shooting.per_interval)."""
    from ..constitutive import Diagonal
    from ..hamiltonian import rk

    one = rk.step(False, Diagonal() if law is None else law)
    x = ca.SX.sym("x", STATE)
    Y = ca.SX.sym("Y", STATE, k)
    tau, dt = ca.SX.sym("tau"), ca.SX.sym("dt")
    p = ca.SX.sym("p", one.size1_in(3))
    xn = one(x, tau, dt, p)
    Yn = ca.jtimes(xn, x, Y)
    return ca.Function("jacobi_step", [ca.vertcat(x, ca.vec(Y)), tau, dt, p], [ca.vertcat(xn, ca.vec(Yn))],
                       ["z", "tau", "dt", "p"], ["zf"])


@lru_cache(maxsize=None)
def _jacobi_steps(k: int, count: int, law=None) -> ca.Function:
    return jacobi_step(k, law).mapaccum("jacobi_steps", count, [0], [0])


class JacobiFields:
    """The state and the Jacobi fields on a grid of s (one mapaccum call), and between the grid
    points by one partial step from the point before: ``sol(s)`` is z = (x, Y row-major)."""

    def __init__(self, s: np.ndarray, Z: np.ndarray, taus, dts, P, interval, k: int, law=None):
        self.s, self.Z = s, Z  # (M+1,), (M+1, 14 + 14 k) with Y row-major (14 x k)
        self.taus, self.dts, self.P, self.interval, self.k, self.law = taus, dts, P, interval, k, law
        finite = bool(np.all(np.isfinite(Z)))
        self.status = 0 if finite else -1
        self.message = "" if finite else "the Jacobi fields overflowed"

    def sol(self, s: float) -> np.ndarray:
        """z(s) = (x, Y row-major): the state and the Jacobi fields at s, by a partial step from the
        grid point before."""
        j = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2))
        ds = s - self.s[j]
        if ds == 0.0:
            return self.Z[j]
        h = self.P[0, j]
        z0 = self._casadi(self.Z[j])
        zf = np.asarray(jacobi_step(self.k, self.law)(z0, self.taus[j], ds / h, self.P[:, j])).ravel()
        return self._numpy(zf)

    def _casadi(self, z: np.ndarray) -> np.ndarray:
        return np.r_[z[:STATE], z[STATE:].reshape(STATE, self.k).ravel(order="F")]

    def _numpy(self, z: np.ndarray) -> np.ndarray:
        return np.r_[z[:STATE], z[STATE:].reshape(self.k, STATE).T.ravel()]


def _integrate(scene, x0: np.ndarray, Y0: np.ndarray, rate: float | None = None,
               min_steps: int = MIN_STEPS) -> JacobiFields:
    """The Jacobi fields Y' = (df/dx) Y, Y(0) = Y0, with the solution from x0, by the fixed-step
    RK8 on a grid fine enough to read conjugate points off it: lambda ds <= RESOLUTION with
    lambda = ``rate`` (the solution's turning rate, max(|u|, sqrt(|n|/K), 1/L)), steps
    uniform inside each interval between the breakpoints of the material and the loads, n
    jumping by -P at a point load (no tolerance to set: the order-8 fixed step at this
    resolution is exact to ~1e-12 relative)."""
    from ..constitutive import constitutive_of
    from ..hamiltonian.loads import jump_of
    from ..hamiltonian.material import Scales, breakpoints
    from ..hamiltonian.shooting import material_size
    from ..hamiltonian.solve import interval_parameters
    from ..scene.loads import load_model

    L = scene.rod.length
    law = constitutive_of(scene.rod).scaled(1.0, 1.0).law  # the law interval_parameters writes rows for
    x0 = np.asarray(x0, float)
    if rate is None:
        Kmin = float(np.min(scene.rod.stiffness.sample(np.linspace(0.0, L, 9))[:, :2]))
        m0 = 0.5 * np.einsum("j,ijl,l->i", x0[NU], quat.B, x0[Q])
        rate = max(np.sqrt(np.linalg.norm(x0[N]) / Kmin), np.linalg.norm(m0) / Kmin, 1.0 / L)
    inner = np.union1d(breakpoints(scene.rod), load_model(scene).breakpoints())
    nodes = np.unique(np.r_[0.0, inner[(inner > 1e-12 * L) & (inner < (1 - 1e-12) * L)], L])
    mat = interval_parameters(scene, nodes / L, Scales(length=1.0, stiffness=1.0))  # (J, per_interval)
    lengths = np.diff(nodes)
    total = max(min_steps, int(np.ceil(rate * L / RESOLUTION)))
    total = int(32 * np.ceil(total / 32))  # few distinct step counts: their Functions are cached
    per = np.maximum(2, np.round(total * lengths / L)).astype(int)
    interval = np.repeat(np.arange(len(lengths)), per)
    taus = np.concatenate([np.arange(c) / c for c in per])
    dts = np.concatenate([np.full(c, 1.0 / c) for c in per])
    P = mat[interval].T  # (per_interval, M): h, the law's material, the loads
    s = np.r_[0.0, nodes[interval] + lengths[interval] * (taus + dts)]
    k = Y0.shape[1]
    jumps = mat[:, material_size(law):]
    cuts = [j for j in range(len(lengths) - 1) if np.any(jump_of(jumps[j]) != 0)]  # n jumps at the end of j
    ends = np.cumsum(per)
    z = np.r_[x0, np.ravel(Y0, order="F")]
    pieces, start = [z[:, None]], 0
    for stop in [int(ends[j]) for j in cuts] + [len(taus)]:
        Z = np.asarray(_jacobi_steps(k, stop - start, law)(z, taus[None, start:stop], dts[None, start:stop],
                                                            P[:, start:stop]))
        pieces.append(Z)
        z = Z[:, -1].copy()
        if stop < len(taus):
            z[N] += jump_of(jumps[interval[stop - 1]])  # n(s_p+) = n(s_p-) - P; the fields do not jump
        start = stop
    Z = np.column_stack(pieces).T  # (M+1, 14 + 14 k), Y column-major
    Y = Z[:, STATE:].reshape(len(Z), k, STATE).transpose(0, 2, 1).reshape(len(Z), -1)
    return JacobiFields(s, np.column_stack([Z[:, :STATE], Y]), taus, dts, P, interval, k, law)


def units(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Fixed scalings that make D dimensionless: the columns are start perturbations of unit
    size (dn in K/L^2, dr in L, dm in K/L, dtheta in radians), the rows end conditions in the
    same units. A conjugate point can make whole rows vanish, so no scaling may depend on s."""
    L = scene.rod.length
    K = float(np.mean(scene.rod.stiffness.sample(np.array([0.0, L]))[:, :2]))
    ends = scene.ends
    cols = [K / L**2 if h else L for h in ends.start.held] + [K / L if ends.start.clamped else 1.0] * 3
    rows = [1 / L if h else L**2 / K for h in ends.end.held] + [1.0 if ends.end.clamped else L / K] * 3
    return np.array(rows), np.array(cols)


def inapplicable(scene: Scene, x0: np.ndarray, gauges: Sequence[dict] = ()) -> str:
    """Why the test cannot apply to this scene and start state ("" where it can)."""
    # spin and rigid rotations give Jacobi fields meeting every end condition at every s*; the
    # counter-spin's meets the clamp's only where d3 lies along its axis (at s = L)
    everywhere = [g["symmetry"] for g in gauges if g["symmetry"] in ("spin", "rigid rotation")]
    if everywhere:
        names = ", ".join(everywhere)
        return f"a symmetry ({names}) gives a Jacobi field meeting every end condition"
    from ..scene.loads import load_model

    L = scene.rod.length
    Kmin = float(np.min(scene.rod.stiffness.sample(np.linspace(0.0, L, 9))))
    n_along = load_model(scene).force_along(np.asarray(x0)[N], np.linspace(0.0, L, 65))
    growth = L * np.sqrt(np.max(np.linalg.norm(n_along, axis=1)) / Kmin)
    if growth > MAX_GROWTH:
        return (f"the Jacobi fields grow like exp(L sqrt(|n|/K)) = exp({growth:.3g}): one "
                "integration from s = 0 cannot resolve them")
    return ""


def _matrices(Z: np.ndarray, end_held, end_clamped, k: int, scaling) -> np.ndarray:
    """D(s) (M, 6, k) at the states z (M, 14 + 14 k), scaled by ``units``."""
    Z = np.atleast_2d(Z)
    D = end_conditions(Z[:, :STATE], end_held, end_clamped) @ Z[:, STATE:].reshape(len(Z), STATE, k)
    rows, cols = scaling
    return rows[None, :, None] * D * cols[None, None, :]


def conjugate_points(scene: Scene, x0: np.ndarray, *, x_end: np.ndarray | None = None, gauges: Sequence[dict] = (),
                     samples: int = MIN_STEPS, vanish: float = 1e-6, rate: float | None = None) -> ConjugateTest:
    """Conjugate points in (0, L) of the solution of (7.159) from the state x0 at s = 0.
    ``rate``: the solution's largest turning rate (sets the grid; from x0 when not given)."""
    t0 = time.perf_counter()
    reason = inapplicable(scene, x0, gauges)
    if reason:
        return ConjugateTest(False, reason)
    L = scene.rod.length
    ends = scene.ends
    start_held, end_held = ends.start.held, ends.end.held
    Y0 = start_family(np.asarray(x0, float), start_held, ends.start.clamped)
    sol = _integrate(scene, np.asarray(x0, float), Y0, rate=rate, min_steps=samples)
    if sol.status != 0:
        return ConjugateTest(False, f"the integration failed: {sol.message}", seconds=time.perf_counter() - t0)
    k = Y0.shape[1]
    closure = float(np.max(np.abs(sol.Z[-1, :7] - x_end[:7]))) if x_end is not None else float("nan")
    lo, hi = 1e-3 * L, (1 - 1e-3) * L
    inside = (sol.s > lo) & (sol.s < hi)
    grid = np.r_[lo, sol.s[inside], hi]
    Z = np.vstack([sol.sol(lo), sol.Z[inside], sol.sol(hi)])
    scaling = units(scene)
    D = _matrices(Z, end_held, ends.end.clamped, k, scaling)
    svals = np.linalg.svd(D, compute_uv=False)
    dets = np.linalg.det(D)
    # a double point (by symmetry) does not change the sign of det D: every local minimum of
    # the relative smallest singular value is refined too (the grid is coarse, lambda ds ~ 0.15,
    # so no threshold is put on the sampled value beyond "clearly not a minimum of a zero")
    smallest = svals[:, -1] / svals[:, 0]
    candidates = set(np.nonzero(np.sign(dets[:-1]) != np.sign(dets[1:]))[0])
    # minima inside and at the far end (a point just short of L lies between the last two
    # samples); not at s -> 0, where D(s) is singular (s = 0 is trivially conjugate to itself)
    right = np.r_[smallest[2:], np.inf]
    minima = np.nonzero((smallest[1:] <= smallest[:-1]) & (smallest[1:] <= right))[0] + 1
    candidates |= {int(i) for i in minima if smallest[i] < 0.3}
    points = []
    if candidates:
        from scipy.optimize import minimize_scalar

        sigma = lambda s: np.linalg.svd(_matrices(sol.sol(s), end_held, ends.end.clamped, k, scaling)[0],  # noqa: E731
                                        compute_uv=False)
        for i in sorted(candidates):
            a, b = grid[max(i - 1, 0)], grid[min(i + 2, len(grid) - 1)]
            res = minimize_scalar(lambda s: sigma(s)[-1], bounds=(a, b), method="bounded",
                                  options={"xatol": 1e-12 * L})
            sv = sigma(res.x)
            # the vanishing singular values: within a factor of the smallest one (a double point,
            # by symmetry, has two of the same size), not merely small
            mult = int(np.count_nonzero(sv <= min(1e3 * sv[-1], 1e-4 * sv[0])))
            at_end = res.x > hi - 1e-6 * L  # the minimum is at the end of the grid: L itself, not in (0, L)
            if sv[-1] < vanish * sv[0] and not at_end and not any(abs(p["s"] - res.x) < 1e-6 * L for p in points):
                points.append({"s": float(res.x), "multiplicity": max(mult, 1), "smallest_singular_value": float(sv[-1])})
    return ConjugateTest(True, "", points, sum(p["multiplicity"] for p in points), closure, time.perf_counter() - t0)


def state_of(equilibrium: Equilibrium, index: int = 0) -> np.ndarray:
    """(r, q, n, nu) of an equilibrium at one of its nodes (nu in the gauge of 7.162)."""
    q = equilibrium.q[index] / np.linalg.norm(equilibrium.q[index])
    return np.concatenate([equilibrium.r[index], q, equilibrium.n_along[index], equilibrium.nu[index]])


def conjugate_points_of(scene: Scene, equilibrium: Equilibrium, gauges: Sequence[dict] = (), **options) -> ConjugateTest:
    """The test along the solution from the state of ``equilibrium`` at s = 0."""
    if "rate" not in options:
        options["rate"] = turning_rate(scene, equilibrium)
    return conjugate_points(scene, state_of(equilibrium, 0), x_end=state_of(equilibrium, -1), gauges=gauges, **options)


def turning_rate(scene: Scene, equilibrium: Equilibrium) -> float:
    """max(|u|, sqrt(|n|/K_min), 1/L) along a solution: the rate its fields turn at."""
    L = scene.rod.length
    Kmin = float(np.min(scene.rod.stiffness.sample(np.linspace(0.0, L, 9))[:, :2]))
    u = float(np.max(np.linalg.norm(equilibrium.u, axis=1))) if len(equilibrium.u) else 0.0
    n = float(np.max(np.linalg.norm(equilibrium.n_along, axis=1)))
    return max(u, float(np.sqrt(n / Kmin)), 1.0 / L)
