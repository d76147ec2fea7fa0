"""Inertia of the second variation on the null space of a few dense rows, by one sparse LDL^T.

For the bordered matrix K = [[A - s I, C^T], [C, 0]] with C of full row rank m,
inertia(K) = inertia(Z^T (A - s I) Z) + (m, m, 0) for any basis Z of null(C) (Haynsworth /
Gould). A is block tridiagonal (3x3 blocks, one per node) and C is a few dense rows, so K in
its natural order factors without fill beyond the band and the border. With the diagonal
always taken as pivot (SuperLU, diag_pivot_thresh = 0, natural order), K = L U with L unit
lower triangular and U = D L^T, so the signs of diag(U) are the inertia (Sylvester's law).
The block pivots D_k of that recursion are the discrete Riccati (Jacobi) matrices: one of
them becomes singular exactly where the discrete rod has a conjugate point.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, cholesky_banded
from scipy.sparse.linalg import splu


class InertiaError(RuntimeError):
    """The pivoting-free factorisation broke down (an exactly zero pivot)."""


def orthonormal_rows(C: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """An orthonormal basis (rows) of the row space of C, dependent rows dropped."""
    if C.shape[0] == 0:
        return C
    Q, R = np.linalg.qr(C.T)
    d = np.abs(np.diag(R))
    keep = d > tol * max(d.max(), 1e-300)
    return Q[:, keep].T


def bordered(A: sp.spmatrix, C: np.ndarray, shift: float) -> sp.csc_matrix:
    """[[A - shift I, C^T], [C, 0]] in CSC, assembled from triplets in one step (the sparse
    block constructors cost more than the factorisation at the sizes of a batch)."""
    n, m = A.shape[0], C.shape[0]
    Ac = A.tocoo()
    k = np.arange(n)
    rows = [Ac.row, k]
    cols = [Ac.col, k]
    vals = [Ac.data, np.full(n, -float(shift))]
    if m:
        border_r, border_c = np.repeat(np.arange(m) + n, n), np.tile(k, m)
        rows += [border_r, border_c]
        cols += [border_c, border_r]
        vals += [C.ravel(), C.ravel()]
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n + m, n + m))
    return K.tocsc()


BANDED = 16  # the widest band for which a banded Cholesky is tried first


def _positive_definite_banded(A: sp.spmatrix, shift: float) -> bool:
    """Whether A - shift I is positive definite, by LAPACK's banded Cholesky (dpbtrf) where A
    is narrowly banded (block tridiagonal in the nodes): no eigenvalue below ``shift``, which
    is what most labelled points are, at a fraction of the cost of the LDL^T count."""
    A = A.tocsc()
    n = A.shape[0]
    if n == 0:
        return True
    cols = np.repeat(np.arange(n), np.diff(A.indptr))
    rows = A.indices
    width = int(np.max(cols - rows)) if len(rows) else 0
    if width > BANDED or np.any(rows - cols > BANDED):
        return False
    upper = rows <= cols
    ab = np.zeros((width + 1, n))
    ab[width + rows[upper] - cols[upper], cols[upper]] = A.data[upper]
    ab[width] -= shift
    try:
        cholesky_banded(ab, lower=False, overwrite_ab=True, check_finite=False)
    except LinAlgError:
        return False
    return True


def count_below(A: sp.spmatrix, C: np.ndarray, shift: float) -> int:
    """Number of eigenvalues below ``shift`` of A restricted to null(C) (rows orthonormal)."""
    m = C.shape[0]
    if m == 0 and _positive_definite_banded(A, shift):
        return 0
    K = bordered(A, C, shift)
    try:
        lu = splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError as e:  # "Factor is exactly singular"
        raise InertiaError(str(e)) from None
    n = K.shape[0]
    if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
        raise InertiaError("the factorisation pivoted off the diagonal")
    d = lu.U.diagonal()
    if np.any(d == 0) or not np.all(np.isfinite(d)):
        raise InertiaError("zero pivot")
    return int(np.count_nonzero(d < 0)) - m


def robust_count_below(A: sp.spmatrix, C: np.ndarray, shift: float, spacing: float) -> int:
    """count_below, nudging the shift by a fraction of ``spacing`` if a pivot vanishes."""
    for k in range(6):
        try:
            return count_below(A, C, shift - k * 1e-3 * spacing)
        except InertiaError:
            continue
    raise InertiaError("the inertia could not be computed: pivots vanish at every nearby shift")
