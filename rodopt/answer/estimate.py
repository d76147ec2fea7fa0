"""Error estimates of the three kinds of answer, each in the scene's units.

- ``hamiltonian``: the shooting solves (7.159) exactly up to its integrator and Newton. Its
  estimate is the largest of: the integrator's floor (1e3 max(rtol, atol) for CVODES, 1e-9
  for rk8, what the closed-form tests show it meets; the planar shooting's measured by step
  halving, rodopt.planar.shooting), 10 x the Newton residual, 10 x the end
  conditions' residual and 10 x the drift of the integrals along the trajectory, all relative
  to each measure's size, and 3 x the change of the measure the next Newton step would make
  (``HamiltonianResult.newton_change``). Capped by the cross-check: the true error is at most
  the variational difference plus the variational error the verdict allowed.
- ``richardson``: (4 A_h/2 - A_h)/3 from N/2 and N elements (order 4); its error from a third
  mesh (N/4, or 3N/4 where N/4 is under-resolved): its distance to the order-6
  extrapolation of all three, the h^4 term it leaves.
- ``variational``: the solution on N elements; its h^2 error is its distance to the
  Richardson value of N/2 and N, (A_N/2 - A_N)/3.
A safety factor of 3 covers meshes not quite in the asymptotic range; the observed order
(from N/4, N/2, N) must lie within ORDER_RANGE or no estimate is claimed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..checks import comparison
from ..variational.elements import ORDER
from .values import MEASURES, aligned, difference

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium
    from ..hamiltonian.solve import HamiltonianResult
    from ..scene.schema import Scene

SAFETY = 3.0
NEWTON_SAFETY = 3.0
RK8_FLOOR = 1e-9
CVODES_FLOOR_FACTOR = 1e3
# An observed convergence order outside this range means the meshes are not in the asymptotic
# range of the h^2 expansion (declared order 2): the difference estimates are not trusted.
ORDER_RANGE = (1.3, 2.7)
# Relative to a measure's scale: differences below this are rounding and the solver's
# tolerance, not discretisation (no order is read off them).
NOISE = 1e-9

# the scale of each answer measure (the keys of comparison.scales)
SCALE_OF = {"force": "force", "start_moment": "start_moment", "end_moment": "end_moment",
            "end_position": "position", "end_quaternion": "rotation", "energy": "energy"}


def scales_for(scene: Scene, *solutions: Equilibrium) -> dict[str, float]:
    """Natural size of each answer measure (comparison.scales)."""
    sc = comparison.scales(scene, *solutions)
    return {m: sc[SCALE_OF[m]] for m in MEASURES}


def solver_floor(scene: Scene, elements: int) -> float:
    """Relative error a converged Ipopt solve may leave: 10 x its tol (default max(1e-10, 1e-14 N)).
    Measured: solves at tol 1e-10 and 1e-14 differ by at most 1e-12 of each measure's size
    (cantilever, clamped elastica, strong tension, helix on 100 elements)."""
    from ..variational.solve import default_tol

    tol = scene.solver.tol if scene.solver.tol is not None else default_tol(elements)
    return 10.0 * tol


def hamiltonian(scene: Scene, ham: HamiltonianResult, section: dict, variational: Equilibrium) -> tuple[dict, str]:
    """Error estimates of a converged shooting, and how they were made."""
    # the cross-check's own estimate of the variational solution (rodopt.checks.crosscheck.assess:
    # comparison.estimate of the same two solutions), not computed again
    agreement = section["agreement"]
    thresholds = agreement["thresholds"]
    sc = {m: agreement["estimate"]["scales"][SCALE_OF[m]] for m in MEASURES}
    floor = RK8_FLOOR if ham.integrator == "rk8" else CVODES_FLOOR_FACTOR * max(ham.rtol, ham.atol)
    measured = getattr(ham, "integration_error", None)  # the planar shooting measures its own (step halving)
    if measured is not None and np.isfinite(measured):
        floor = measured
    checks = agreement.get("hamiltonian_checks") or {}
    drift = max([c["value"] for name, c in checks.items() if "integral" in name or "fixed-frame" in name] + [0.0])
    # the integration's own error (its floor, the integrals' drift along the whole trajectory)
    # and the end conditions' residual hold everywhere; what the converged unknowns still miss is
    # the change of each answer the next Newton step would make (3 x, measure by measure: a
    # pattern that may slide moves its unknowns far more than the answers)
    common = {"integrator floor": floor, "10 x Newton residual": 10 * ham.residual,
              "10 x end-condition residual": 10 * max(list(ham.boundary_residual.values()) + [0.0]),
              "10 x integral drift": 10 * drift}
    relative = max(common.values())
    change = getattr(ham, "newton_change", {}) or {}
    step = ham.newton_step if np.isfinite(ham.newton_step) else 10 * ham.residual
    diff = _differences_of(variational, ham.equilibrium, scene)
    out = {}
    for m in MEASURES:
        newton = NEWTON_SAFETY * change[m] if m in change else step * sc[m]
        own = max(relative * sc[m], newton)
        cap = diff[m] + thresholds[SCALE_OF[m]]
        out[m] = float(min(own, cap))
    top = max(common, key=common.get)
    basis = (f"the shooting's own error: relative {relative:.1e} of each measure's scale (largest: {top}), or "
             f"{NEWTON_SAFETY:g} x the change of the measure the next Newton step would make where larger; capped by "
             "the variational difference plus its allowed discretisation error")
    return out, basis


def _differences_of(a, b, scene) -> dict[str, float]:
    (va, vb), _, _ = aligned(scene, [a, b])
    return {m: difference(m, va[m], vb[m]) for m in MEASURES}


def extrapolated(values: list[dict], hs: list[float]) -> dict:
    """A(h -> 0) from the values on meshes h (``study.extrapolate``: eliminating h^2, h^4, ...
    with as many meshes as given, in any ratio)."""
    # imported here: the study package (its runner, Dask, the compiled problems) is no part of
    # an answer that needs no meshes, and importing it costs a first solve several ms
    from ..study.extrapolate import extrapolate

    out = {}
    for m in MEASURES:
        x = extrapolate(hs, [np.atleast_1d(v[m]) for v in values], base_order=ORDER)
        if m == "energy":
            out[m] = float(x[0])
        elif m == "end_quaternion":
            out[m] = x / np.linalg.norm(x)
        else:
            out[m] = x
    return out


def observed_order(d_coarse: float, d_fine: float, hs: list[float]) -> float:
    """p with |A_h1 - A_h2| / |A_h2 - A_h3| = (h1^p - h2^p) / (h2^p - h3^p)."""
    from scipy.optimize import brentq

    h1, h2, h3 = hs
    ratio = d_coarse / d_fine
    f = lambda p: (h1**p - h2**p) / (h2**p - h3**p) - ratio  # noqa: E731
    lo, hi = 0.05, 12.0
    if f(lo) > 0 or f(hi) < 0:
        return lo if f(lo) > 0 else hi
    return float(brentq(f, lo, hi, xtol=1e-6))


def mesh_estimates(values: list[dict], hs: list[float], sc: dict[str, float], floor: float) -> dict:
    """From the values on meshes h (coarse to fine, two or three of them): the h^2 estimate of
    the finest (its distance to the order-4 extrapolation of the two finest) and, with three,
    that extrapolation (the Richardson value), its estimate (its distance to the order-6
    extrapolation of all three) and the observed orders."""
    out: dict = {"variational": {}, "orders": {}}
    fine = values[-1]
    r2 = extrapolated(values[-2:], hs[-2:])
    for m in MEASURES:
        out["variational"][m] = SAFETY * difference(m, fine[m], r2[m]) + floor * sc[m]
    if len(values) >= 3:
        r3 = extrapolated(values[-3:], hs[-3:])
        out["richardson_value"] = r2
        out["richardson"] = {m: SAFETY * difference(m, r2[m], r3[m]) + floor * sc[m] for m in MEASURES}
        a, b, c = values[-3:]
        for m in MEASURES:
            d1, d2 = difference(m, a[m], b[m]), difference(m, b[m], c[m])
            noise = max(NOISE, floor) * sc[m]
            out["orders"][m] = observed_order(d1, d2, hs[-3:]) if d1 > noise and d2 > noise else None
    return out


def orders_consistent(orders: dict) -> tuple[bool, list[str]]:
    """Whether every measure whose differences stand clear of the noise converges at about the
    declared order, and the ones that do not."""
    off = [m for m, p in orders.items() if p is not None and not ORDER_RANGE[0] <= p <= ORDER_RANGE[1]]
    return not off, off
