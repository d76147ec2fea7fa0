"""The second variation of the discrete energy on the tangent space of its constraints.

At a constrained critical point (x, lam) the second variation is the Hessian of the
Lagrangian L = f + lam.g restricted to {dx : J dx = 0}; it includes the 2 mu_k I blocks of the
unit-norm constraints, which the energy Hessian alone would miss. The norm rows are
eliminated node by node: {B1 q_k, B2 q_k, B3 q_k} is an orthonormal basis of the tangent
space of |q_k| = 1 (THEORY.md, 7.134), and dq_k = 1/2 sum_i theta_ki B_i q_k is the small
body rotation theta_k of the frame at node k (q * exp(theta/2)). In the lumped metric
sum_k w_k |theta_k|^2 ~ int |theta|^2 ds (w_k the trapezoid weights), the eigenvalues are
those of the Jacobi operator of the continuous second variation, in units of K/L^2, and do
not depend on the mesh but for O(h^2). What remains are a few dense rows (the chord
components held at both ends) and the symmetry directions, handled by bordering.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..geometry import quaternion as quat
from ..variational.nlp import Layout, Problem
from ..variational.sparsity import patterns, triplet_pattern


class ReducedHessian:
    """A (n x n, n = 3 free nodes) and the physical constraint rows C (m x n), in the
    coordinates theta~ = W^1/2 theta; ``basis`` maps theta~ to dx (the NLP variables).

    Assembled from the Hessian's node blocks (``reduced_from_blocks``, ``reduced_hessian``'s block
    path), ``blocks`` holds A's 3 x 3 node blocks (diagonal (nf, 3, 3), node k to k + 1 (nf - 1, 3, 3))
    and the sparse A and basis are built where first read (``block_tridiagonal``, ``_basis_matrix``):
    a planar label reads only the blocks. ``weights``: the lumped metric weight w_k of each free
    node; ``q``: the free nodes' frames (nf, 4), normalised."""

    def __init__(self, A: sp.csc_matrix | None = None, C: np.ndarray | None = None, basis: sp.csr_matrix | None = None,
                 weights: np.ndarray | None = None, q: np.ndarray | None = None, *,
                 blocks: tuple[np.ndarray, np.ndarray] | None = None, Sb: np.ndarray | None = None,
                 cache: dict | None = None):
        if A is None and blocks is None:
            raise ValueError("a ReducedHessian needs A or its node blocks")
        self._A, self._basis = A, basis
        self.C, self.weights, self.q = C, weights, q
        self.blocks = blocks
        self._Sb, self._cache = Sb, cache
        self._scale: float | None = None  # a label asks for it several times; A does not change

    @property
    def A(self) -> sp.csc_matrix:
        """The second variation on the tangent space, CSC (from the node blocks where first read)."""
        if self._A is None:
            self._A = block_tridiagonal(*self.blocks, self._patterns())
        return self._A

    @property
    def basis(self) -> sp.csr_matrix | None:
        """theta~ -> dx (4 nf x 3 nf), CSR (from the scaled node bases where first read)."""
        if self._basis is None and self._Sb is not None:
            self._basis = _basis_matrix(self._Sb, self._patterns())
        return self._basis

    def _patterns(self) -> dict:
        if self._cache is None:
            self._cache = {}
        return self._cache

    def __getstate__(self) -> dict:
        # pickled (a batch's results) with A and the basis built, without the shared pattern cache
        _ = self.A, self.basis
        return {**self.__dict__, "_cache": None}

    @property
    def size(self) -> int:
        """The number of unknowns of the reduced Hessian (A's order)."""
        return 3 * len(self.blocks[0]) if self._A is None else self._A.shape[0]

    def scale(self) -> float:
        """max |A_ij| row sum: bounds the spectrum, sets the roundoff level of eigenvalues."""
        kept = self._scale
        if kept is None:
            blocks = self.node_blocks()
            if blocks is not None:
                kept = _block_row_sum(*blocks)
            else:
                kept = float(abs(self.A).sum(axis=1).max()) if self.size else 0.0
            self._scale = kept
        return kept

    def node_blocks(self) -> tuple[np.ndarray, np.ndarray] | None:
        """A's 3 x 3 node blocks (diagonal, node k to k + 1), where A was assembled from them (here
        or by ``block_tridiagonal``, which keeps them on A); None where A carries none."""
        if self.blocks is not None:
            return self.blocks
        return getattr(self._A, "_node_blocks", None)


