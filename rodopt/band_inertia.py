"""Inertia questions on symmetric band matrices, asked of LAPACK directly (as scipy calls it,
without its argument checks: a Newton iteration or a label asks once or twice): whether
A - shift I is positive definite (banded Cholesky, dpbtrf) and how many eigenvalues of a
symmetric tridiagonal lie at or below x (bisection, dstebz). The planar Newton's inertia
correction (rodopt.planar.newton) and the stability label (rodopt.stability) both ask them.
"""

from __future__ import annotations

import numpy as np


def lapack_check(info: int, driver: str) -> None:
    """Raise on a LAPACK ``info`` that is not 0: ValueError for an illegal argument, LinAlgError
    for a routine that did not converge."""
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of {driver}")
    if info > 0:
        raise np.linalg.LinAlgError(f"{driver} did not converge (LAPACK info={info})")


def definite(ab: np.ndarray, shift: float) -> bool:
    """Whether A - shift I is positive definite (ab: A's upper band in LAPACK's form, not
    overwritten), by LAPACK's banded Cholesky (dpbtrf, as scipy's cholesky_banded calls it,
    without its argument checks: a label asks once or twice)."""
    from scipy.linalg.lapack import dpbtrf

    ab = ab.copy()
    ab[-1] -= shift
    info = dpbtrf(ab, lower=0, overwrite_ab=1)[1]
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of dpbtrf")
    return info == 0


def tridiagonal_count_below(d: np.ndarray, e: np.ndarray, x: float) -> int:
    """Eigenvalues at or below x of the symmetric tridiagonal (d, e) (dstebz's range is (-inf, x]):
    LAPACK's bisection count (as scipy's eigh_tridiagonal calls it, without its argument checks: a
    label calls it twice)."""
    from scipy.linalg.lapack import dstebz

    m, _, _, _, info = dstebz(d, e, 1, -np.inf, x, 1, 1, 0.0, "E")
    lapack_check(info, "dstebz")
    return int(m)
