"""The Hamiltonian cross-check of a converged variational solve: result.json's
``hamiltonian`` and ``comparison`` sections.

``assess(scene, variational, hamiltonian)`` is the checker itself, a function of two sampled
solutions: their differences (positions, frames both sign-blind and literal, force, both end
moments, energy), both balance residuals and the Hamiltonian trajectory's integrals, against
the error estimate of ``comparison``. A failed shooting is reported as failed (verdict
"cross-check failed"), never as a check that passed.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from ..scene.loads import load_model
from ..scene.schema import Scene
from . import balance, comparison, constraints, integrals

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium
    from ..variational.resolution import Resolution
    from ..variational.solve import VariationalResult

log = logging.getLogger("rodopt.checks")

# Relative drift of an integral (7.160-7.162) along the Hamiltonian trajectory, and relative
# residual of its integrated fixed-frame balance, beyond which the trajectory is not the
# solution of (7.159) it claims to be. CVODES at its default tolerances (1e-14) keeps them to
# 1e-11 on every scene of the test suite; rk8 at its default steps to 1e-10.
TRAJECTORY_TOLERANCE = 1e-8


def compare_solutions(scene: Scene, variational: Equilibrium, hamiltonian: Equilibrium | None) -> dict:
    """The comparison section for two equilibria of one scene (the second may be None)."""
    rod = scene.rod
    loads = load_model(scene)
    v = variational
    vb = balance.largest(balance.balance(v, rod, loads))
    out = {
        "balance_residual": {"variational": vb["body"], "hamiltonian": None},
        "fixed_frame_balance_residual": {"variational": vb["fixed"], "hamiltonian": None},
        "constraints": {"variational": constraints.residuals(v, rod), "hamiltonian": None},
    }
    dv = integrals.drifts(v, rod, loads)
    # the trajectory's integrals once: its drifts and its fixed-frame balance both read them
    kept = integrals.along(hamiltonian, rod, loads) if hamiltonian is not None else None
    dh = integrals.drifts(hamiltonian, rod, loads, values=kept) if hamiltonian is not None else {k: None for k in dv}
    by_solution = {
        name: None if dv[name] is None else {"variational": dv[name], "hamiltonian": dh[name]} for name in integrals.NAMES
    }
    # one number per integral: its largest drift over both solutions (null where it does not apply)
    out["integrals_drift"] = {
        name: None if d is None else max(x for x in d.values() if x is not None) for name, d in by_solution.items()
    }
    out["integrals_drift_by_solution"] = by_solution
    if loads.active:
        out["integrals_under_loads"] = integrals.UNDER_LOADS
    if hamiltonian is None:
        return out
    h = hamiltonian
    hb = balance.largest(balance.balance(h, rod, loads, kept=kept))
    out["balance_residual"]["hamiltonian"] = hb["body"]
    out["fixed_frame_balance_residual"]["hamiltonian"] = hb["fixed"]
    out["constraints"]["hamiltonian"] = constraints.residuals(h, rod)
    out.update(comparison.summary_differences(v, h))
    return out


def integral_scales(scene: Scene, sc: dict) -> dict[str, float]:
    """Natural size of each integral (7.160-7.162), from the measures' scales (H: n.d3 and
    m.K^-1 m / 2, the second at most M0^2/K0 with K0 = min K)."""
    from ..scene.scales import scales_of

    L, F0, M0 = scene.rod.length, sc["force"], sc["start_moment"]
    K0 = scales_of(scene.rod).stiffness
    return {"n": F0, "moment": M0 + L * F0, "q_norm": 1.0, "gauge": 2 * (M0 + L * F0), "m3": M0,
            "H": F0 + M0**2 / K0}


def trajectory_checks(scene: Scene, section: dict, est: comparison.Estimate) -> dict[str, tuple[float, float]]:
    """What the Hamiltonian trajectory must satisfy to count as a solution of (7.159), each
    (value, limit): its integrals kept, its fixed-frame balance (exact between samples), and
    its body-frame balance (centred differences: O(h^2), the variational threshold)."""
    out = {}
    sc = integral_scales(scene, est.scales)
    # under loads along the rod the moment and gauge balances integrate r x f and r.f over the
    # samples (Simpson, O(h^4)): a quadrature error, bounded by the discretisation estimate
    quadrature = max(TRAJECTORY_TOLERANCE, est.relative) if load_model(scene).active else TRAJECTORY_TOLERANCE
    for name, d in (section.get("integrals_drift_by_solution") or {}).items():
        if d is not None and d.get("hamiltonian") is not None:
            limit = quadrature if name in ("moment", "gauge") else TRAJECTORY_TOLERANCE
            out[f"hamiltonian {name} integral"] = (d["hamiltonian"] / sc[name], limit)
    h = float(np.diff(section["_s"]).max()) if "_s" in section else scene.rod.length
    fixed = section["fixed_frame_balance_residual"]["hamiltonian"]
    if fixed is not None:
        out["hamiltonian fixed-frame balance"] = (fixed * h / sc["moment"], quadrature)
    body = section["balance_residual"]["hamiltonian"]
    if body is not None:
        out["hamiltonian body balance"] = (body, est.relative * est.scales["balance"])
    return out


def assess(scene: Scene, variational: Equilibrium, hamiltonian: Equilibrium, *, guard: Resolution | None = None) -> dict:
    """The comparison section with its verdict, for two solutions of one scene sampled at
    the same s (``hamiltonian`` a converged trajectory of 7.159); ``guard``: the variational
    result's resolution guard, where the caller has it."""
    section = compare_solutions(scene, variational, hamiltonian)
    est = comparison.estimate(scene, variational, hamiltonian, guard=guard)
    section["_s"] = variational.s
    checks = trajectory_checks(scene, section, est)
    del section["_s"]
    values = dict(section)
    values["balance_residual"] = {"variational": max(section["balance_residual"]["variational"],
                                                     section["fixed_frame_balance_residual"]["variational"])}
    section["agreement"] = comparison.verdict(values, est, hamiltonian_checks=checks)
    return section