def _block_row_sum(Ad: np.ndarray, Au: np.ndarray) -> float:
    """max |A_ij| row sum of the block tridiagonal A from its node blocks, each row summed in
    the order of its columns (the blocks below, on and above the diagonal) as the sparse row
    sum is: the same number to the last bit, without the sparse |A| and its row sums."""
    nf = len(Ad)
    rows = np.zeros((nf, 3, 9))
    rows[1:, :, 0:3] = np.abs(Au).transpose(0, 2, 1)
    rows[:, :, 3:6] = np.abs(Ad)
    rows[:-1, :, 6:9] = np.abs(Au)
    total = rows[..., 0].copy()
    for c in range(1, 9):
        total += rows[..., c]
    return float(np.max(total))


def node_weights(h: np.ndarray) -> np.ndarray:
    """Trapezoid weights of the mesh nodes: int f ds ~ sum_k w_k f_k."""
    w = np.zeros(len(h) + 1)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def _block_slots(rows: np.ndarray, cols: np.ndarray):
    """Where each nonzero of the upper Hessian goes among the 4x4 node blocks: (diagonal
    entries' node, row, column), (off-diagonal entries' node, row, column); None where the
    pattern is not block tridiagonal in the nodes (then the general sparse path is taken)."""
    br, bc = rows // 4, cols // 4
    if np.any(rows > cols) or np.any(bc - br > 1):
        return None
    diag, off = bc == br, bc == br + 1
    return (np.flatnonzero(diag), br[diag], rows[diag] % 4, cols[diag] % 4,
            np.flatnonzero(off), br[off], rows[off] % 4, cols[off] % 4)


