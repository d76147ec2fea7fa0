"""The planar Hamiltonian cross-check: (7.159) in the plane, four states and n constant.

In the plane of rodopt.planar.model (t = d3(q_ref), b = e x t) the Hamiltonian system of a
rod whose frames are exp(theta e/2) q_ref is, with M = m.e the moment about the normal and
n = n0 - R^T eta (eta: the unknown force components along the held chord rows R):
    theta' = M / K_a + sigma u^_a,    M' = sin(theta) n_t - cos(theta) n_b,
    chi'   = (cos theta, sin theta),  eta' = 0
(m' = -d3 x n about e; chi = r - r(0) in plane coordinates). It is solved as a boundary-value
problem by multiple shooting with one fixed step of the order-8 Runge-Kutta method (the DOP853
tableau, as rodopt.hamiltonian.rk) per interval, all intervals in one vectorised numpy pass
with their exact discrete Jacobians: unknowns the states at the interval ends, Newton from the
variational solution. Intervals: lambda ds <= 0.15 (lambda = max(|kappa|, sqrt(|n|/K), 1/L)),
inside the linear pieces of the material tables. It is a different discretisation (the
continuous equations, not the discrete energy), so it checks the variational answer.
"""

from __future__ import annotations

import time
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from ..hamiltonian import system
from ..hamiltonian.material import Scales, breakpoints
from ..hamiltonian.rk import dop853_tableau
from ..hamiltonian.solve import HamiltonianResult
from ..equilibrium import Equilibrium
from ..scene.supports import supports_of
from ..constitutive import constitutive_of
from ..geometry import quaternion as quat
from .model import Plane, angles_of

if TYPE_CHECKING:
    from ..scene.schema import Scene
    from ..variational.solve import VariationalResult

RESOLUTION = 0.15
MIN_INTERVALS = 16


@lru_cache(maxsize=1)
def tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, c) of the DOP853 stages (rodopt.hamiltonian.rk), read once per process."""
    return dop853_tableau()


@lru_cache(maxsize=1)
def _stage_rows() -> tuple[np.ndarray, ...]:
    """The rows A[i, :i] of the stages' combinations (contiguous copies, read once per process)."""
    A = tableau()[0]
    return tuple(np.ascontiguousarray(A[i, :i]) for i in range(len(A)))