def cross_check(scene: Scene, variational_result: VariationalResult) -> tuple[object, dict]:
    """(hamiltonian section: a HamiltonianResult or a dict saying why none, comparison section)."""
    from ..hamiltonian import solve_hamiltonian

    settings = scene.hamiltonian
    if not settings.enabled:
        return {"status": "disabled", "message": "hamiltonian.enabled is false"}, {
            "agreement": {"verdict": comparison.NOT_RUN, "reason": "the Hamiltonian cross-check is disabled"}}
    v = variational_result.equilibrium
    if not variational_result.converged:
        reason = "the variational solve did not converge: nothing to cross-check"
        return {"status": "not run", "message": reason}, {"agreement": {"verdict": comparison.NOT_RUN, "reason": reason}}
    try:
        from ..planar import shooting as planar_shooting

        if planar_shooting.applies(scene, variational_result):
            ham = planar_shooting.solve_planar_hamiltonian(scene, variational_result)
        else:
            ham = solve_hamiltonian(scene, v)
    except RuntimeError as e:  # CasADi could not even set the problem up
        msg = f"shooting failed: {str(e).splitlines()[0]}"
        log.warning(msg)
        return {"status": "error", "converged": False, "message": msg}, {
            "agreement": {"verdict": comparison.FAILED, "reason": msg}}
    if ham.converged:
        log.info("Hamiltonian shooting: converged in %d Newton iterations (%d segments), residual %.2e, %.3f s",
                 ham.iterations, ham.segments, ham.residual, ham.seconds)
        return ham, assess(scene, v, ham.equilibrium, guard=getattr(variational_result, "resolution", None))
    log.warning("Hamiltonian shooting did not converge: %s", ham.message)
    section = compare_solutions(scene, v, None)
    section["agreement"] = {"verdict": comparison.FAILED,
                            "reason": f"the shooting did not converge ({ham.status}): {ham.message}"}
    return ham, section
