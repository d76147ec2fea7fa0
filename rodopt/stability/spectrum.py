"""The lowest eigenvalues of the second variation on null(C), by shift-invert Lanczos.

With X = (A - s I)^-1 (one sparse LU), the constrained inverse
T = X - X C^T (C X C^T)^-1 C X maps into null(C) and has the eigenvalues 1/(mu - s) of A
restricted to null(C) (and 0 on range(C^T)), so ARPACK's largest |1/(mu - s)| are the mu
nearest s. A shift below the spectrum (located with the inertia count) gives the lowest.
Small problems use a dense eigendecomposition instead.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import eigh, null_space
from scipy.sparse.linalg import LinearOperator, eigsh, splu

DENSE_BELOW = 40


def nearest_eigenpairs(A: sp.spmatrix, C: np.ndarray, shift: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k eigenvalues of A on null(C) nearest ``shift`` (ascending) and their vectors."""
    n, m = A.shape[0], C.shape[0]
    k = min(k, n - m)
    if k <= 0:
        return np.zeros(0), np.zeros((n, 0))
    if n <= DENSE_BELOW or k >= n - m - 1:
        return _dense(A, C, shift, k)
    if m == 0:
        banded = _lowest_banded(A, shift, k)
        if banded is not None:
            return banded
    lu = splu((A - shift * sp.identity(n)).tocsc())
    Y = lu.solve(np.ascontiguousarray(C.T)) if m else np.zeros((n, 0))
    S = C @ Y

    def op(b):
        b = np.asarray(b).ravel()
        y = lu.solve(b)
        if m:
            y = y - Y @ np.linalg.solve(S, Y.T @ b)
        return y

    OPinv = LinearOperator((n, n), matvec=op, dtype=float)
    Aop = LinearOperator((n, n), matvec=lambda v: A @ np.asarray(v).ravel(), dtype=float)
    v0 = op(np.ones(n) + np.linspace(0, 1, n))
    vals, vecs = eigsh(Aop, k=k, sigma=shift, which="LM", OPinv=OPinv, v0=v0, tol=1e-12)
    order = np.argsort(vals)
    return vals[order], vecs[:, order]


BANDED = 16  # the widest band the banded eigensolver takes (block tridiagonal: 5)


def _lowest_banded(A: sp.spmatrix, shift: float, k: int):
    """Without constraint rows, the k lowest eigenpairs of a narrowly banded A by LAPACK's
    banded reduction and bisection (dsbevx: O(n b^2), no factorisation to iterate with);
    they are the k nearest ``shift`` when the shift lies below them (the label's shifts do),
    else None (the caller takes Lanczos)."""
    from scipy.linalg import eig_banded

    A = A.tocsc()
    n = A.shape[0]
    cols = np.repeat(np.arange(n), np.diff(A.indptr))
    rows = A.indices
    upper = rows <= cols
    width = int(np.max(cols[upper] - rows[upper])) if upper.any() else 0
    if width > BANDED:
        return None
    ab = np.zeros((width + 1, n))
    ab[width + rows[upper] - cols[upper], cols[upper]] = A.data[upper]
    vals, vecs = eig_banded(ab, lower=False, select="i", select_range=(0, k - 1), check_finite=False)
    if len(vals) < k or vals[0] < shift:
        return None
    return vals, vecs


def _dense(A, C, shift, k):
    N = null_space(C) if C.shape[0] else np.eye(A.shape[0])
    vals, vecs = eigh(N.T @ A.toarray() @ N)
    pick = np.sort(np.argsort(np.abs(vals - shift))[:k])
    return vals[pick], N @ vecs[:, pick]
