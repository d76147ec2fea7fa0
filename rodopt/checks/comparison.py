"""Two solutions of one scene side by side: their differences along s and a verdict.

The variational solution carries a discretisation error C (lambda h)^2 (THEORY.md: every
quantity of 7.137 is a midpoint rule); the Hamiltonian one is exact up to the integrator's
tolerance. The verdict "agree" asks that every difference stay below
``factor (lambda h)^2`` times its natural size (L for positions, 1 for frame angles, 1/2 for
the literal quaternions, F0 = max(|n|, K0/L^2) for the force, M0 = max(max|m|, K0/L) for the
moments, max(|E|, K0/L) for the energy), with lambda h the largest product of an element's
size and the rod's local wavenumber there (``local_wavenumbers``).

That estimate is an expansion in lambda h; it says nothing where it exceeds ESTIMATE_CAP of
every measure's size, nor where a mesh aliases (``rodopt.variational.resolution``: a turn of more than pi/2 per element,
a phase slip). There the estimate is capped: the verdict is ``under-resolved``, never
``agree``, whatever the differences are (case 1 of issue 10: 3 literal turns on 5 elements,
each element turning 216 deg, m3 -2.94 against 18.85, used to "agree" because 5 (lambda h)^2
had grown to 71).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Scene
from ..scene.scales import min_bending_stiffness, scales_of
from ..variational.resolution import MAX_ROTATION, Resolution, resolution
from ..variational.resolution import wavenumber as resolution_wavenumber

AGREE, DISAGREE, UNDER_RESOLVED, FAILED, NOT_RUN = "agree", "disagree", "under-resolved", "cross-check failed", "not run"
CONFIRMED = (AGREE,)
UNCONFIRMED = (DISAGREE, UNDER_RESOLVED)

# The largest relative estimate factor (lambda h)^2 that still bounds anything: beyond it (lambda h
# > 0.32 at the default factor 5) the verdict is under-resolved. The measured constants
# |difference| / ((lambda h)^2 scale) are at most 0.72 over the configs and hard cases (frames of
# a rod with intrinsic turns), 0.27 for every other measure.
ESTIMATE_CAP = 0.5
# Keys of the section holding each compared difference, and the measure's natural scale.
MEASURES = {
    "position": "max_position_difference",
    "rotation": "max_rotation_difference",
    "quaternion": "max_quaternion_difference",
    "force": "force_difference",
    "start_moment": "start_moment_difference",
    "end_moment": "end_moment_difference",
    "energy": "energy_difference",
}


def _unit(q: np.ndarray) -> np.ndarray:
    return q / quat.norms(q, keepdims=True)


def _on_common_s(a: Equilibrium, b: Equilibrium):
    """b's r, q (literal signs kept), m, u at a's s."""
    if len(a.s) == len(b.s) and float(np.abs(a.s - b.s).max()) <= 1e-12 * max(1.0, a.s[-1]):
        return b.r, b.q, b.m, b.u
    at = a.s
    lerp = lambda v: np.stack([np.interp(at, b.s, v[:, i]) for i in range(v.shape[1])], -1)  # noqa: E731
    q = lerp(b.q)  # literal: a continuous trajectory needs no sign fixing, and a slip must show
    return lerp(b.r), _unit(q), lerp(b.m), lerp(b.u)


def differences(a: Equilibrium, b: Equilibrium) -> dict[str, np.ndarray]:
    """Pointwise differences along a's s (b interpolated there if it is sampled elsewhere):
    positions, frame angles (the same for q and -q), literal quaternions |q_a - q_b| (a lost
    2 pi gives 2), body moments, strains."""
    r, q, m, u = _on_common_s(a, b)
    return {
        "s": a.s,
        "position": quat.norms(a.r - r),
        "rotation": quat.frame_angle(a.q, q),
        "quaternion": quat.norms(_unit(a.q) - _unit(q)),
        "moment": quat.norms(a.m - m),
        "strain": quat.norms(a.u - u),
    }


def summary_differences(a: Equilibrium, b: Equilibrium) -> dict[str, float]:
    """The numbers the verdict compares (result.json's comparison section)."""
    d = differences(a, b)
    return {
        "max_position_difference": float(d["position"].max()),
        "max_rotation_difference": float(d["rotation"].max()),
        "max_quaternion_difference": float(d["quaternion"].max()),
        "end_quaternion_difference": float(d["quaternion"][-1]),
        "max_moment_difference": float(d["moment"].max()),
        "force_difference": float(np.linalg.norm(a.force - b.force)),
        "start_moment_difference": float(np.linalg.norm(a.start_moment - b.start_moment)),
        "end_moment_difference": float(np.linalg.norm(a.end_moment - b.end_moment)),
        "energy_difference": float(abs(a.energy - b.energy)),
    }


# -- the error estimate ----------------------------------------------------------------


def wavenumber(scene: Scene, eq: Equilibrium) -> float:
    """The rod's global wavenumber max(sqrt(|n|/K_min), max|u|, 1/L) (rodopt.variational.resolution),
    with the largest |n(s)| (n varies under loads along the rod)."""
    largest = eq.n_along[int(np.argmax(quat.norms(eq.n_along)))]
    return resolution_wavenumber(largest, eq.u, min_bending_stiffness(scene.rod), scene.rod.length)


def local_wavenumbers(scene: Scene, *solutions: Equilibrium) -> np.ndarray:
    """Per element of the first solution's mesh: the rate at which the solutions vary there,
    lambda_k = max(|u|, sqrt(|n|/K_min) c_k, 1/L) over the element's two nodes and every
    solution (all sampled at the first one's s).

    |u| is how fast the frame turns. sqrt(|n|/K) is the rate of the waves and boundary layers a
    force sets in bending; c_k = |u_perp,k| / max|u_perp| (bending strains u1, u2) weighs it
    by how much the rod bends there: a tension boundary layer at one end makes the elements
    there count, not the straight rest of the rod (a graded mesh is resolved where it is
    fine); a compressed buckled rod bends throughout, so it counts everywhere."""
    first = solutions[0]
    L = scene.rod.length
    Kmin = min_bending_stiffness(scene.rod)
    nodes = []
    for eq in solutions:
        if len(eq.s) != len(first.s):
            continue
        u = np.asarray(eq.u, float)
        bend = quat.norms(u[:, :2])
        top = float(bend.max()) if bend.size else 0.0
        weight = bend / top if top > 0 else np.zeros_like(bend)
        tension = np.sqrt(quat.norms(eq.n_along) / Kmin)  # n(s) varies under loads along the rod
        nodes.append(np.maximum(quat.norms(u), tension * weight))
    lam = np.max(nodes, axis=0)
    return np.maximum(np.maximum(lam[:-1], lam[1:]), 1.0 / L)


@dataclass(frozen=True)
class Estimate:
    """The discretisation error the variational solution is expected to carry."""

    factor: float  # hamiltonian.agreement_factor
    lambda_h: float  # max_k lambda_k h_k
    wavenumber: float  # max_k lambda_k
    element: float  # h at the element where lambda_k h_k is largest
    resolution: Resolution  # the literal rotation per element of the variational frames
    scales: dict  # natural size of each measure
    balance_floor: float = 0.0  # what rounding and the solver's tolerance leave in the discrete balance

    @property
    def relative(self) -> float:
        """factor (lambda h)^2: the expected relative error of every measure."""
        return self.factor * self.lambda_h**2

    @property
    def capped(self) -> bool:
        """True where no estimate can be given: the mesh aliases or lambda h is not small."""
        return not self.resolution.resolved or self.relative > ESTIMATE_CAP

    @property
    def elements_needed(self) -> int:
        """Elements (doubling) that bring lambda h below the cap and resolve every turn."""
        N = self.resolution.elements
        need = self.resolution.elements_needed
        limit = math.sqrt(ESTIMATE_CAP / self.factor)
        if self.lambda_h > limit:
            need = max(need, N * 2 ** math.ceil(math.log2(self.lambda_h / limit)))
        return need

    def problem(self) -> str | None:
        """Why the estimate is capped, with what to do; None where it is not."""
        if not self.capped:
            return None
        res = self.resolution
        k = res.worst_element
        parts = []
        if res.phase_slip:
            parts.append(f"phase slip at element {k} (q_{k}.q_{k + 1} = {res.min_neighbour_dot:.3f}: the frame turns "
                         f"{math.degrees(res.max_rotation):.0f} deg in one element, a turn absorbed for free)")
        elif res.max_rotation > MAX_ROTATION:
            parts.append(f"the frame turns {math.degrees(res.max_rotation):.0f} deg in element {k} (at most "
                         f"{math.degrees(MAX_ROTATION):.0f} deg resolved: the discrete strain aliases)")
        if self.relative > ESTIMATE_CAP:
            parts.append(f"lambda h = {self.lambda_h:.3g} (wavenumber {self.wavenumber:.4g} on elements of "
                         f"{self.element:.3g}): the discretisation error estimate {self.factor:g} (lambda h)^2 = "
                         f"{self.relative:.2g} of each measure's size exceeds {ESTIMATE_CAP:g} and bounds nothing")
        return "; ".join(parts) + f": refine to discretisation.elements >= {self.elements_needed}"

    def thresholds(self) -> dict:
        """The agreement thresholds of the cross-check: the relative estimate times each measure's
        scale (the balance at least its floor), and the basis stated in words."""
        eps = self.relative
        out = {k: eps * v for k, v in self.scales.items()}
        out["balance"] = max(out["balance"], self.balance_floor)
        out["basis"] = (f"{self.factor:g} (lambda h)^2 = {eps:.3g} times each measure's scale, lambda h = "
                        f"{self.lambda_h:.4g} (wavenumber {self.wavenumber:.6g} on elements of {self.element:.4g})")
        return out

    def to_dict(self) -> dict:
        """result.json's comparison estimate: relative error, lambda h, wavenumber, element length,
        factor, the cap and whether it applies, the scales and the resolution."""
        return {"relative": self.relative, "lambda_h": self.lambda_h, "wavenumber": self.wavenumber,
                "element": self.element, "factor": self.factor, "cap": ESTIMATE_CAP, "capped": self.capped,
                "scales": self.scales, "resolution": self.resolution.to_dict()}


def scales(scene: Scene, *solutions: Equilibrium) -> dict:
    """Natural size of each compared measure (and of the balance residuals, a force per length
    for m' and n')."""
    sc = scales_of(scene.rod)
    L = scene.rod.length
    F0 = max([sc.force] + [float(quat.norms(e.n_along).max()) for e in solutions])
    M0 = max([sc.moment] + [float(quat.norms(e.m).max()) for e in solutions])
    E0 = max([sc.moment] + [abs(float(e.energy)) for e in solutions if np.isfinite(e.energy)])
    lam = max(wavenumber(scene, e) for e in solutions)
    return {"position": L, "rotation": 1.0, "quaternion": 0.5, "force": F0, "start_moment": M0, "end_moment": M0,
            "energy": E0, "balance": max(F0, lam * M0)}


def estimate(scene: Scene, variational: Equilibrium, *others: Equilibrium, factor: float | None = None,
             guard: Resolution | None = None) -> Estimate:
    """The expected discretisation error of ``variational`` (others: solutions of the same
    scene sampled at its s, whose strains count in the wavenumber); ``guard``: the resolution
    of ``variational``'s frames where the caller has it (the variational result's guard), whose
    neighbour rotations are then not measured again."""
    factor = scene.hamiltonian.agreement_factor if factor is None else float(factor)
    h = np.diff(variational.s)
    lam = local_wavenumbers(scene, variational, *others)
    k = int(np.argmax(lam * h))
    if guard is not None and guard.elements == len(h):
        res = replace(guard, lambda_h=float(lam.max()) * float(h.max()))  # as resolution() forms it
    else:
        res = resolution(variational.q, variational.s, float(lam.max()))
    return Estimate(factor=factor, lambda_h=float(lam[k] * h[k]), wavenumber=float(lam.max()), element=float(h[k]),
                    resolution=res, scales=scales(scene, variational, *others),
                    balance_floor=balance_floor(scene, float(h.min())))


def balance_floor(scene: Scene, h_min: float) -> float:
    """The discrete balance residual a converged solve cannot go below: Ipopt stops where the
    energy's gradient is tol (per node: h times the residual, so tol L/h in K0/L^2), and the
    strains (2/h) q.B q carry eps/h, their moments' differences eps K0/h^2; ten times both."""
    from ..variational.solve import default_tol

    L = scene.rod.length
    N = L / h_min
    tol = scene.solver.tol if scene.solver.tol is not None else default_tol(scene.discretisation.elements)
    return 10.0 * (tol * N + np.finfo(float).eps * N**2) * scales_of(scene.rod).force


def verdict(values: dict, est: Estimate, *, hamiltonian_checks: dict | None = None) -> dict:
    """The agreement section: ``under-resolved`` where the estimate is capped, else ``agree``
    when every difference and both balance residuals are within their thresholds and the
    Hamiltonian trajectory keeps its integrals and balance (``hamiltonian_checks``: name ->
    (value, limit)), ``disagree`` otherwise; ``exceeded`` names what failed."""
    limits = est.thresholds()
    exceeded = [k for k, name in MEASURES.items() if name in values and not values[name] <= limits[k]]
    balance = values.get("balance_residual", {}).get("variational")
    if balance is not None and not balance <= limits["balance"]:
        exceeded.append("variational balance")
    for name, (value, limit) in (hamiltonian_checks or {}).items():
        if not value <= limit:
            exceeded.append(name)
    out = {"exceeded": exceeded, "thresholds": limits, "estimate": est.to_dict()}
    if hamiltonian_checks:
        out["hamiltonian_checks"] = {k: {"value": v, "limit": lim} for k, (v, lim) in hamiltonian_checks.items()}
    problem = est.problem()
    if problem is not None:
        out.update(verdict=UNDER_RESOLVED, reason=f"under-resolved: {problem}")
    elif exceeded:
        out.update(verdict=DISAGREE, reason=(
            f"the two solutions differ by more than the expected discretisation error in {', '.join(exceeded)}: "
            "refine the mesh (discretisation.elements); if the difference stays, they are different equilibria"))
    else:
        out.update(verdict=AGREE, reason="every difference is within the expected discretisation error")
    return out


__all__ = ["AGREE", "DISAGREE", "UNDER_RESOLVED", "FAILED", "NOT_RUN", "Estimate", "estimate", "verdict", "differences",
           "summary_differences", "wavenumber", "local_wavenumbers", "scales", "MAX_ROTATION"]