class PlanarFlow:
    """The planar field and one RK8 step of it over many intervals at once.

    The step is written for the structure of the field rather than for a general one: only
    (theta, M) are integrated as a coupled pair; chi' = (cos theta, sin theta) is the step's
    quadrature of the stage angles, and eta (hence n) is constant across a step. Its exact
    discrete Jacobian is carried as the forward sensitivities of the stage values to
    p = (theta_0, M_0, eta) (d/d chi_0 is the identity): a few numpy operations on arrays of
    the intervals per stage, whatever their number."""

    def __init__(self, plane: Plane):
        self.n0 = plane.dead_force
        self.R = plane.rows
        self.r = len(plane.rows)

    def force(self, eta: np.ndarray) -> np.ndarray:
        """n = n0 - R^T eta at every row of eta (M, r): (M, 2) in plane coordinates."""
        return self.n0[None, :] - eta @ self.R  # (M, 2)

    def step(self, z: np.ndarray, h: np.ndarray, Ka: np.ndarray, Kb: np.ndarray, ua: np.ndarray, ub: np.ndarray,
             jacobian: bool = True, energy: bool = False) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """One RK8 step of size h (per row) from z (M, n) of (theta', M', chi', eta') =
        (M/K + sigma u^, sin(theta) n_t - cos(theta) n_b, cos theta, sin theta, 0), K and u^
        linear in s across the step: z after it, d z_after / d z (M, n, n), and with ``energy``
        the integral of M^2/(2K) over the step.

        The pair (theta, M) and, with ``jacobian``, its sensitivities (d theta, d M)/dp are one
        array of 2 + 2P columns per row, so that a stage is a handful of numpy operations on it
        whatever the number of intervals (a stage's combination of the earlier ones is one
        matrix product)."""
        A, B, C = tableau()
        rows_of_A = _stage_rows()
        S, (rows, ns) = len(B), z.shape
        n = self.force(z[:, 4:4 + self.r])
        nt, nb = n[:, 0], n[:, 1]
        P = 2 + self.r if jacobian else 0  # sensitivities to theta_0, M_0, eta
        width = 2 + 2 * P
        y0 = np.zeros((rows, width))
        y0[:, :2] = z[:, :2]
        if jacobian:
            y0[:, 2] = 1.0  # d theta / d theta_0
            y0[:, 2 + P + 1] = 1.0  # d M / d M_0
            Rt, Rb = self.R[:, 0], self.R[:, 1]
        K_st = Ka + C[:, None] * (Kb - Ka)  # (S, rows): K and u^ at the stages
        u_st = ua + C[:, None] * (ub - ua)
        K_col = K_st[:, :, None]
        k = np.empty((S, rows, width))
        kflat = k.reshape(S, -1)
        cs, sn = np.empty((S, rows)), np.empty((S, rows))
        dth = [] if jacobian else None  # the stage values' d theta/dp (views of the stage values)
        es = np.empty((S, rows)) if energy else None
        hj = h[:, None]
        # each stage's numbers as before, written into their places (out=) rather than copied there
        for i in range(S):
            if i:
                y = (rows_of_A[i] @ kflat[:i]).reshape(rows, width)
                y *= hj
                y += y0
            else:
                y = y0
            th, M = y[:, 0], y[:, 1]
            c, s = np.cos(th, out=cs[i]), np.sin(th, out=sn[i])
            ki = k[i]
            col = ki[:, 0]
            np.divide(M, K_st[i], out=col)
            col += u_st[i]
            np.subtract(s * nt, c * nb, out=ki[:, 1])
            if energy:
                np.divide(M * M, 2 * K_st[i], out=es[i])
            if jacobian:
                dthi = y[:, 2:2 + P]
                dth.append(dthi)
                np.divide(y[:, 2 + P:], K_col[i], out=ki[:, 2:2 + P])
                dkM = ki[:, 2 + P:]
                np.multiply((c * nt + s * nb)[:, None], dthi, out=dkM)
                if self.r:  # d n / d eta = -R^T
                    dkM[:, 2:] -= s[:, None] * Rt - c[:, None] * Rb
        y1 = y0 + hj * (B @ kflat).reshape(rows, width)
        zn = z.copy()
        zn[:, :2] = y1[:, :2]
        zn[:, 2] += h * (B @ cs)
        zn[:, 3] += h * (B @ sn)
        dz = None
        if jacobian:
            dth = np.stack(dth)
            cols = [0, 1, *range(4, 4 + self.r)]
            dz = np.zeros((rows, ns, ns))
            dz[:, 0, cols] = y1[:, 2:2 + P]
            dz[:, 1, cols] = y1[:, 2 + P:]
            dz[:, 2, cols] = -hj * (B @ (sn[:, :, None] * dth).reshape(S, -1)).reshape(rows, P)
            dz[:, 3, cols] = hj * (B @ (cs[:, :, None] * dth).reshape(S, -1)).reshape(rows, P)
            idx = np.arange(2, ns)
            dz[:, idx, idx] = 1.0
        e = h * (B @ es) if energy else None
        return zn, dz, e


def _gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """np.gradient(f, x) of a 1-d f (second order inside, first order at the ends): its
    expressions and numbers, without its argument handling (a tenth of a cross-check)."""
    dx = np.diff(x)
    out = np.empty_like(f)
    if (dx == dx[0]).all():
        out[1:-1] = (f[2:] - f[:-2]) / (2.0 * dx[0])
        out[0] = (f[1] - f[0]) / dx[0]
        out[-1] = (f[-1] - f[-2]) / dx[0]
        return out
    dx1, dx2 = dx[:-1], dx[1:]
    a = -(dx2) / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    out[0] = (f[1] - f[0]) / dx[0]
    out[-1] = (f[-1] - f[-2]) / dx[-1]
    return out


