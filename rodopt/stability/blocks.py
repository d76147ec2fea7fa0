"""A symmetric block tridiagonal matrix (3 x 3 blocks, one per free node) factored by cyclic
reduction: its inertia and solves in O(n) vectorised numpy, no sparse factorisation.

One level eliminates the even-numbered nodes, which are coupled only to their odd neighbours:
with M = [[M_ee, M_eo], [M_oe, M_oo]] (M_ee block diagonal),

    inertia(M) = inertia(M_ee) + inertia(M_oo - M_oe M_ee^-1 M_eo)     (Haynsworth)

and the Schur complement is again block tridiagonal, on the odd nodes: log2(n) levels, each a
few batched 3 x 3 products. No pivoting, as in the natural-order LDL^T this replaces: each
diagonal block's inertia is the sign pattern of its leading principal minors (the scalar
pivots of its own LDL^T, Sylvester's law), and an exactly zero or non-finite pivot raises
InertiaError (the caller nudges the shift). The same levels solve M x = b for many right-hand
sides (shift-invert Lanczos, the Schur complement of the constraint rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class PivotError(ArithmeticError):
    """A pivot of the reduction vanished or is not finite."""


def _adjugate(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The adjugates and determinants of symmetric 3 x 3 blocks (their upper triangles read),
    by cofactors of the first row. The adjugate's last entry and the determinant are the
    second and third leading principal minors: one set of products gives a block's inertia and
    its inverse."""
    a, b, c = D[:, 0, 0], D[:, 0, 1], D[:, 0, 2]
    e, f, i = D[:, 1, 1], D[:, 1, 2], D[:, 2, 2]
    A = e * i - f * f
    B = c * f - b * i
    C = b * f - c * e
    out = np.empty_like(D)
    out[:, 0, 0] = A
    out[:, 0, 1] = out[:, 1, 0] = B
    out[:, 0, 2] = out[:, 2, 0] = C
    out[:, 1, 1] = a * i - c * c
    out[:, 1, 2] = out[:, 2, 1] = b * c - a * f
    out[:, 2, 2] = a * e - b * b
    return out, a * A + b * B + c * C


def _pivot_blocks(D: np.ndarray) -> tuple[int, np.ndarray]:
    """Negative eigenvalues of the symmetric 3 x 3 blocks D (k, 3, 3) together, and their
    inverses (by their adjugates). The count is the sign changes in (1, M1, M2, M3), the
    leading principal minors: the signs of the pivots of an unpivoted LDL^T of each block; a
    zero or non-finite one raises PivotError before anything is divided by it."""
    adjugate, det = _adjugate(D)
    if len(D):
        pivots = np.stack([D[:, 0, 0], adjugate[:, 2, 2], det])
        if not np.all(np.isfinite(pivots)) or np.any(pivots == 0):
            raise PivotError("zero pivot")
        s = np.sign(pivots)
        negative = int(np.count_nonzero(s[0] < 0) + np.count_nonzero(s[1] != s[0]) + np.count_nonzero(s[2] != s[1]))
    else:
        negative = 0
    return negative, adjugate / det[:, None, None]


@dataclass
class _Level:
    Dinv: np.ndarray  # inverses of the eliminated (even) nodes' pivots
    left: np.ndarray  # M[e, e-1] for each eliminated node e >= 1 (its odd left neighbour)
    right: np.ndarray  # M[e, e+1] for each eliminated node e with a right neighbour
    n: int


class BlockTridiagonal:
    """M = tridiag(U^T, D, U) - shift I, factored by cyclic reduction.

    D: (n, 3, 3) symmetric diagonal blocks, U: (n-1, 3, 3) with U[k] = M[k, k+1]."""

    def __init__(self, D: np.ndarray, U: np.ndarray, shift: float = 0.0):
        D = np.array(D, float)
        if shift:
            D -= shift * np.eye(3)
        U = np.asarray(U, float)
        self.size = 3 * len(D)
        self.negative = 0
        self.levels: list[_Level] = []
        while len(D) > 1:
            n = len(D)
            De = D[0::2]
            negative, Dinv = _pivot_blocks(De)
            self.negative += negative
            # node e = 2j: left block M[e, e-1] = U[e-1]^T (e >= 2), right M[e, e+1] = U[e]
            right = U[0::2]  # (number of even nodes with e+1 < n)
            left = U[1::2].transpose(0, 2, 1)  # e = 2, 4, ...: U[e-1] with e-1 odd
            # odd node o = 2j+1: neighbours e = o-1 (always) and o+1 (if < n)
            Do = D[1::2].copy()
            no = len(Do)
            Rl = right[:no]  # M[o-1, o] = U[o-1]: the right block of its left even neighbour
            Do -= Rl.transpose(0, 2, 1) @ Dinv[:no] @ Rl
            nl = len(left)  # odd nodes with an even right neighbour: o = 1, 3, ..., 2 nl - 1
            Lr = left[:nl]  # M[o+1, o] = U[o]^T
            Do[:nl] -= Lr.transpose(0, 2, 1) @ Dinv[1:nl + 1] @ Lr
            # coupling of o to o+2 through e = o+1: -M[o, e] Dinv_e M[e, o+2]
            Unew = -(left[:no - 1].transpose(0, 2, 1) @ Dinv[1:no] @ right[1:no])
            self.levels.append(_Level(Dinv=Dinv, left=left, right=right, n=n))
            D, U = Do, Unew
        negative, self.last = _pivot_blocks(D)
        self.negative += negative

    def solve(self, b: np.ndarray) -> np.ndarray:
        """M^-1 b for b of shape (3n,) or (3n, r)."""
        vector = b.ndim == 1
        B = np.asarray(b, float).reshape(self.size // 3, 3, -1)
        kept = []
        for lv in self.levels:
            Be, Bo = B[0::2], B[1::2].copy()
            no, nl = len(Bo), len(lv.left)
            y = lv.Dinv @ Be  # M_ee^-1 b_e
            Bo -= lv.right[:no].transpose(0, 2, 1) @ y[:no]
            Bo[:nl] -= lv.left.transpose(0, 2, 1) @ y[1:nl + 1]
            kept.append(Be)
            B = Bo
        X = self.last @ B
        for lv, Be in zip(reversed(self.levels), reversed(kept)):
            Xo = X
            no, nl = len(Xo), len(lv.left)
            rhs = Be.copy()
            rhs[:no] -= lv.right[:no] @ Xo
            rhs[1:nl + 1] -= lv.left @ Xo[:nl]
            Xe = lv.Dinv @ rhs
            X = np.empty((lv.n, 3, Xe.shape[2]))
            X[0::2], X[1::2] = Xe, Xo
        X = X.reshape(self.size, -1)
        return X[:, 0] if vector else X
