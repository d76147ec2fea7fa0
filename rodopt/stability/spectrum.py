"""The lowest eigenvalues of the second variation on null(C), by shift-invert Lanczos.

With X = (A - s I)^-1 (one factorisation: rodopt.stability.ldlt, a banded or a sparse LU), the constrained inverse
T = X - X C^T (C X C^T)^-1 C X maps into null(C) and has the eigenvalues 1/(mu - s) of A
restricted to null(C) (and 0 on range(C^T)), so ARPACK's largest |1/(mu - s)| are the mu
nearest s. A shift below the spectrum (located with the inertia count) gives the lowest.
Small problems use a dense eigendecomposition instead.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.linalg import eigh, null_space
from scipy.sparse.linalg import LinearOperator, eigsh, splu

from ..band_inertia import lapack_check

DENSE_BELOW = 40


def nearest_eigenpairs(A: sp.spmatrix, C: np.ndarray, shift: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k eigenvalues of A on null(C) nearest ``shift`` (ascending) and their vectors."""
    n, m = A.shape[0], C.shape[0]
    k = min(k, n - m)
    if k <= 0:
        return np.zeros(0), np.zeros((n, 0))
    if n <= DENSE_BELOW or k >= n - m - 1:
        return _dense(A, C, shift, k)
    lu = _factor(A, shift)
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
    v0 = op(start_vector(n))
    vals, vecs = eigsh(Aop, k=k, sigma=shift, which="LM", OPinv=OPinv, v0=v0, tol=1e-12)
    order = np.argsort(vals)
    return vals[order], vecs[:, order]


@lru_cache(maxsize=8)
def start_vector(n: int) -> np.ndarray:
    """The start of every iteration here and of the planar label's inverse iteration, 1 + s/L
    on the unknowns (not orthogonal to any smooth mode), made once per size (read-only)."""
    x = np.ones(n) + np.linspace(0.0, 1.0, n)
    x.setflags(write=False)
    return x


