"""The KKT system of the discrete energy solved in O(N): banded LU with a few dense borders.

Ordered node by node, the unknowns of every free node (dq_k, 4, and the multiplier of its
unit norm, 1) couple only to the neighbouring nodes' (every term of (7.137) lives on one
element): the matrix is banded with half-bandwidth 8. What does not fit the band is a few
dense border rows and columns: the chord rows (7.140-7.141, every node's tangent), the
position gauge, and the Newton step's gauges of the free symmetries. With B the banded part
and E the border,
    [[B, E], [E^T, 0]] [z; t] = [r; s]:   B [Y_r, Y_E] = [r, E]  (one LU, k + 1 right-hand sides),
    t = (E^T Y_E)^-1 (E^T Y_r - s),       z = Y_r - Y_E t,
which costs one banded LU (LAPACK dgbsv) and a k x k solve.

A free symmetry (a spin, a rigid rotation, the counter-spin about a common clamp axis)
leaves B singular along its orbit. Its gauge row e.dz = s is then taken local (e nonzero at
one node), and rho e e^T is added to B with rho e s to r: the solution is unchanged
(e.z = s), and B + rho e e^T is regular. A singular B that no local gauge cures (a dense
position gauge) shows as a failed LU or a residual that iterative refinement cannot reduce:
the caller then factorises the whole matrix (``BandedSingular``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.linalg import lapack

KL = KU = 8  # half-bandwidths of the node ordering [dq_k (4), dmu_k]


class BandedSingular(RuntimeError):
    """The banded part is singular (or too ill-conditioned for the bordered solve)."""


def _band_index() -> np.ndarray:
    """For column b of a node's five (b = 0..4) and band row t (0..2 KL + KU): where the entry
    comes from in the node's source row [D_k (16), 2 q_k (4), U_k-1 (16), U_k (16), 0]."""
    d = KL + KU
    idx = np.full((5, 2 * KL + KU + 1), 52)
    for b in range(5):
        for a in range(5):
            if a < 4 and b < 4:
                idx[b, d + a - b] = 4 * a + b  # D_k[a, b]
            elif a < 4:
                idx[b, d + a - b] = 16 + a  # row 5k + a, column 5k + 4: 2 q_k[a]
            elif b < 4:
                idx[b, d + a - b] = 16 + b  # row 5k + 4, column 5k + b
        if b < 4:
            for a in range(4):
                idx[b, d + a - 5 - b] = 20 + 4 * a + b  # row 5(k-1) + a: U_k-1[a, b]
                idx[b, d + 5 + a - b] = 36 + 4 * b + a  # row 5(k+1) + a: U_k[b, a]
    return idx


_BAND_INDEX = _band_index()


def band_storage(D: np.ndarray, U: np.ndarray, n2q: np.ndarray) -> np.ndarray:
    """LAPACK's gbsv storage (2 KL + KU + 1, 5 nf), Fortran order, of the band: diagonal node
    blocks [[D_k, 2 q_k], [2 q_k^T, 0]] and the coupling blocks U_k (node k to k + 1) and U_k^T.
    Entry (i, j) sits at row KL + KU + i - j of column j; the five columns of a node are one
    gather from its source row (``_band_index``), written contiguously."""
    nf = len(D)
    src = _work("source", (nf, 53))
    src[:, 52] = 0.0
    src[:, :16] = D.reshape(nf, 16)
    src[:, 16:20] = n2q
    if nf > 1:
        src[1:, 20:36] = U.reshape(nf - 1, 16)
        src[:-1, 36:52] = U.reshape(nf - 1, 16)
    if nf == 1:
        src[:, 20:52] = 0.0
    else:
        src[0, 20:36] = 0.0
        src[-1, 36:52] = 0.0
    out = _work("band", (nf, 5 * (2 * KL + KU + 1)))
    np.take(src, _BAND_INDEX.ravel(), axis=1, out=out, mode="clip")  # "raise" buffers the output
    return out.reshape(5 * nf, 2 * KL + KU + 1).T


_WORK: dict = {}


def _work(name: str, shape: tuple[int, int]) -> np.ndarray:
    """A kept array of this shape (its previous contents): a fresh 100 MB array each Newton
    step costs its page faults, more than the factorisation at 10^5 elements."""
    a = _WORK.get(name)
    if a is None or a.shape != shape:
        a = _WORK[name] = np.empty(shape)
    return a


