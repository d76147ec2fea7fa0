"""Where along one step the Morse index changes: a safeguarded secant on the crossing
eigenvalue, bracketed by the inertia count.

Between two points A (index ``before``) and B (index ``after``) of a branch one eigenvalue of
the second variation crosses zero (several at once at a symmetric bifurcation): the one whose
sign decides the count first on leaving A, lambda_k with k = before where the index grows and
k = before - 1 where it falls. The count calls lambda negative below minus the zero tolerance
z (rodopt.stability), so t = lambda_k + z is a smooth test function of the fraction f of the
step that changes sign exactly where the count does; it is known at both ends already (their
labels). The secant through the two latest probes converges superlinearly on it (order
1.6); where it would leave the bracket, regula falsi on the bracket's ends is taken instead.
The bracket [lo, hi] itself is kept by the count at
every probe, never by t, so a test function that is wrong can cost evaluations but never move
the answer: where t disagrees in sign with the count (a wrong eigenvalue, a wrong sign) the
rest of the location is bisection, and the record says so. Each probe is kept at least
``0.45 tol`` inside the bracket, so once the estimate is good to better than the tolerance the
next probe closes the bracket to ``tol`` (as bisection's bracket: the same answer to the
location tolerance, in a handful of probes instead of about twenty).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

SECANT_PROBES = 12  # probes regula falsi may take before the rest is bisection (a safeguard)


@dataclass
class Probe:
    """One probe of a step: the fraction f of the step, the corrected point and its label."""
    f: float
    point: Any  # the Correction reached
    stability: Any  # its Stability (negative_eigenvalues, smallest_eigenvalues, zero_tolerance)


@dataclass
class Located:
    """The bracket [lo, hi] (fractions of the step) at which the count changes, the probes at
    its ends (None at an end of the step), how many probes it took, the method that finished
    it and, where it stopped early or changed method, why."""
    lo: float
    hi: float
    lo_probe: Probe | None
    hi_probe: Probe | None
    probes: int
    method: str
    note: str = ""


def crossing_index(before: int, after: int) -> int:
    """Which of the ascending eigenvalues decides the count first on leaving index ``before``."""
    return before if after > before else before - 1


def crossing_value(stability: Any, k: int) -> float | None:
    """t = lambda_k + zero tolerance: negative exactly where the count counts lambda_k negative."""
    values = stability.smallest_eigenvalues
    return float(values[k]) + stability.zero_tolerance if len(values) > k else None


def _agrees(t: float | None, stability: Any, negative: bool) -> bool:
    """Whether t's sign says what the count says (to the zero tolerance either way)."""
    if t is None:
        return False
    return t < stability.zero_tolerance if negative else t > -stability.zero_tolerance


def locate(probe: Callable[[float], Probe | str], start: Any, end: Any, before: int, after: int, *, length: float, tol: float,
           method: str = "secant", value: Callable | None = None) -> Located:
    """The bracket of the change of the Morse index from ``before`` (at f = 0, labelled
    ``start``) to ``after`` (f = 1, ``end``) to ``tol`` in the step's own units (``length``
    the step's). ``probe(f)`` corrects the point at f and labels it, or returns why it could
    not. ``method``: "secant" (above) or "bisection". ``value(stability, k)``: the test
    function (default ``crossing_value``, looked up when called)."""
    value = value or crossing_value
    k = crossing_index(before, after)
    grows = after > before  # lambda_k counted negative on B's side (grows) or on A's (falls)
    lo, hi = 0.0, 1.0
    lo_p = hi_p = None
    t_lo, t_hi = value(start, k), value(end, k)
    secant = method == "secant"
    note = ""
    if secant and not (_agrees(t_lo, start, not grows) and _agrees(t_hi, end, grows)):
        secant, note = False, ("the crossing eigenvalue's sign at the ends of the step disagrees with their Morse "
                               "indices: located by bisection")
    margin = 0.45 * tol / length
    last = [(0.0, t_lo), (1.0, t_hi)]  # the two latest (f, t): the secant's
    probes = 0
    while (hi - lo) * length > tol:
        if secant and probes >= SECANT_PROBES:
            secant, note = False, f"the secant had not closed the bracket in {SECANT_PROBES} probes: the rest by bisection"
        if secant:
            (f0, t0), (f1, t1) = last
            f = f1 - t1 * (f1 - f0) / (t1 - t0) if t1 != t0 else np.nan
            if not lo < f < hi:  # the secant leaves the bracket: regula falsi on it
                f = lo + (hi - lo) * t_lo / (t_lo - t_hi)
            f = min(max(f, lo + margin), hi - margin)
        else:
            f = 0.5 * (lo + hi)
        p = probe(f)
        if isinstance(p, str):
            note = f"location stopped: {p}"
            break
        probes += 1
        on_lo = p.stability.negative_eigenvalues == before
        t = value(p.stability, k)
        if secant and not _agrees(t, p.stability, grows != on_lo):
            secant, note = False, (f"the crossing eigenvalue ({t}) disagrees in sign with the Morse index "
                                   f"{p.stability.negative_eigenvalues} at f = {f:.10g}: the rest by bisection")
        if on_lo:
            lo, lo_p, t_lo = f, p, t
        else:
            hi, hi_p, t_hi = f, p, t
        last = [last[1], (f, t)]
    return Located(lo, hi, lo_p, hi_p, probes, "secant" if secant else "bisection", note)
