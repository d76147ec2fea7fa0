"""One answer with error bars (result.json's ``answer``, ``Result.answer``).

Which solution to give, and how far to trust it:
  1. the cross-check agrees: the Hamiltonian solution, exact up to its integrator and Newton
     (``estimate.hamiltonian``), capped by the variational difference plus the variational
     error the verdict allowed;
  2. the shooting failed or did not run: Richardson extrapolation of N/2 and N elements, its
     error from a third mesh N/4, confirmed only where all three converge at the declared
     order 2 (``estimate.mesh_estimates``); with fewer usable meshes the variational solution
     with its h^2 estimate from N/2, unconfirmed;
  3. the cross-check disagrees: the variational solution with the meshes' estimate, never
     confirmed; under-resolved: the variational solution with no error bar at all.
With ``discretisation.accuracy`` (relative to L, K0/L^2, K0/L, K0 = min K: rodopt.scene.scales), ``settle`` then
refines to the cheapest route that meets it (``route``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..checks import comparison
from ..scene.schema import Scene
from ..variational.refine import refusal
from . import estimate
from .values import MEASURES, aligned, from_basis, values_of

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..result import Result

log = logging.getLogger("rodopt.answer")

MIN_COARSE_ELEMENTS = 4
MAX_REFINEMENTS = 3


@dataclass
class Answer:
    """The answer rodopt stands behind, in the scene's units."""

    source: str  # "hamiltonian", "richardson" or "variational"
    values: dict  # MEASURES
    error_estimate: dict | None  # per measure, absolute; None where no estimate can be claimed
    basis: str  # how the estimate was made
    confirmed: bool  # an independent check (the cross-check, or three meshes at order 2) backs it
    reason: str  # one line: why (un)confirmed, and what to do where it is not
    elements: tuple[int, ...]  # the meshes it rests on
    route: dict = field(default_factory=dict)
    accuracy: float | None = None
    targets: dict | None = None
    meets_accuracy: bool | None = None
    orders: dict | None = None
    seconds: float = 0.0  # extra solves made for it
    notes: list[str] = field(default_factory=list)
    variational_error: dict | None = None  # the finest mesh's own h^2 estimate, where a route used it

    @property
    def force(self) -> np.ndarray:
        """The force n(0) in the fixed frame, (3,)."""
        return self.values["force"]

    @property
    def start_moment(self) -> np.ndarray:
        """m(0) in the fixed frame, (3,)."""
        return self.values["start_moment"]

    @property
    def end_moment(self) -> np.ndarray:
        """m(L) in the fixed frame, (3,)."""
        return self.values["end_moment"]

    @property
    def end_position(self) -> np.ndarray:
        """r(L), (3,)."""
        return self.values["end_position"]

    @property
    def end_quaternion(self) -> np.ndarray:
        """q(L), the end frame's unit quaternion (sign as solved), (4,)."""
        return self.values["end_quaternion"]

    @property
    def energy(self) -> float:
        """The elastic energy int W ds."""
        return self.values["energy"]

    def to_dict(self) -> dict:
        """result.json's answer: the source, every measure, the error estimates and how they were made,
        whether confirmed and why, the meshes, the route, the accuracy asked for and met, observed
        orders, seconds and notes."""
        out = {"source": self.source, **{m: self.values[m] for m in MEASURES},
               "error_estimate": self.error_estimate, "error_basis": self.basis, "confirmed": self.confirmed,
               "reason": self.reason, "elements": list(self.elements), "route": self.route, "seconds": self.seconds}
        if self.accuracy is not None:
            out.update(accuracy=self.accuracy, targets=self.targets, meets_accuracy=self.meets_accuracy)
        if self.orders:
            out["observed_orders"] = self.orders
        if self.notes:
            out["notes"] = self.notes
        return out

    def describe(self) -> str:
        """One line: the source and the error bars."""
        if self.error_estimate is None:
            bars = "no error estimate"
        else:
            e = self.error_estimate
            bars = (f"errors <= {e['end_position']:.1e} (r(L)), {e['force']:.1e} (n), {e['start_moment']:.1e} (m(0)), "
                    f"{e['energy']:.1e} (energy)")
        return f"answer from the {self.route.get('text', self.source)}: {bars}"