def _tridiagonal_pattern(nf: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices and indptr of a block tridiagonal matrix of 3x3 blocks, every block entry
    stored, by arithmetic: column 3k+j holds rows 3(k-1) ... 3(k+1)+2, in order (the rows of
    the node blocks k-1, k and k+1 that exist)."""
    rows = (3 * np.arange(-1, nf - 1, dtype=np.int32)[:, None, None] + np.arange(9, dtype=np.int32)[None, None, :])
    rows = np.broadcast_to(rows, (nf, 3, 9))
    lengths = np.full((nf, 3), 9, dtype=np.int32)
    lengths[0] -= 3
    lengths[-1] -= 3
    indptr = np.zeros(3 * nf + 1, dtype=np.int32)
    np.cumsum(lengths.ravel(), out=indptr[1:])
    return _column_entries(rows, nf), indptr


def _column_entries(full: np.ndarray, nf: int) -> np.ndarray:
    """The stored entries of ``full`` (nf, 3, 9): block column k, its column j, the 9 rows
    3(k-1) ... 3(k+1)+2, without the rows outside the matrix (before node 0, after node nf-1)."""
    if nf == 1:
        return np.ascontiguousarray(full[0, :, 3:6]).ravel()
    return np.concatenate([full[0, :, 3:].ravel(), full[1:-1].ravel(), full[-1, :, :6].ravel()])


def block_tridiagonal(Ad: np.ndarray, Au: np.ndarray, cache: dict) -> sp.csc_matrix:
    """The symmetric block tridiagonal matrix with diagonal blocks Ad (nf, 3, 3) and upper
    blocks Au (nf-1, 3, 3), Au[k] coupling node k to k+1, in CSC (every block entry stored,
    ``cache`` keeps the pattern by size). Its upper band (LAPACK's symmetric band storage,
    rodopt.stability.inertia.upper_band) and node blocks are attached, so the inertia count and
    the shift-invert factorisation read them without unpacking the sparse matrix."""
    nf = len(Ad)
    key = ("tridiagonal", nf)
    if key not in cache:
        cache[key] = _tridiagonal_pattern(nf)
    indices, indptr = cache[key]
    # [k, j, 2 + t]: column 3k+j's rows 3(k-1) + t, t < 9 (node k-1, k, k+1), after two zeros
    padded = np.zeros((nf, 3, 11))
    padded[1:, :, 2:5] = Au.transpose(0, 2, 1)  # A[3(k-1)+i, 3k+j] = Au[k-1][i, j]
    padded[:, :, 5:8] = Ad.transpose(0, 2, 1)
    padded[:-1, :, 8:11] = Au  # A[3(k+1)+i, 3k+j] = Au[k][j, i]
    A = sp.csc_matrix((_column_entries(padded[:, :, 2:], nf), indices, indptr), shape=(3 * nf, 3 * nf))
    A.has_sorted_indices = True
    if nf > 1:  # one node: its 3x3 block's own band, from the matrix (inertia.upper_band)
        A._upper_band = _band_of(padded)
        A._node_blocks = (Ad, Au)
    return A


def _band_of(padded: np.ndarray) -> np.ndarray:
    """The upper band of width 5 (ab[5 + r - c, c] = A[r, c], LAPACK's symmetric band storage)
    from the padded block columns of ``block_tridiagonal``: row r = c - 5 + d of column c = 3k+j
    is row t = d + j - 2 of its block column, padded[k, j, d + j]."""
    nf = len(padded)
    band = np.empty((nf, 3, 6))
    for j in range(3):
        band[:, j, :] = padded[:, j, j:j + 6]
    return np.ascontiguousarray(band.reshape(3 * nf, 6).T)


def _scaled_basis(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(nf, 4, 3): the columns B_i q_k / (2 sqrt(w_k)), dx_k = S_k theta~_k."""
    return np.einsum("ijl,kl->kji", quat.B, q) * (0.5 / np.sqrt(w))[:, None, None]


def reduced_hessian(problem: Problem, x: np.ndarray, p: np.ndarray, lam_g: np.ndarray) -> ReducedHessian:
    """The second variation at a converged point (x, lam_g) of ``problem`` with parameters p.

    The Hessian of the Lagrangian couples neighbouring nodes only (every term of (7.137) and
    of the chord rows lives on one element), so A = S^T H S is assembled block by block,
    3x3 per node pair, into a pattern kept on the problem; a pattern that is not block
    tridiagonal takes the general sparse products."""
    lay: Layout = problem.layout
    cache = patterns(problem)
    q = x.reshape(-1, 4)
    q = q / quat.norms(q, keepdims=True)  # np.linalg.norm(axis=1)'s numbers without its dispatch
    nf = len(q)
    h = np.asarray(p[problem.params.offsets["h"]])
    w = node_weights(h)[lay.free_nodes]
    if hasattr(problem, "hessian_blocks"):
        # a numpy problem (rodopt.variational.numeric) has the node blocks and the chord rows'
        # node gradients at the point already: no triplets to scatter back, no second chord Jacobian
        pt = problem.point(x, p)
        D, U = problem.hessian_blocks(pt, np.asarray(lam_g, float).ravel())
        Jc = pt["Jt"][:len(lay.chord)]
        return _from_blocks(D, U, Jc, q, w, cache)
    Hc = problem.derivatives["hess_lag"](x, p, 1.0, lam_g)
    rows, cols = triplet_pattern(Hc, cache, "hess")
    if "hess_slots" not in cache:
        cache["hess_slots"] = _block_slots(rows, cols)
    slots = cache["hess_slots"]
    if slots is None:
        Sb = _scaled_basis(q, w)
        basis = _basis_matrix(Sb, cache)
        H_upper = sp.csc_matrix((np.asarray(Hc.nonzeros(), float), (rows, cols)), shape=Hc.shape)
        H = (H_upper + H_upper.T - sp.diags(H_upper.diagonal())).tocsc()
        A = (basis.T @ H @ basis).tocsc()
        A = 0.5 * (A + A.T)
    else:
        v = np.asarray(Hc.nonzeros(), float)
        di, dk, da, db, oi, ok, oa, ob = slots
        D = np.zeros((nf, 4, 4))
        D[dk, da, db] = v[di]
        D[dk, db, da] = v[di]
        U = np.zeros((max(nf - 1, 0), 4, 4))
        U[ok, oa, ob] = v[oi]
        red = _from_blocks(D, U, np.zeros((0, nf, 4)), q, w, cache)
        if lay.chord:
            red.C = chord_rows(problem, x, p, red._Sb)
        return red
    if lay.chord:
        C = chord_rows(problem, x, p, Sb)
    else:
        C = np.zeros((0, A.shape[0]))
    return ReducedHessian(A=A, C=C, basis=basis, weights=w, q=q)


def chord_rows(problem: Problem, x: np.ndarray, p: np.ndarray, Sb: np.ndarray) -> np.ndarray:
    """The held chord rows (sum_k T_k)_j, T_k = h d3(qm)/|qm|^2 (7.137), differentiated at the
    free nodes in numpy (rodopt.planar.spatial.chord_jacobian; the constraint Jacobian of the
    NLP holds them among 10^5 unit-norm rows), in the theta~ coordinates: (r, 3 nf)."""
    from ..planar.spatial import chord_jacobian

    lay: Layout = problem.layout
    off = problem.params.offsets
    parts = [np.asarray(p[off["q_start"]], float).reshape(1, 4)] if lay.clamp_start else []
    parts.append(np.asarray(x, float).reshape(-1, 4))
    if lay.clamp_end:
        parts.append(np.asarray(p[off["q_end"]], float).reshape(1, 4))
    nodes = np.vstack(parts)
    Jc = chord_jacobian(nodes, np.asarray(p[off["h"]], float).ravel(), lay.chord)[:, list(lay.free_nodes)]
    return np.einsum("rka,kai->rki", Jc, Sb).reshape(len(Jc), -1)


def reduced_from_blocks(D: np.ndarray, U: np.ndarray, Jc: np.ndarray, q: np.ndarray, w: np.ndarray,
                        cache: dict | None = None) -> ReducedHessian:
    """The second variation from the Hessian's node blocks (free nodes: D diagonal (nf, 4, 4),
    U coupling node k to k+1 (nf-1, 4, 4)) and the chord rows' node gradients Jc (r, nf, 4):
    A = S^T H S block by block, 3 x 3 per node pair, S_k = [B_i q_k] / (2 sqrt(w_k)); ``cache``
    keeps the sparsity patterns by size between calls."""
    q = q / quat.norms(q, keepdims=True)  # np.linalg.norm(axis=1)'s numbers without its dispatch
    return _from_blocks(np.asarray(D, float), np.asarray(U, float), Jc, q, w, {} if cache is None else cache)


def _from_blocks(D: np.ndarray, U: np.ndarray, Jc: np.ndarray, q: np.ndarray, w: np.ndarray, cache: dict
                 ) -> ReducedHessian:
    """The ReducedHessian with A = S^T H S assembled 3x3 block by block from the Hessian's node
    blocks (D diagonal, U coupling node k to k+1) and C = Jc S (Jc the chord rows' node gradients,
    (r, nf, 4)); the sparse A (a block tridiagonal pattern kept in ``cache``) and basis are built
    where first read, but for one node (no blocks kept)."""
    nf = len(q)
    Sb = _scaled_basis(q, w)
    St = Sb.transpose(0, 2, 1)
    Ad = St @ D @ Sb
    Ad = 0.5 * (Ad + Ad.transpose(0, 2, 1))  # symmetric to rounding: exactly, for the factorisations
    Au = St[:-1] @ U @ Sb[1:]
    C = np.einsum("rka,kai->rki", Jc, Sb).reshape(len(Jc), 3 * nf) if len(Jc) else np.zeros((0, 3 * nf))
    if nf > 1:
        return ReducedHessian(C=C, weights=w, q=q, blocks=(Ad, Au), Sb=Sb, cache=cache)
    return ReducedHessian(A=block_tridiagonal(Ad, Au, cache), C=C, basis=_basis_matrix(Sb, cache), weights=w, q=q, Sb=Sb)


def _basis_matrix(Sb: np.ndarray, cache: dict) -> sp.csr_matrix:
    """Block diagonal (4 nf x 3 nf) CSR of the scaled basis: row 4k+a holds S_k[a, :]."""
    nf = len(Sb)
    key = ("basis", nf)
    if key not in cache:
        cols = (3 * np.arange(nf)[:, None, None] + np.arange(3)[None, None, :]).repeat(4, axis=1).ravel()
        cache[key] = (cols.astype(np.int32), np.arange(0, 12 * nf + 1, 3, dtype=np.int32))
    indices, indptr = cache[key]
    return sp.csr_matrix((Sb.ravel(), indices, indptr), shape=(4 * nf, 3 * nf))
