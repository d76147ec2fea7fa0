"""Standard errors, correlations and identifiability of a least-squares fit.

At the optimum, with J the Jacobian of the weighted data residuals e in the free numbers
(scaled by their sizes D, so that the test is unit-free) and R that of the smoothness rows:
    H = J^T J + R^T R,   s^2 = e.e / (measurements - free),   cov = s^2 H^-1 J^T J H^-1 D^2
(without smoothing, cov = s^2 (J^T J)^-1: the Gauss-Newton covariance with the residual
variance as the measurement variance). A direction v of the free numbers with
||[J; R] v|| <= IDENTIFIABLE ||[J; R]|| leaves every residual unchanged to that accuracy: the
data cannot tell the numbers it moves apart. Those numbers get no standard error (it is
unbounded), and their correlation is the limit of the covariance as it grows along v:
+-1 for a pair that enters only through its ratio or product.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

IDENTIFIABLE = 1e-7  # relative singular value below which a direction is not determined
IN_NULL_SPACE = 1e-3  # a number whose component in such a direction exceeds this is not determined


def _describe(paths, theta, D, v) -> dict:
    """A null direction in plain terms: the relative changes that leave the residuals alone."""
    rel = np.array([v[j] * D[j] / theta[j] if theta[j] != 0 else np.nan for j in range(len(v))])
    involved = [j for j in range(len(v)) if abs(v[j]) > IN_NULL_SPACE]
    out = {"direction": {paths[j]: float(v[j]) for j in involved},
           "relative_change": {paths[j]: (None if not np.isfinite(rel[j]) else float(rel[j])) for j in involved}}
    text = "changing " + " and ".join(paths[j] for j in involved) + " together leaves every residual unchanged"
    if len(involved) == 2 and np.all(np.isfinite(rel[involved])):
        a, b = (rel[j] for j in involved)
        pa, pb = (paths[j] for j in involved)
        if abs(a - b) <= 1e-3 * max(abs(a), abs(b)):
            text = f"only the ratio {pa} / {pb} is determined by the data"
            out["combination"] = f"{pa} / {pb}"
        elif abs(a + b) <= 1e-3 * max(abs(a), abs(b)):
            text = f"only the product {pa} * {pb} is determined by the data"
            out["combination"] = f"{pa} * {pb}"
    out["text"] = text
    return out


def statistics(paths: Sequence[str], theta: np.ndarray, D: np.ndarray, J: np.ndarray, R: np.ndarray, e: np.ndarray, measurements: int, fixed: Sequence[int] = ()) -> dict:
    """Standard errors (None where unbounded or fixed at a bound), correlation, identifiability.
    ``J`` (rows x k) and ``R`` are unscaled Jacobians, ``e`` the weighted data residuals."""
    k = len(paths)
    active = [j for j in range(k) if j not in set(fixed)]
    se = [None] * k
    corr = np.full((k, k), np.nan)
    for j in range(k):
        corr[j, j] = 1.0
    dof = measurements - k
    s2 = float(e @ e) / dof if dof > 0 else float("nan")
    out = {"residual_variance": s2 if dof > 0 else None, "degrees_of_freedom": dof, "identifiable": True,
           "unidentifiable": [], "condition": None}
    if not active:
        out.update(standard_errors=se, correlation=corr)
        return out
    Da = D[active]
    Js = J[:, active] * Da
    Rs = R[:, active] * Da if R.size else np.zeros((0, len(active)))
    A = np.vstack([Js, Rs])
    _, S, Vt = np.linalg.svd(A, full_matrices=False)
    top = S[0] if S.size and S[0] > 0 else 1.0
    rank = int(np.sum(S > IDENTIFIABLE * top))
    out["condition"] = float(top / S[-1]) if S.size and S[-1] > 0 else float("inf")
    Vr, Sr, V0 = Vt[:rank].T, S[:rank], Vt[rank:].T
    Hinv = Vr @ np.diag(Sr**-2.0) @ Vr.T  # the pseudo-inverse on the determined directions
    cov = s2 * Hinv @ (Js.T @ Js) @ Hinv if dof > 0 else np.full((len(active), len(active)), np.nan)
    undetermined = np.zeros(len(active), bool)
    if V0.shape[1]:
        out["identifiable"] = False
        undetermined = np.max(np.abs(V0), axis=1) > IN_NULL_SPACE
        full = np.zeros(k)
        for c in range(V0.shape[1]):
            full[active] = V0[:, c]
            out["unidentifiable"].append(_describe(paths, theta, D, full.copy()))
    P0 = V0 @ V0.T
    for a, j in enumerate(active):
        if not undetermined[a] and dof > 0:
            se[j] = float(np.sqrt(max(cov[a, a], 0.0)) * D[j])
        for b, i in enumerate(active):
            if a == b:
                continue
            if undetermined[a] and undetermined[b]:
                corr[j, i] = P0[a, b] / np.sqrt(P0[a, a] * P0[b, b])
            elif undetermined[a] or undetermined[b]:
                corr[j, i] = 0.0
            elif dof > 0 and cov[a, a] > 0 and cov[b, b] > 0:
                corr[j, i] = cov[a, b] / np.sqrt(cov[a, a] * cov[b, b])
    out.update(standard_errors=se, correlation=corr)
    return out