def targets_for(scene: Scene, accuracy: float) -> dict[str, float]:
    """discretisation.accuracy in the scene's units: a L, a K0/L^2, a K0/L, a rad, in the
    scales every solver works in (rodopt.scene.scales: K0 = min K)."""
    from ..scene.scales import scales_of

    sc = scales_of(scene.rod)
    return {"force": accuracy * sc.force, "start_moment": accuracy * sc.moment, "end_moment": accuracy * sc.moment,
            "end_position": accuracy * sc.length, "end_quaternion": accuracy, "energy": accuracy * sc.energy}


# -- the answer of one run ------------------------------------------------------------------


def _coarser(scene: Scene, variational, N: int):
    """The variational solution on N elements, started from the finer one."""
    from ..variational.solve import solve_variational

    return solve_variational(scene.with_elements(N), guess=variational.equilibrium.q)


# The third mesh N/4 is used only where its estimate 5 (lambda h)^2 is below this: coarser than
# that its h^4 term can spoil the observed order (25 elements of a clamped elastica at
# D = 0.7 L showed 2.9 for the force); 3N/4 is taken instead.
SHARP = 0.1


def _resolved_coarse(scene: Scene, v, M: int, *, sharp: bool = False):
    """The converged, resolved variational result on M elements, or None."""
    if M < MIN_COARSE_ELEMENTS or M >= v.elements:
        return None
    coarse = _coarser(scene, v, M)
    if not coarse.converged:
        return None
    est = comparison.estimate(scene.with_elements(M), coarse.equilibrium)
    if est.capped or (sharp and est.relative > SHARP):
        return None
    return coarse