def _grid(scene, plane: Plane, rate: float):
    """Interval ends in s and the material (K_a, sigma u^_a at both ends) of each interval."""
    from ..hamiltonian.solve import interval_parameters

    L = scene.rod.length
    rod = scene.rod
    uniform = rod.stiffness.constant is not None and rod.intrinsic_strains.constant is not None
    pieces = np.r_[0.0, breakpoints(rod), L]
    total = max(MIN_INTERVALS, int(np.ceil(rate * L / RESOLUTION)))
    nodes = [pieces[:1]]
    for a, b in zip(pieces[:-1], pieces[1:]):
        k = max(1, int(np.ceil(total * (b - a) / L)))
        nodes.append(a + (b - a) * np.arange(1, k + 1) / k)
    s = np.concatenate(nodes)
    a = plane.axis
    if uniform:
        K, uhat = constitutive_of(rod).at(s[:1])  # a uniform rod: the same numbers on every interval
        ones = np.ones(len(s) - 1)
        return s, K[0, a] * ones, K[0, a] * ones, plane.sign * uhat[0, a] * ones, plane.sign * uhat[0, a] * ones
    mat = interval_parameters(scene, s / L, Scales(length=1.0, stiffness=1.0))  # h, K_a, K_b, u^_a, u^_b, loads
    return s, mat[:, 1 + a], mat[:, 4 + a], plane.sign * mat[:, 7 + a], plane.sign * mat[:, 10 + a]