def matvec(D: np.ndarray, U: np.ndarray, n2q: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The band times z (5 nf,), in the node ordering."""
    nf = len(D)
    Z = z.reshape(nf, 5)
    dq, dmu = Z[:, :4], Z[:, 4]
    out = np.empty_like(Z)
    out[:, :4] = (D @ dq[:, :, None])[:, :, 0] + n2q * dmu[:, None]
    if nf > 1:
        out[:-1, :4] += (U @ dq[1:, :, None])[:, :, 0]
        out[1:, :4] += (dq[:-1, None, :] @ U)[:, 0, :]
    out[:, 4] = np.sum(n2q * dq, 1)
    return out.ravel()


def bordered_solve(D: np.ndarray, U: np.ndarray, n2q: np.ndarray, E: np.ndarray, r: np.ndarray, s: np.ndarray, *,
                   local: list[tuple[int, int]] = (), deflate: list[tuple[int, int]] = (), refine: int = 3,
                   rtol: float = 1e-10, gbtrs: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Solve [[B, E], [E^T, 0]] [z; t] = [r; s] (module doc). B: the band of (D, U, n2q) (node
    ordering, 5 nf); E (5 nf, k): dense border columns in the node ordering. ``local`` lists
    (column, node) of the border rows nonzero at one node only (gauge rows: rho e e^T goes into
    the band, rho e s into r); ``deflate`` lists (column, node) of extra columns e, nonzero at
    one node, that are no rows of the system: the band gets rho e e^T and the column the corner
    1/rho, [[B + rho e e^T, e], [e^T, 1/rho]] [z; tau] = [r; 0] being B z = r again (tau = -rho
    e.z); their t is 0 on return. Where a symmetry that a dense row gauges leaves B singular,
    e is that symmetry's direction at one node. Raises BandedSingular where the banded LU fails
    or the residual after ``refine`` steps of iterative refinement stays above 1e-8 of the
    right-hand side. ``gbtrs``: a replacement of LAPACK's dgbtrs (the same arguments; the
    generated library's loops, rodopt.variational.compiled_elements)."""
    D = np.array(D, float) if (local or deflate) else np.asarray(D, float)
    r = np.array(r, float)
    s = np.array(s, float)
    k = E.shape[1]
    C = np.zeros(k)
    scale = max(float(np.max(np.abs(D))) if D.size else 1.0, 1e-300)
    for j, node in list(local) + list(deflate):
        e = E[5 * node:5 * node + 4, j]
        rho = scale / float(e @ e)
        D[node] += rho * np.outer(e, e)
        if (j, node) in local:
            r[5 * node:5 * node + 4] += rho * e * s[j]
        else:
            C[j], s[j] = 1.0 / rho, 0.0
    ab = band_storage(D, U, n2q)
    lu, piv, info = lapack.dgbtrf(ab, KL, KU, overwrite_ab=1)
    del ab
    if info != 0:
        raise BandedSingular(f"banded LU: a zero pivot (dgbtrf info {info})")

    trs = gbtrs or lapack.dgbtrs

    def band_solve(b):
        y, inf = trs(lu, KL, KU, b, piv)
        if inf != 0:  # pragma: no cover - only for malformed arguments
            raise BandedSingular(f"banded solve: dgbtrs info {inf}")
        return y

    rhs = np.empty((len(r), k + 1), order="C" if gbtrs else "F")  # r and the border: one pass over the factors
    rhs[:, 0] = r
    rhs[:, 1:] = E
    Y = band_solve(rhs)
    del rhs
    YE = Y[:, 1:]
    S = E.T @ YE - np.diag(C)
    if not np.all(np.isfinite(S)):
        raise BandedSingular("banded LU: the border's Schur complement is not finite")

    def finish(yr, s_):
        if not k:
            return yr, np.zeros(0)
        t_ = np.linalg.solve(S, E.T @ yr - s_)
        return yr - YE @ t_, t_

    size = max(float(np.max(np.abs(r))) if r.size else 0.0, float(np.max(np.abs(s))) if s.size else 0.0, 1e-300)
    try:
        z, t = finish(Y[:, 0], s)
        for i in range(refine + 1):
            rr = r - matvec(D, U, n2q, z) - E @ t
            rs = s - E.T @ z - C * t
            err = max(float(np.max(np.abs(rr))) if rr.size else 0.0, float(np.max(np.abs(rs))) if rs.size else 0.0)
            if not err > rtol * size or i == refine:  # met (or NaN: refused below), or no refinement left
                break
            dz, dt = finish(band_solve(rr), rs)
            z, t = z + dz, t + dt
    except np.linalg.LinAlgError as e:
        raise BandedSingular(f"the border's Schur complement is singular ({e})") from None
    if not np.isfinite(err) or err > 1e-8 * size:
        raise BandedSingular(f"the bordered banded solve leaves a residual {err:.2e} of {size:.2e}")
    for j, _ in deflate:
        t[j] = 0.0
    return z, t


def release() -> None:
    """Drop the kept work arrays (after a solve: they are the size of the finest mesh)."""
    _WORK.clear()