class _BandedLU:
    """LAPACK's banded LU with partial pivoting (dgbtrf) of a narrowly banded symmetric
    A - shift I, given A's upper band: a solve costs O(n w) and needs no sparse ordering."""

    def __init__(self, ab: np.ndarray, shift: float):
        from scipy.linalg.lapack import dgbtrf

        w, n = ab.shape[0] - 1, ab.shape[1]
        g = np.zeros((3 * w + 1, n))
        g[w:2 * w + 1] = ab
        g[2 * w] -= shift
        for d in range(1, w + 1):  # the lower triangle, mirrored: M[j + d, j] = M[j, j + d]
            g[2 * w + d, :n - d] = ab[w - d, d:]
        self.w = w
        self.lu, self.piv, info = dgbtrf(g, w, w, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded LU: zero pivot at {info}")

    def solve(self, b: np.ndarray) -> np.ndarray:
        from scipy.linalg.lapack import dgbtrs

        x, info = dgbtrs(self.lu, self.w, self.w, b, self.piv)
        return x


def tridiagonal_lowest(d: np.ndarray, e: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k lowest eigenpairs (ascending) of the symmetric tridiagonal (d, e): bisection and
    inverse iteration (dstebz, dstein), the numbers scipy's eigh_tridiagonal(select="i") gives."""
    from scipy.linalg.lapack import dstebz, dstein

    m, w, iblock, isplit, info = dstebz(d, e, 2, 0.0, 1.0, 1, k, 0.0, "B")
    lapack_check(info, "dstebz")
    w = w[:m]
    v, info = dstein(d, e, w, iblock, isplit)
    lapack_check(info, "dstein")
    order = np.argsort(w)
    return w[order], v[:, order]


def band_lowest(band: np.ndarray, k: int) -> np.ndarray:
    """The k lowest eigenvalues (ascending) of the symmetric band matrix in LAPACK's upper form
    (dsbevx, called as scipy's eig_banded(select="i", eigvals_only=True) calls it; ``band`` is
    not overwritten)."""
    from scipy.linalg.lapack import dlamch, dsbevx

    w, _, m, _, info = dsbevx(band, 0.0, 1.0, 1, k, compute_v=0, mmax=1, range=2, lower=0, overwrite_ab=0,
                              abstol=2 * dlamch("s"))
    lapack_check(info, "dsbevx")
    return w[:m]


# Lanczos steps at most for the few lowest eigenvalues of a small banded operator (they converge
# in 15-30 on the rods of the test suite), and the Ritz residual, relative to the largest Ritz
# value of the inverse, at which a Ritz value counts as converged
LANCZOS_STEPS = 80
LANCZOS_TOL = 1e-14


def band_lowest_lanczos(band: np.ndarray, k: int, shift: float) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Candidates for the k lowest eigenvalues (ascending) of the symmetric band matrix O (LAPACK's
    upper form, not overwritten), with ``shift`` below its spectrum: shift-invert Lanczos on the
    banded Cholesky factor of O - shift I (dpbtrf; one dpbtrs a step, O(n w)), with full
    reorthogonalisation; the Ritz values of the inverse converge from its largest, the lowest mu.
    Returns (values, next, vectors): the k lowest converged, the Ritz value just above them (inf
    where none) and the Ritz vectors of the k (orthonormal columns, n x k), or None where O -
    shift I is not positive definite or they do not converge within LANCZOS_STEPS. From one start vector a repeated eigenvalue is seen once and nothing proves
    that none was missed: the caller confirms the values with an inertia count
    (rodopt.stability._out_of_plane_lowest), where ``band_lowest`` (bisection on LAPACK's banded
    reduction, O(n^2 w) flops) finds every eigenvalue with its multiplicity."""
    from scipy.linalg.lapack import dpbtrf, dpbtrs, dstev

    n = band.shape[1]
    k = min(k, n)
    ab = band.copy()
    ab[-1] -= shift
    factor, info = dpbtrf(ab, lower=0, overwrite_ab=1)
    if info != 0:
        return None
    steps = min(LANCZOS_STEPS, n)
    V = np.empty((steps + 1, n))
    alpha, beta = np.empty(steps), np.empty(steps)
    v = start_vector(n)
    V[0] = v / np.sqrt(v @ v)
    for j in range(steps):
        w, info = dpbtrs(factor, V[j], lower=0)
        lapack_check(info, "dpbtrs")
        alpha[j] = w @ V[j]
        basis = V[:j + 1]
        w -= (basis @ w) @ basis  # twice: full reorthogonalisation to rounding ("twice is enough")
        w -= (basis @ w) @ basis
        b = float(np.sqrt(w @ w))
        beta[j] = b
        m = j + 1
        last = m == steps or b <= 1e-14 * abs(alpha[0])  # an invariant subspace (or no more steps)
        if m < min(k + 2, steps) or (not last and m % 4):
            if last:
                break
            V[m] = w / b
            continue
        theta, S, info = dstev(alpha[:m], beta[:m - 1], compute_v=1)
        if info:  # the small tridiagonal eigensolver failed: the caller takes LAPACK's banded values
            return None
        order = np.argsort(theta)[::-1]  # the largest 1/(mu - shift) first: the lowest mu
        top = order[:k]
        if len(top) == k and np.all(np.abs(b * S[-1, top]) <= LANCZOS_TOL * theta[order[0]]) and theta[top[-1]] > 0:
            values = shift + 1.0 / theta[top]
            after = order[k] if len(order) > k else None
            nxt = shift + 1.0 / theta[after] if after is not None and theta[after] > 0 else np.inf
            return values, float(nxt), basis.T @ S[:, top]
        if last:
            break
        V[m] = w / b
    return None


def _factor(A: sp.spmatrix, shift: float):
    """A factorisation of A - shift I with a ``solve``: the block LDL^T of its node blocks in
    generated C (rodopt.stability.ldlt: a third of the banded LU's memory traffic a solve) where A
    is block tridiagonal and its pivots do not grow (it is unpivoted: ldlt.Factored.growth), else
    banded LU where A is narrowly banded, else SuperLU."""
    from .inertia import node_blocks, upper_band
    from .ldlt import factored

    ab = upper_band(A)
    if ab is None:
        return splu(_shifted(A, shift))
    F = factored(getattr(A, "_node_blocks", None) or node_blocks(ab), shift)
    if F is not None:
        return F
    return _BandedLU(ab, shift)


def _shifted(A: sp.spmatrix, shift: float) -> sp.csc_matrix:
    """A - shift I in CSC: the shift subtracted on the stored diagonal where every diagonal entry
    is stored (the reduced Hessian's block pattern), else by a sparse sum."""
    A = A.tocsc()
    n = A.shape[0]
    cols = np.repeat(np.arange(n), np.diff(A.indptr))
    on = A.indices == cols
    if np.count_nonzero(on) != n:
        return (A - shift * sp.identity(n)).tocsc()
    B = A.copy()
    B.data[on] -= shift
    return B


def _dense(A, C, shift, k):
    N = null_space(C) if C.shape[0] else np.eye(A.shape[0])
    vals, vecs = eigh(N.T @ A.toarray() @ N)
    pick = np.sort(np.argsort(np.abs(vals - shift))[:k])
    return vals[pick], N @ vecs[:, pick]
