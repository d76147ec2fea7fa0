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
from scipy.sparse.linalg import splu

from ..band_inertia import definite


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
BLOCK = 3  # unknowns per node: a block tridiagonal A has its nonzeros within 2 BLOCK - 1 of the diagonal


def upper_band(A: sp.spmatrix) -> np.ndarray | None:
    """A's upper triangle in LAPACK's symmetric band storage (ab[w + i - j, j] = A[i, j]),
    None where A is not narrowly banded (then the general sparse route is taken)."""
    kept = getattr(A, "_upper_band", False)  # one label asks for it three times
    if kept is not False:
        return kept
    C = A.tocsc()
    n = C.shape[0]
    cols = np.repeat(np.arange(n), np.diff(C.indptr))
    rows = C.indices
    width = int(np.max(cols - rows)) if len(rows) else 0
    ab = None
    if width <= BANDED and not np.any(rows - cols > BANDED):
        upper = rows <= cols
        ab = np.zeros((width + 1, n))
        ab[width + rows[upper] - cols[upper], cols[upper]] = C.data[upper]
    A._upper_band = ab
    return ab


def node_blocks(ab: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(D, U) 3 x 3 node blocks of a symmetric block tridiagonal matrix from its upper band
    ab, None where the band holds entries outside the block tridiagonal pattern."""
    w, n = ab.shape[0] - 1, ab.shape[1]
    if n % BLOCK or w >= 2 * BLOCK:
        return None
    nb = n // BLOCK
    inside = np.zeros_like(ab, bool)
    D = np.zeros((nb, BLOCK, BLOCK))
    U = np.zeros((max(nb - 1, 0), BLOCK, BLOCK))
    first = BLOCK * np.arange(nb)  # each node's first column
    for a in range(BLOCK):
        for b in range(a, BLOCK):
            if b - a <= w:
                D[:, a, b] = D[:, b, a] = ab[w + a - b, first + b]
                inside[w + a - b, first + b] = True
    for a in range(BLOCK):
        for b in range(BLOCK):
            d = BLOCK + b - a
            if d <= w and nb > 1:
                U[:, a, b] = ab[w - d, first[:-1] + BLOCK + b]
                inside[w - d, first[:-1] + BLOCK + b] = True
    if np.any(ab[~inside] != 0):
        return None
    return D, U


def _banded_count(ab: np.ndarray, C: np.ndarray, shift: float, blocks: tuple | None = None, cholesky: bool = True
                  ) -> int | None:
    """count_below for a block tridiagonal A (ab its upper band) by Haynsworth's inertia
    formula, no sparse factorisation: with M = A - shift I and S = C M^-1 C^T,
    inertia([[M, C^T], [C, 0]]) = inertia(M) + inertia(-S), so the count on null(C) is
    neg(M) + pos(S) - m. M positive definite (banded Cholesky) gives 0 at once; otherwise
    neg(M) and the m solves by the block LDL^T of the node blocks in generated C
    (rodopt.stability.ldlt), or by their cyclic reduction in numpy (rodopt.stability.blocks)
    where nothing compiles or the LDL^T's pivots grow.
    None where A is not block tridiagonal. ``blocks``: A's node blocks where they are known
    (rodopt.stability.reduced.block_tridiagonal), else read from the band; ``cholesky`` false
    skips the positive definite test where the caller knows an eigenvalue lies below the shift."""
    from .blocks import BlockTridiagonal, PivotError
    from .ldlt import factored

    if blocks is None:
        blocks = node_blocks(ab)
    # the natural-order block LDL^T in C costs less than the banded Cholesky test alone; where its
    # pivots grow (ldlt.Factored.growth), the cyclic reduction's order keeps the count right
    M = factored(blocks, shift)
    if M is None and cholesky and definite(ab, shift):
        return 0  # M > 0 on the whole space, so on null(C)
    if blocks is None:
        return None
    try:
        if M is None:
            M = BlockTridiagonal(*blocks, shift)
        m = C.shape[0]
        if not m:
            return M.negative
        S = C @ M.solve(np.ascontiguousarray(C.T))
        ev = np.linalg.eigvalsh(0.5 * (S + S.T))
    except PivotError as e:
        raise InertiaError(str(e)) from None
    if not np.all(np.isfinite(ev)) or np.any(ev == 0):
        raise InertiaError("zero pivot")
    return M.negative + int(np.count_nonzero(ev > 0)) - m


def count_below(A: sp.spmatrix, C: np.ndarray, shift: float, *, cholesky: bool = True) -> int:
    """Number of eigenvalues below ``shift`` of A restricted to null(C) (rows orthonormal);
    ``cholesky`` false where one is known to lie below it (no positive definite test first)."""
    m = C.shape[0]
    if A.shape[0] == 0:
        return 0
    ab = upper_band(A)
    if ab is not None:
        count = _banded_count(ab, C, shift, getattr(A, "_node_blocks", None), cholesky)
        if count is not None:
            return count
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


def robust_count_below(A: sp.spmatrix, C: np.ndarray, shift: float, spacing: float, *, cholesky: bool = True) -> int:
    """count_below, nudging the shift by a fraction of ``spacing`` if a pivot vanishes."""
    for k in range(6):
        try:
            return count_below(A, C, shift - k * 1e-3 * spacing, cholesky=cholesky)
        except InertiaError:
            continue
    raise InertiaError("the inertia could not be computed: pivots vanish at every nearby shift")