def solve_planar_hamiltonian(scene: Scene, variational: VariationalResult, *, tol: float | None = None,
                             max_iterations: int | None = None) -> HamiltonianResult:
    """Shoot the planar Hamiltonian system from a planar variational result (model "planar")
    of a scene loaded at its ends only (n constant; see ``applies``).
    Newton's tolerance (on the scaled residual) and iterations: hamiltonian.tol and
    hamiltonian.max_newton_iterations unless given; it goes on to rounding within them."""
    t0 = time.perf_counter()
    tol = scene.hamiltonian.tol if tol is None else tol
    max_iterations = scene.hamiltonian.max_newton_iterations if max_iterations is None else max_iterations
    plane: Plane = variational.plane
    sup = supports_of(scene)
    eq = variational.equilibrium
    L = scene.rod.length
    flow = PlanarFlow(plane)
    r = flow.r
    t, b, e = plane.t, plane.b, plane.normal
    theta_v = angles_of(eq.q / quat.norms(eq.q, keepdims=True), plane.q_ref, e)
    M_v = eq.moment_fixed @ e
    n_plane = np.array([eq.force @ t, eq.force @ b])
    eta0 = plane.rows @ (plane.dead_force - n_plane) if r else np.zeros(0)
    K_nodes, uhat_nodes = constitutive_of(scene.rod).at(eq.s)  # the material at the samples
    K_min = float(K_nodes[:, plane.axis].min())
    kappa = np.abs(_gradient(theta_v, eq.s)).max() if len(eq.s) > 2 else 0.0
    rate = max(kappa, np.sqrt(np.linalg.norm(n_plane) / K_min), 1.0 / L)
    s, Ka, Kb, ua, ub = _grid(scene, plane, rate)
    h = np.diff(s)
    ns = 4 + r
    Z = np.zeros((len(s), ns))
    Z[:, 0] = np.interp(s, eq.s, theta_v)
    Z[:, 1] = np.interp(s, eq.s, M_v)
    rel = eq.r - eq.r[0]
    Z[:, 2] = np.interp(s, eq.s, rel @ t)
    Z[:, 3] = np.interp(s, eq.s, rel @ b)
    Z[:, 4:] = eta0
    moment_unit = max(float(np.abs(M_v).max()), K_min / L)
    units = np.array([1.0, moment_unit, L, L] + [moment_unit / L] * r)

    n_all, M = Z.size, len(h)
    nF = 3 + M * ns + 1 + r
    last, end_row = (len(s) - 1) * ns, 3 + M * ns
    blocks = np.arange(M)

    # the Newton matrix's rows that do not depend on Z: the boundary rows and the identity
    # blocks of the defects (Z_j+1 - step(Z_j)) / units, as (block, row, node, column)
    fixed = np.zeros((nF, n_all))
    fixed[0, 0 if plane.theta_start is not None else 1] = 1.0 if plane.theta_start is not None else 1 / moment_unit
    fixed[1, 2] = fixed[2, 3] = 1 / L
    fixed[3:end_row].reshape(M, ns, M + 1, ns)[blocks, :, blocks + 1, :] = np.diag(1 / units)
    if plane.theta_end is not None:
        fixed[end_row, last] = 1.0
    else:
        fixed[end_row, last + 1] = 1 / moment_unit
    for i in range(r):
        fixed[end_row + 1 + i, last + 2:last + 4] = plane.rows[i] / L

    def residual(Z, stepped):
        """The scaled shooting residual at Z, and its Jacobian where ``stepped`` carries the
        steps' Jacobians; ``stepped`` = flow.step(Z[:-1], h, ...)."""
        zn, dz, _ = stepped
        F = np.empty(nF)
        F[0] = Z[0, 0] - plane.theta_start if plane.theta_start is not None else Z[0, 1] / moment_unit
        F[1], F[2] = Z[0, 2] / L, Z[0, 3] / L
        F[3:end_row] = ((Z[1:] - zn) / units).ravel()
        F[end_row] = Z[-1, 0] - plane.theta_end if plane.theta_end is not None else Z[-1, 1] / moment_unit
        if r:
            F[end_row + 1:] = (plane.rows @ Z[-1, 2:4] - plane.target) / L
        if dz is None:
            return F, None
        Jm = fixed.copy()
        Jm[3:end_row].reshape(M, ns, M + 1, ns)[blocks, :, blocks, :] = -dz / units[:, None]
        return F, Jm

    def stepped(Z, jacobian=True, energy=False):
        return flow.step(Z[:-1], h, Ka, Kb, ua, ub, jacobian, energy)

    # LAPACK's LU and solve direct, as scipy's lu_factor and lu_solve call them (without their
    # argument checks: a Newton iteration is a few hundred unknowns)
    from scipy.linalg.lapack import dgecon, dgetrf, dgetrs

    history, converged, cond = [], False, float("nan")
    it, lu, Jm, chord = 0, None, None, False
    for it in range(max_iterations + 1):
        # within tol the Jacobian of the last iteration is the Jacobian here to O(tol): one step
        # with it (a chord step, no sensitivities) reaches rounding as a Newton step would
        chord = lu is not None and not chord and history[-1] <= tol
        F, J_here = residual(Z, stepped(Z, jacobian=not chord))
        res = float(np.abs(F).max())
        history.append(res)
        if not np.isfinite(res) or it == max_iterations:
            break
        if not chord:
            Jm = J_here
            lu = dgetrf(Jm)[:2]
            if not np.all(np.diag(lu[0])):  # exactly singular
                lu = None
                break
        dZ = dgetrs(*lu, -F)[0]
        Z = Z + dZ.reshape(Z.shape)
        # converged once within tol and the step has reached rounding (or within 1e-3 tol: done)
        small = float(np.abs(dZ).max()) <= 1e-12 * max(1.0, float(np.abs(Z).max()))
        if res <= tol and (small or res <= 1e-3 * tol):
            converged = True
            # the 1-norm condition number of the Newton matrix (LAPACK's estimate from its LU), as
            # the spatial shooting reports it
            rcond, _ = dgecon(lu[0], float(np.abs(Jm).sum(axis=0).max()), norm="1")
            cond = 1.0 / rcond if rcond > 0 else float("inf")
            break
    # in one pass: the full steps at the answer (its residual and energy per interval), the
    # samples' partial steps and the error estimate's first half steps (steps are row by row)
    j = np.clip(np.searchsorted(s, eq.s, side="right") - 1, 0, len(h) - 1)
    ds = eq.s - s[j]
    frac = ds / h[j]
    Km, um = 0.5 * (Ka + Kb), 0.5 * (ua + ub)
    n_s = len(j)
    cat = np.concatenate
    out, _, energies = flow.step(cat([Z[:-1], Z[j], Z[:-1]]), cat([h, ds, 0.5 * h]), cat([Ka, Ka[j], Ka]),
                                 cat([Kb, Ka[j] + frac * (Kb[j] - Ka[j]), Km]), cat([ua, ua[j], ua]),
                                 cat([ub, ua[j] + frac * (ub[j] - ua[j]), um]), jacobian=False, energy=True)
    final = (out[:M], None, energies[:M])
    both = out[M:]
    F, _ = residual(Z, final)
    res = float(np.abs(F).max())
    converged = converged and res <= tol
    finite = bool(np.all(np.isfinite(Z)))
    halves = converged and lu is not None
    equilibrium = (_sampled(plane, sup, flow, Z, both[:n_s], final[2], eq.s, K_nodes, uhat_nodes)
                   if finite else None)
    integration_error = np.inf
    if halves:
        two, _, _ = flow.step(both[n_s:], 0.5 * h, Km, Kb, um, ub, jacobian=False)
        integration_error = _integration_error(final[0], two, Z, units, lu)
    status = "converged" if converged else "max_iterations"
    message = ("converged" if converged else
               f"planar shooting did not converge in {it} Newton iterations (residual {res:.3g})")
    result = PlanarHamiltonianResult(
        scene_name=scene.name, status=status, converged=converged, message=message, equilibrium=equilibrium,
        residual=res, boundary_residual={"end": float(np.abs(F[-(1 + r):]).max())}, seconds=time.perf_counter() - t0,
        build_seconds=0.0, segments=len(h), intervals=len(h), iterations=it, tension_parameter=L * np.sqrt(
            np.linalg.norm(n_plane) / K_min), condition=cond, rtol=0.0, atol=0.0, tol=tol, history=history,
        integrator="rk8", steps=1)
    result.integration_error = integration_error
    return result


