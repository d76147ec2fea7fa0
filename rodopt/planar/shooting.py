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
from typing import TYPE_CHECKING

import numpy as np

from ..hamiltonian import system
from ..hamiltonian.material import Scales, breakpoints
from ..hamiltonian.rk import dop853_tableau
from ..hamiltonian.solve import HamiltonianResult
from ..equilibrium import Equilibrium
from ..scene.supports import supports_of
from ..constitutive import constitutive_of
from .model import Plane, angles

if TYPE_CHECKING:
    from ..scene.schema import Scene
    from ..variational.solve import VariationalResult

RESOLUTION = 0.15
MIN_INTERVALS = 16


class PlanarFlow:
    """The planar field and one RK8 step of it over many intervals at once."""

    def __init__(self, plane: Plane):
        self.n0 = plane.dead_force
        self.R = plane.rows
        self.r = len(plane.rows)

    def force(self, eta: np.ndarray) -> np.ndarray:
        """n = n0 - R^T eta at every row of eta (M, r): (M, 2) in plane coordinates."""
        return self.n0[None, :] - eta @ self.R  # (M, 2)

    def field(self, z: np.ndarray, K: np.ndarray, ubar: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """The planar field (theta', M', chi', eta') at the states z (M, n), and with ``jacobian`` its
        Jacobian (M, n, n), else None."""
        th, M = z[:, 0], z[:, 1]
        n = self.force(z[:, 4:4 + self.r])
        c, s = np.cos(th), np.sin(th)
        f = np.zeros_like(z)
        f[:, 0] = M / K + ubar
        f[:, 1] = s * n[:, 0] - c * n[:, 1]
        f[:, 2], f[:, 3] = c, s
        if not jacobian:
            return f, None
        J = np.zeros(z.shape + (z.shape[1],))
        J[:, 0, 1] = 1.0 / K
        J[:, 1, 0] = c * n[:, 0] + s * n[:, 1]
        J[:, 1, 4:4 + self.r] = -s[:, None] * self.R[:, 0] + c[:, None] * self.R[:, 1]
        J[:, 2, 0], J[:, 3, 0] = -s, c
        return f, J

    def step(self, z: np.ndarray, h: np.ndarray, Ka: np.ndarray, Kb: np.ndarray, ua: np.ndarray, ub: np.ndarray,
             jacobian: bool = True, energy: bool = False) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """One RK8 step of size h (per row) from z (M, n): z after it, d z_after / d z (M, n, n),
        and with ``energy`` the integral of M^2/(2K) over the step."""
        A, B, C = dop853_tableau()
        S, (M, n) = len(B), z.shape
        ks = np.zeros((S, M, n))
        dks = np.zeros((S, M, n, n)) if jacobian else None
        es = np.zeros((S, M)) if energy else None
        eye = np.eye(n)
        hz, hj = h[:, None], h[:, None, None]
        for i in range(S):
            zi = z + hz * np.tensordot(A[i, :i], ks[:i], 1) if i else z
            K = Ka + C[i] * (Kb - Ka)
            f, J = self.field(zi, K, ua + C[i] * (ub - ua), jacobian)
            ks[i] = f
            if energy:
                es[i] = zi[:, 1] ** 2 / (2 * K)
            if jacobian:
                dzi = eye + hj * np.tensordot(A[i, :i], dks[:i], 1) if i else eye
                dks[i] = J @ dzi
        zn = z + hz * np.tensordot(B, ks, 1)
        dz = eye + hj * np.tensordot(B, dks, 1) if jacobian else None
        e = h * (B @ es) if energy else None
        return zn, dz, e


def _grid(scene, plane: Plane, rate: float):
    """Interval ends in s and the material (K_a, sigma u^_a at both ends) of each interval."""
    from ..hamiltonian.solve import interval_parameters

    L = scene.rod.length
    pieces = np.r_[0.0, breakpoints(scene.rod), L]
    total = max(MIN_INTERVALS, int(np.ceil(rate * L / RESOLUTION)))
    nodes = [pieces[:1]]
    for a, b in zip(pieces[:-1], pieces[1:]):
        k = max(1, int(np.ceil(total * (b - a) / L)))
        nodes.append(a + (b - a) * np.arange(1, k + 1) / k)
    s = np.concatenate(nodes)
    mat = interval_parameters(scene, s / L, Scales(length=1.0, stiffness=1.0))  # h, K_a, K_b, u^_a, u^_b, loads
    a = plane.axis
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
    theta_v, _ = angles(eq.q / np.linalg.norm(eq.q, axis=1, keepdims=True), plane.q_ref, e)
    M_v = eq.moment_fixed @ e
    n_plane = np.array([eq.force @ t, eq.force @ b])
    eta0 = plane.rows @ (plane.dead_force - n_plane) if r else np.zeros(0)
    K_min = float(np.min(constitutive_of(scene.rod).at(eq.s)[0][:, plane.axis]))
    kappa = np.max(np.abs(np.gradient(theta_v, eq.s))) if len(eq.s) > 2 else 0.0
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
    moment_unit = max(float(np.max(np.abs(M_v))), K_min / L)
    units = np.r_[1.0, moment_unit, L, L, np.full(r, moment_unit / L)]

    def residual(Z, jacobian=True):
        zn, dz, _ = flow.step(Z[:-1], h, Ka, Kb, ua, ub, jacobian)
        rows = []
        start = [Z[0, 0] - plane.theta_start if plane.theta_start is not None else Z[0, 1] / moment_unit,
                 Z[0, 2] / L, Z[0, 3] / L]
        defects = (Z[1:] - zn) / units
        end = [Z[-1, 0] - plane.theta_end if plane.theta_end is not None else Z[-1, 1] / moment_unit]
        end += list((plane.rows @ Z[-1, 2:4] - plane.target) / L) if r else []
        F = np.r_[start, defects.ravel(), end]
        if not jacobian:
            return F, None
        n_all = Z.size
        Jm = np.zeros((len(F), n_all))
        Jm[0, 0 if plane.theta_start is not None else 1] = 1.0 if plane.theta_start is not None else 1 / moment_unit
        Jm[1, 2] = Jm[2, 3] = 1 / L
        M = len(h)
        for j in range(M):  # block rows of the defects (M small: lambda L / 0.15 intervals)
            rows_j = slice(3 + j * ns, 3 + (j + 1) * ns)
            Jm[rows_j, (j + 1) * ns:(j + 2) * ns] = np.diag(1 / units)
            Jm[rows_j, j * ns:(j + 1) * ns] = -dz[j] / units[:, None]
        last = (len(s) - 1) * ns
        row = 3 + M * ns
        if plane.theta_end is not None:
            Jm[row, last] = 1.0
        else:
            Jm[row, last + 1] = 1 / moment_unit
        for i in range(r):
            Jm[row + 1 + i, last + 2:last + 4] = plane.rows[i] / L
        return F, Jm

    history, converged, cond = [], False, float("nan")
    it = 0
    for it in range(max_iterations + 1):
        F, Jm = residual(Z)
        res = float(np.max(np.abs(F)))
        history.append(res)
        if not np.isfinite(res) or it == max_iterations:
            break
        try:
            dZ = np.linalg.solve(Jm, -F)
        except np.linalg.LinAlgError:
            break
        Z = Z + dZ.reshape(Z.shape)
        # converged once within tol and the step has reached rounding (or within 1e-3 tol: done)
        small = float(np.max(np.abs(dZ))) <= 1e-12 * max(1.0, float(np.max(np.abs(Z))))
        if res <= tol and (small or res <= 1e-3 * tol):
            converged = True
            cond = float(np.linalg.cond(Jm))
            break
    F, _ = residual(Z, jacobian=False)
    res = float(np.max(np.abs(F)))
    converged = converged and res <= tol
    equilibrium = _sampled(scene, plane, sup, flow, Z, s, h, Ka, Kb, ua, ub, eq.s) if np.all(np.isfinite(Z)) else None
    integration_error = np.inf
    if converged:
        _, Jm = residual(Z)
        integration_error = _integration_error(flow, Z, h, Ka, Kb, ua, ub, units, Jm)
    status = "converged" if converged else "max_iterations"
    message = ("converged" if converged else
               f"planar shooting did not converge in {it} Newton iterations (residual {res:.3g})")
    result = PlanarHamiltonianResult(
        scene_name=scene.name, status=status, converged=converged, message=message, equilibrium=equilibrium,
        residual=res, boundary_residual={"end": float(np.max(np.abs(F[-(1 + r):])))}, seconds=time.perf_counter() - t0,
        build_seconds=0.0, segments=len(h), intervals=len(h), iterations=it, tension_parameter=L * np.sqrt(
            np.linalg.norm(n_plane) / K_min), condition=cond, rtol=0.0, atol=0.0, tol=tol, history=history,
        integrator="rk8", steps=1)
    result.integration_error = integration_error
    return result


# Safety factor on the step-halving estimate of the integration error (the estimate itself is
# the coarse steps' error to a relative 1/256: order 8).
INTEGRATION_SAFETY = 3.0


def _integration_error(flow, Z, h, Ka, Kb, ua, ub, units, J) -> float:
    """The integration's own error in the converged states, relative to each state's unit,
    measured: the defects the converged shooting leaves against two half steps per interval
    (order 8: the one-step defects' error to 1/256) carried through the shooting's Newton
    matrix J, as the states would move to meet them; so the conditioning of the boundary value
    problem (large near a bifurcation) is in it, not only the growth along s. INTEGRATION_SAFETY
    times that, with the rounding of the states (1e-15 of their size) as the floor."""
    full, _, _ = flow.step(Z[:-1], h, Ka, Kb, ua, ub, jacobian=False)
    Km, um = 0.5 * (Ka + Kb), 0.5 * (ua + ub)
    half, _, _ = flow.step(Z[:-1], 0.5 * h, Ka, Km, ua, um, jacobian=False)
    two, _, _ = flow.step(half, 0.5 * h, Km, Kb, um, ub, jacobian=False)
    F = np.zeros(J.shape[0])
    F[3:3 + (two.size)] = ((full - two) / units).ravel()  # the defect rows: (Z_j+1 - step(Z_j)) / units
    try:
        dZ = np.linalg.solve(J, -F).reshape(Z.shape)
    except np.linalg.LinAlgError:
        return float("inf")
    rounding = 1e-15 * float(np.max(np.abs(Z) / units))
    return float(INTEGRATION_SAFETY * np.max(np.abs(dZ) / units) + rounding)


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


def _sampled(scene, plane, sup, flow, Z, s, h, Ka, Kb, ua, ub, samples) -> Equilibrium:
    """The solution at the samples (one partial RK8 step from the interval start before each)
    as a 3-D Equilibrium, with the elastic energy int M^2/(2K) ds."""
    j = np.clip(np.searchsorted(s, samples, side="right") - 1, 0, len(h) - 1)
    ds = samples - s[j]
    frac = ds / h[j]
    Kend = Ka[j] + frac * (Kb[j] - Ka[j])
    uend = ua[j] + frac * (ub[j] - ua[j])
    z, _, _ = flow.step(Z[j], ds, Ka[j], Kend, ua[j], uend, jacobian=False)
    _, _, e = flow.step(Z[:-1], h, Ka, Kb, ua, ub, jacobian=False, energy=True)
    t, b = plane.t, plane.b
    n_plane = flow.force(Z[:1, 4:])[0]
    n = n_plane[0] * t + n_plane[1] * b
    chord = Z[-1, 2] * t + Z[-1, 3] * b
    r0 = sup.start_from_chord(chord)
    r = r0 + np.outer(z[:, 2], t) + np.outer(z[:, 3], b)
    q = plane.frames(z[:, 0])
    m = np.zeros((len(samples), 3))
    m[:, plane.axis] = plane.sign * z[:, 1]
    K_nodes, uhat_nodes = constitutive_of(scene.rod).at(samples)
    u = uhat_nodes + m / K_nodes
    nu = system.conjugate_from_moments(q, m, r, n)
    energy = float(np.sum(e))
    potential = -float(np.dot(sup.end_force, r[-1]) + np.dot(sup.start_force, r[0]))
    return Equilibrium(method="hamiltonian", s=np.asarray(samples, float).copy(), r=r, q=q, u=u, m=m, force=n,
                       energy=energy, nu=nu, extras={"total_energy": energy + potential})
