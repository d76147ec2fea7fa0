"""The Hamiltonian cross-check of a converged variational solve: result.json's
``hamiltonian`` and ``comparison`` sections.

A failed shooting is reported as failed (verdict "cross-check failed"), never as a check
that passed; the variational answer, which converged, stands on its own.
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
    from ..variational.solve import VariationalResult

log = logging.getLogger("rodopt.checks")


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
    dh = integrals.drifts(hamiltonian, rod, loads) if hamiltonian is not None else {k: None for k in dv}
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
    hb = balance.largest(balance.balance(h, rod, loads))
    out["balance_residual"]["hamiltonian"] = hb["body"]
    out["fixed_frame_balance_residual"]["hamiltonian"] = hb["fixed"]
    out["constraints"]["hamiltonian"] = constraints.residuals(h, rod)
    d = comparison.differences(v, h)
    out.update(
        max_position_difference=float(np.max(d["position"])),
        max_rotation_difference=float(np.max(d["rotation"])),
        max_moment_difference=float(np.max(d["moment"])),
        force_difference=float(np.linalg.norm(v.force - h.force)),
        start_moment_difference=float(np.linalg.norm(v.start_moment - h.start_moment)),
        end_moment_difference=float(np.linalg.norm(v.end_moment - h.end_moment)),
        energy_difference=float(abs(v.energy - h.energy)),
    )
    return out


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
        ham = solve_hamiltonian(scene, v)
    except RuntimeError as e:  # CasADi could not even set the problem up
        msg = f"shooting failed: {str(e).splitlines()[0]}"
        log.warning(msg)
        return {"status": "error", "converged": False, "message": msg}, {
            "agreement": {"verdict": comparison.FAILED, "reason": msg}}
    if ham.converged:
        log.info("Hamiltonian shooting: converged in %d Newton iterations (%d segments), residual %.2e, %.3f s",
                 ham.iterations, ham.segments, ham.residual, ham.seconds)
    else:
        log.warning("Hamiltonian shooting did not converge: %s", ham.message)
    section = compare_solutions(scene, v, ham.equilibrium if ham.converged else None)
    if ham.converged:
        limits = comparison.thresholds(scene, ham.equilibrium, settings.agreement_factor)
        section["agreement"] = comparison.verdict(section, limits)
    else:
        section["agreement"] = {"verdict": comparison.FAILED, "reason": f"the shooting did not converge ({ham.status}): {ham.message}"}
    return ham, section