# Safety factor on the step-halving estimate of the integration error (the estimate itself is
# the coarse steps' error to a relative 1/256: order 8).
INTEGRATION_SAFETY = 3.0


def _integration_error(full: np.ndarray, two: np.ndarray, Z: np.ndarray, units: np.ndarray, lu) -> float:
    """The integration's own error in the converged states, relative to each state's unit,
    measured: the defects the converged shooting leaves against two half steps per interval
    (``full``: one step from each interval start, ``two``: two half steps; order 8: the
    one-step defects' error to 1/256) carried through the shooting's Newton matrix (``lu``: the
    LU of the last Newton iteration's, a rounding away from the answer), as the states would
    move to meet them; so the conditioning of the boundary value problem (large near a
    bifurcation) is in it, not only the growth along s. INTEGRATION_SAFETY times that, with the
    rounding of the states (1e-15 of their size) as the floor."""
    from scipy.linalg.lapack import dgetrs

    F = np.zeros(lu[0].shape[0])
    F[3:3 + (two.size)] = ((full - two) / units).ravel()  # the defect rows: (Z_j+1 - step(Z_j)) / units
    dZ = dgetrs(*lu, -F)[0].reshape(Z.shape)
    rounding = 1e-15 * float((np.abs(Z) / units).max())
    return float(INTEGRATION_SAFETY * (np.abs(dZ) / units).max() + rounding)


def applies(scene: Scene, variational: VariationalResult) -> bool:
    """The planar shooting takes a planar result whose loads act at the ends only (n constant);
    loads along the rod are cross-checked by the spatial shooting, which takes them."""
    from ..scene.loads import load_model

    return getattr(variational, "model", "spatial") == "planar" and not load_model(scene).active


class PlanarHamiltonianResult(HamiltonianResult):
    def to_dict(self) -> dict:
        """result.json's hamiltonian for the planar shooting: the spatial one's keys, the model, the
        integrator and the residual scaling."""
        out = super().to_dict()
        out["model"] = "planar"
        out["shooting"] = "multiple"
        out["integrator"] = {"method": "planar (theta, M, chi; n constant): one rk8 step (DOP853 tableau) per "
                                       "interval, all intervals vectorised, exact discrete Jacobians",
                             "intervals": self.intervals}
        out["residual_scaling"] = "angles in radians, moments by max |M|, lengths by L, forces by max |M|/L"
        out["integration_error"] = getattr(self, "integration_error", None)
        return out


def _sampled(plane, sup, flow, Z, z, e, samples, K_nodes, uhat_nodes) -> Equilibrium:
    """The solution at the samples as a 3-D Equilibrium: z (len(samples), n) the states there
    (one partial RK8 step from the interval start before each), e the elastic energy
    int M^2/(2K) ds of each interval, K_nodes and uhat_nodes the material at the samples."""
    t, b = plane.t, plane.b
    n_plane = flow.force(Z[:1, 4:])[0]
    n = n_plane[0] * t + n_plane[1] * b
    chord = Z[-1, 2] * t + Z[-1, 3] * b
    r0 = sup.start_from_chord(chord)
    r = r0 + np.outer(z[:, 2], t) + np.outer(z[:, 3], b)
    q = plane.frames(z[:, 0])
    m = np.zeros((len(samples), 3))
    m[:, plane.axis] = plane.sign * z[:, 1]
    u = uhat_nodes + m / K_nodes
    nu = system.conjugate_from_moments(q, m, r, n)
    energy = float(e.sum())
    potential = -float(np.dot(sup.end_force, r[-1]) + np.dot(sup.start_force, r[0]))
    return Equilibrium(method="hamiltonian", s=np.asarray(samples, float).copy(), r=r, q=q, u=u, m=m, force=n,
                       energy=energy, nu=nu, extras={"total_energy": energy + potential})