def _meshes(result) -> tuple[list, list[int], float]:
    """Converged, resolved variational results on N/2 and a third mesh (N/4, or 3N/4 where
    N/4 is not resolved) besides N, coarse first; fewer where those are not resolved."""
    t0 = time.perf_counter()
    v = result.variational
    N = v.elements
    half = _resolved_coarse(result.scene, v, N // 2)
    if half is None:
        return [v], [N], time.perf_counter() - t0
    third = _resolved_coarse(result.scene, v, N // 4, sharp=True) or _resolved_coarse(result.scene, v, (3 * N) // 4)
    found = sorted([r for r in (third, half, v) if r is not None], key=lambda r: r.elements)
    return found, [r.elements for r in found], time.perf_counter() - t0


def _from_meshes(result, *, confirmable: bool, reason: str) -> Answer:
    """Case 2 and 3: the meshes' own estimates."""
    scene = result.scene
    runs, Ns, seconds = _meshes(result)
    vals, basis, point = aligned(scene, [r.equilibrium for r in runs])
    hs = [1.0 / n for n in Ns]
    sc = estimate.scales_for(scene, result.variational.equilibrium)
    floor = estimate.solver_floor(scene, result.variational.elements)
    fine = values_of(result.variational.equilibrium)
    if len(runs) < 2:
        text = {"name": "variational", "elements": Ns[-1], "text": f"variational solution on {Ns[-1]} elements"}
        prior = comparison.estimate(scene, result.variational.equilibrium)
        if prior.capped:
            return Answer("variational", fine, None, "under-resolved: no error estimate", False,
                          f"{reason}; under-resolved: {prior.problem()}", tuple(Ns), text, seconds=seconds)
        limits = prior.thresholds()
        err = {m: float(limits[estimate.SCALE_OF[m]]) for m in MEASURES}
        return Answer("variational", fine, err, f"the a-priori estimate {limits['basis']}", False,
                      f"{reason}; no coarser mesh resolves the solution, so the error bar is the a-priori "
                      f"{prior.factor:g} (lambda h)^2 = {prior.relative:.2g} of each scale: refine (discretisation.elements)",
                      tuple(Ns), text, seconds=seconds)
    est = estimate.mesh_estimates(vals, hs, sc, floor)
    orders = est.get("orders") or None
    consistent, off = estimate.orders_consistent(orders or {})
    if len(runs) >= 3 and consistent:
        value = from_basis(est["richardson_value"], basis, point)
        what = f"Richardson extrapolation of {Ns[-2]} and {Ns[-1]} elements"
        return Answer("richardson", value, est["richardson"],
                      f"{estimate.SAFETY:g} x its distance to the order-6 extrapolation of {', '.join(map(str, Ns))} "
                      f"elements (the h^4 term it leaves); observed orders {_orders_text(orders)}", confirmable,
                      reason if not confirmable else f"{reason}; three meshes ({', '.join(map(str, Ns))}) converge at "
                      f"order {estimate.ORDER_RANGE[0]:g}-{estimate.ORDER_RANGE[1]:g} (declared 2)",
                      tuple(Ns), {"name": "richardson", "elements": Ns[-2:], "text": what + f" (error from {Ns[0]})"},
                      orders=orders, seconds=seconds, variational_error=est["variational"])
    text = f"variational solution on {Ns[-1]} elements"
    if len(runs) >= 3:
        why = f"the meshes {', '.join(map(str, Ns))} do not converge at order 2 in {', '.join(off)} (observed {_orders_text(orders)})"
        # not in the asymptotic range: the only honest bound is the spread of all three
        err = {m: float(estimate.SAFETY * estimate.difference(m, vals[0][m], vals[-1][m])) for m in MEASURES}
        return Answer("variational", fine, err, f"{estimate.SAFETY:g} x the spread of the three meshes (not in the "
                      "asymptotic range)", False, f"{reason}; {why}: refine (discretisation.elements)", tuple(Ns),
                      {"name": "variational", "elements": Ns[-1], "text": text}, orders=orders, seconds=seconds)
    return Answer("variational", fine, est["variational"],
                  f"{estimate.SAFETY:g} x its distance to the Richardson value of {Ns[0]} and {Ns[-1]} elements "
                  "(the h^2 term)", False,
                  f"{reason}; with two meshes the order cannot be checked", tuple(Ns),
                  {"name": "variational", "elements": Ns[-1], "text": text + f" (error from {Ns[0]})"}, seconds=seconds)


def _converges_to_the_shooting(result) -> bool:
    """A disagreement only in the compared measures (the balance and the trajectory's own checks
    kept) may be the same equilibrium with a discretisation error the a-priori f (lambda h)^2
    does not bound: near a bifurcation it is amplified by the inverse of the smallest
    eigenvalue of the second variation (the column 1 % above its Euler load: the moments 7.6
    times the estimate's constant). The variational solution on N/2 elements decides: where
    every exceeded difference to the shooting shrinks from N/2 to N at an observed order in
    ORDER_RANGE (declared 2), the two are one equilibrium, and the verdict becomes ``agree``
    (result.json's agreement says how: ``confirmed_by``). Another branch, a wrong moment or a
    lost turn does not shrink with h, and stays ``disagree``."""
    section = result.sections.get("comparison") or {}
    agreement = section.get("agreement") or {}
    ham = result.sections.get("hamiltonian")
    exceeded = agreement.get("exceeded") or []
    if not exceeded or not getattr(ham, "converged", False) or any(k not in comparison.MEASURES for k in exceeded):
        return False
    v = result.variational
    t0 = time.perf_counter()
    half = _resolved_coarse(result.scene, v, v.elements // 2)
    if half is None:
        return False
    fine = section
    coarse = comparison.summary_differences(half.equilibrium, ham.equilibrium)
    orders = {}
    for k in exceeded:
        name = comparison.MEASURES[k]
        d_fine, d_coarse = float(fine[name]), float(coarse[name])
        orders[k] = math.log2(d_coarse / d_fine) if d_fine > 0 and d_coarse > 0 else float("nan")
    if not all(estimate.ORDER_RANGE[0] <= p <= estimate.ORDER_RANGE[1] for p in orders.values()):
        return False
    text = ", ".join(f"{k} {p:.2f}" for k, p in orders.items())
    agreement.update(
        verdict=comparison.AGREE, a_priori_exceeded=exceeded, exceeded=[],
        confirmed_by={"elements": [half.elements, v.elements], "orders": orders, "seconds": time.perf_counter() - t0},
        reason=(f"the differences in {', '.join(exceeded)} exceed the a-priori discretisation error, but the variational "
                f"solutions on {half.elements} and {v.elements} elements converge to the shooting's at order {text} "
                "(declared 2): one equilibrium, with a larger discretisation error than f (lambda h)^2 (near a "
                "bifurcation it is amplified)"))
    result.sections["cross_check"] = comparison.AGREE
    return True


def _orders_text(orders: dict | None) -> str:
    if not orders:
        return "-"
    return ", ".join(f"{m} {p:.2f}" for m, p in orders.items() if p is not None) or "at the noise level"


def answer_of(result: Result) -> Answer | None:
    """The answer of a finished run (None where the variational solve did not converge)."""
    v = result.variational
    if not v.converged:
        return None
    section = result.sections.get("comparison") or {}
    agreement = section.get("agreement") or {}
    verdict = agreement.get("verdict", comparison.NOT_RUN)
    N = v.elements
    if verdict == comparison.AGREE:
        ham = result.sections["hamiltonian"]
        err, basis = estimate.hamiltonian(result.scene, ham, section, v.equilibrium)
        return Answer("hamiltonian", values_of(ham.equilibrium), err, basis, True,
                      "the Hamiltonian shooting, an independent solution of the same equations, agrees with the "
                      "variational one within its expected discretisation error", (N,),
                      {"name": "hamiltonian", "elements": N,
                       "text": f"Hamiltonian shooting from the variational solution on {N} elements"})
    if verdict == comparison.UNDER_RESOLVED:
        return Answer("variational", values_of(v.equilibrium), None, "under-resolved: no estimate", False,
                      agreement.get("reason", "under-resolved"), (N,),
                      {"name": "variational", "elements": N, "text": f"variational solution on {N} elements"})
    if verdict == comparison.DISAGREE and _converges_to_the_shooting(result):
        return answer_of(result)
    if verdict == comparison.DISAGREE:
        return _from_meshes(result, confirmable=False, reason=f"the cross-check disagrees ({agreement.get('reason', '')})")
    return _from_meshes(result, confirmable=True, reason=f"the cross-check {'failed' if verdict == comparison.FAILED else 'did not run'}")


# -- requested accuracy -----------------------------------------------------------------------


def meets(answer: Answer, targets: dict) -> bool:
    """True where every measure's error estimate is within its target (False without an estimate)."""
    return answer.error_estimate is not None and all(answer.error_estimate[m] <= targets[m] for m in MEASURES)


def _ratio(errors: dict | None, targets: dict) -> float:
    if not errors:
        return float("inf")
    return max(errors[m] / targets[m] for m in MEASURES)


def plan(result: Result, answer: Answer, targets: dict) -> tuple[int, str] | None:
    """The mesh to solve next and why, or None where refining cannot help."""
    N = result.variational.elements
    if answer.source == "hamiltonian":
        return None  # its error is the integrator's and Newton's, not the mesh's
    if answer.error_estimate is None:
        ham = result.sections.get("hamiltonian")
        others = [ham.equilibrium] if getattr(ham, "converged", False) and ham.equilibrium is not None else []
        est = comparison.estimate(result.scene, result.variational.equilibrium, *others)
        return max(2 * N, est.elements_needed), "under-resolved: refining to resolve the solution"
    floor = estimate.solver_floor(result.scene, N)
    sc = estimate.scales_for(result.scene, result.variational.equilibrium)
    if any(floor * sc[m] > targets[m] for m in MEASURES):
        answer.notes.append(f"the target is below what the solver's tolerance leaves ({floor:.1e} of each scale): "
                            "lower solver.tol to reach it by meshes")
        return None
    ratio = _ratio(answer.error_estimate, targets)
    if answer.source == "richardson":
        n_r = N * ratio ** (1 / 4)  # order 4
        per = answer.variational_error
        n_m = N * _ratio(per, targets) ** (1 / 2) if per else float("inf")
        # cost ~ elements solved: the route's meshes (with the ones its estimate needs)
        if 1.75 * n_r <= 1.5 * n_m:
            return _round(n_r), f"Richardson on {_round(n_r)} elements (predicted at order 4)"
        return _round(n_m), f"a finer mesh of {_round(n_m)} elements (predicted at order 2)"
    return _round(N * ratio ** (1 / 2)), "a finer mesh (predicted at order 2)"


def _round(n: float) -> int:
    return int(math.ceil(1.2 * n / 8.0) * 8)


def _refined_until_estimated(result, answer: Answer, pipeline):
    """Where the resolution guard (rodopt.variational.refine) has already left the scene's mesh
    (it aliased) and stopped at the first mesh that does not, but the answer there has no error
    bar (under-resolved: lambda h too large for the estimate to bound anything), the refinement
    goes on to the elements the estimate needs, under the same ``discretisation.refine``,
    ``discretisation.max_elements`` and memory limits, with a note. A mesh the user chose and
    that does not alias is kept: its answer is unconfirmed (exit 5), with the elements needed.
    Returns the last result and its answer (still under-resolved where it stops)."""
    d = result.scene.discretisation
    first = result.variational.guess.get("refined_from", result.variational.elements)
    # the resolution guard's own refinements (rodopt.variational.refine) come first in the history
    history = [n for n in result.variational.notes if n.startswith("refined from")]
    guarded = len(history)
    for _ in range(MAX_REFINEMENTS):
        if answer is None or answer.error_estimate is not None:
            break
        N = result.variational.elements
        target, _ = plan(result, answer, {})
        refused = refusal(d, target)
        if refused is not None:
            answer.reason += refused
            break
        note = f"refined from {N} to {target} elements (the error estimate bounded nothing): {answer.reason}"
        log.info("%s: %s", result.scene.name, note)
        history.append(note)
        result = pipeline(result.scene.with_elements(target), result.variational.equilibrium.q)
        answer = answer_of(result)
    if len(history) > guarded:
        v = result.variational
        v.notes = history + v.notes
        v.warnings = history + v.warnings
        v.guess["refined_from"] = first
        if answer is not None:
            answer.notes = history[guarded:] + answer.notes
    return result, answer


def settle(result: Result, pipeline: Callable[..., Result]) -> Result:
    """Attach the answer to ``result``: refined first where it has no error bar
    (``_refined_until_estimated``) and, with discretisation.accuracy, until it meets it or
    refining cannot help (``pipeline``: scene, guess -> a finished Result)."""
    from ..scene.schema import MAX_ELEMENTS

    answer = answer_of(result)
    if answer is not None and answer.error_estimate is None and "refined_from" in result.variational.guess:
        result, answer = _refined_until_estimated(result, answer, pipeline)
    scene = result.scene
    acc = scene.discretisation.accuracy
    if answer is None or acc is None:
        result.answer = answer
        return result
    targets = targets_for(scene, acc)
    tried, extra = [], 0.0
    for _ in range(MAX_REFINEMENTS):
        if meets(answer, targets):
            break
        step = plan(result, answer, targets)
        if step is None:
            break
        N, why = step
        if N <= result.variational.elements or N > MAX_ELEMENTS:
            break
        tried.append({"elements": result.variational.elements, "source": answer.source,
                      "error_ratio": _ratio(answer.error_estimate, targets), "next": why})
        log.info("accuracy %.1e not met (%s); solving on %d elements: %s", acc, answer.source, N, why)
        t0 = time.perf_counter()
        result = pipeline(scene.with_elements(N), result.variational.equilibrium.q)
        extra += time.perf_counter() - t0
        answer = answer_of(result)
        if answer is None:
            break
    if answer is not None:
        answer.accuracy, answer.targets = acc, targets
        answer.meets_accuracy = meets(answer, targets)
        answer.route["tried"] = tried
        answer.seconds += extra
        if not answer.meets_accuracy:
            answer.reason += (f"; the requested accuracy {acc:g} is not met (estimate up to "
                              f"{_ratio(answer.error_estimate, targets):.2g} times the target)")
    result.answer = answer
    return result


__all__ = ["Answer", "answer_of", "settle", "targets_for", "MEASURES"]
