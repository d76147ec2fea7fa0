"""The KKT system of the discrete energy solved in O(N): banded LU with a few dense borders.

Ordered node by node, the unknowns of every free node (dq_k, 4, and the multiplier of its
unit norm, 1) couple only to the neighbouring nodes' (every term of (7.137) lives on one
element): the matrix B is banded (half-bandwidth 8 in that order). It is factorised through
each node's tangent space (``TangentBand``: 3 unknowns a node, half-bandwidth 5, the unit
norm's multiplier back by projection). What does not fit the band is a few dense border rows
and columns: the chord rows (7.140-7.141, every node's tangent), the position gauge, and the
Newton step's gauges of the free symmetries. With E the border,
    [[B, E], [E^T, 0]] [z; t] = [r; s]:   B [Y_r, Y_E] = [r, E]  (one LU, k + 1 right-hand sides),
    t = (E^T Y_E)^-1 (E^T Y_r - s),       z = Y_r - Y_E t,
which costs one factorisation of B (a block LDL^T of its tangent blocks, or LAPACK's banded
LU where the LDL^T's pivots grow) and a k x k solve, then iterative refinement on the whole
system while it halves the residual and the residual is above what the caller needs.

A free symmetry (a spin, a rigid rotation, the counter-spin about a common clamp axis)
leaves B singular along its orbit. Its gauge row e.dz = s is then taken local (e nonzero at
one node), and rho e e^T is added to B with rho e s to r: the solution is unchanged
(e.z = s), and B + rho e e^T is regular. A singular B that no local gauge cures (a dense
position gauge) shows as a failed LU or a residual that iterative refinement cannot reduce:
the caller then factorises the whole matrix (``BandedSingular``).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import lapack

from ..block_ldlt import MAX_GROWTH
from ..geometry import quaternion as quat

if TYPE_CHECKING:
    from .compiled_elements import CompiledElements

KL = KU = 5  # half-bandwidths of the tangent ordering [theta_k (3)]: node blocks 3 x 3, neighbours only


class BandedSingular(RuntimeError):
    """The banded part is singular (or too ill-conditioned for the bordered solve)."""


class TangentBand:
    """B (the band of (D, U, n2q), node ordering [dq_k (4), dmu_k]) factorised through each
    node's tangent space. With T_k = [B_1 q_k, B_2 q_k, B_3 q_k] / |q_k| (7.134: orthonormal, and
    orthogonal to q_k), a node's rows of B z = b are its four q-rows (H dq)_k + n2q_k dmu_k = bq_k
    and its norm row n2q_k.dq_k = bmu_k. Put dq_k = T_k theta_k + w_k with w_k = n2q_k bmu_k /
    |n2q_k|^2 (the norm row then holds whatever theta is); the q-rows along T_k are
        (T^T H T) theta = T^T (bq - H w)          (3 unknowns a node: half-bandwidth 5),
    and along n2q_k they give dmu_k = n2q_k.(bq - H dq)_k / |n2q_k|^2. The same solution as B's
    LU (B is regular exactly where T^T H T is), with the band of 3 nf columns and 16 rows in
    place of 5 nf and 25: a quarter of the factorisation's work and 0.4 of its memory. With the
    generated library, T^T H T is first factored as L Delta L^T in the node order, as its blocks
    are made (rodopt.block_ldlt: no band stored, 18 numbers a node); where its pivots grow beyond
    block_ldlt.MAX_GROWTH (a near-singular leading block) or one vanishes, the band's LU
    (dgbtrf, with row interchanges) is taken. The factors live in the kept work arrays of their
    size (``_work``): one factorisation of a size at a time in a thread (a newer one overwrites
    them)."""

    def __init__(self, D: np.ndarray, U: np.ndarray, n2q: np.ndarray, compiled: CompiledElements | None = None):
        nf = len(D)
        self.D, self.U = np.ascontiguousarray(D, float), np.ascontiguousarray(U, float)
        self.n2q, self.nf, self.compiled = np.ascontiguousarray(n2q, float), nf, compiled
        self.lu, self.growth = None, None  # growth: the block LDL^T's, where it is the factorisation
        if compiled is not None:
            # first the block L Delta L^T in the natural order (rodopt.block_ldlt: 18 numbers a node and one
            # pass, no band stored); where its pivots grow, the band's LU, whose row interchanges bound them
            Sinv, W = _work("sinv", (nf, 3, 3)), _work("w", (max(nf - 1, 1), 3, 3))
            got = compiled.tangent_ldl(self.D, self.U, self.n2q, Sinv, W)
            if isinstance(got, str) and got.startswith("a zero row"):
                raise BandedSingular(got)
            if not isinstance(got, str) and got[2] <= MAX_GROWTH:
                self.T, self.aux, self.growth = got
                self.Sinv, self.W = Sinv, W
                return
            ab = _work("band", (nf, 3, 2 * KL + KU + 1))
            got = compiled.tangent_band(self.D, self.U, self.n2q, ab)
            if got is None:
                raise BandedSingular("a zero row of the unit norms (q_k = 0)")
            self.T, self.aux = got
            ab = ab.reshape(3 * nf, 2 * KL + KU + 1).T
        else:
            self.norm2 = np.einsum("ka,ka->k", n2q, n2q)
            if not np.all(self.norm2 > 0):
                raise BandedSingular("a zero row of the unit norms (q_k = 0)")
            T = self.T = (self.n2q @ _QB_T).reshape(nf, 4, 3)  # [B_1 q, B_2 q, B_3 q] / |q| by one matrix product
            T /= np.sqrt(self.norm2)[:, None, None]
            self.Tt = T.transpose(0, 2, 1)
            ab = tangent_band_storage(self.Tt @ self.D @ T, self.Tt[:-1] @ self.U @ T[1:])
        self.lu, self.piv, info = lapack.dgbtrf(ab, KL, KU, overwrite_ab=1)
        if info != 0:
            raise BandedSingular(f"banded LU: a zero pivot (dgbtrf info {info})")

    def hq(self, W: np.ndarray) -> np.ndarray:
        """The q-rows of the band's Hessian part times W (nf, 4, m)."""
        out = self.D @ W
        if self.nf > 1:
            out[:-1] += self.U @ W[1:]
            out[1:] += self.U.transpose(0, 2, 1) @ W[:-1]
        return out

    def solve(self, b: np.ndarray, *, overwrite_b: bool = False) -> np.ndarray:
        """B^-1 b for b (5 nf,) or (5 nf, m) (in b itself, where it can, with ``overwrite_b``)."""
        if self.lu is None:
            return self.compiled.tangent_solve_ldl(self.n2q, self.T, self.aux, self.Sinv, self.W, b, overwrite_b=overwrite_b)
        if self.compiled is not None:
            try:
                return self.compiled.tangent_solve(self.n2q, self.T, self.aux, self.lu, self.piv, b, overwrite_b=overwrite_b)
            except RuntimeError as e:  # pragma: no cover - a zero pivot dgbtrf let through
                raise BandedSingular(str(e)) from None
        nf = self.nf
        m = 1 if b.ndim == 1 else b.shape[1]
        bn = b.reshape(nf, 5, m)
        bq = bn[:, :4]
        W = self.n2q[:, :, None] * (bn[:, 4] / self.norm2[:, None])[:, None, :]
        y = self.Tt @ (bq - self.hq(W))
        theta, info = lapack.dgbtrs(self.lu, KL, KU, y.reshape(3 * nf, m), self.piv)
        if info != 0:  # pragma: no cover - only for malformed arguments
            raise BandedSingular(f"banded solve: dgbtrs info {info}")
        out = np.empty((nf, 5, m))
        dq = out[:, :4]
        np.matmul(self.T, np.reshape(theta, (nf, 3, m)), out=dq)
        dq += W
        out[:, 4] = np.einsum("ka,kam->km", self.n2q, bq - self.hq(dq)) / self.norm2[:, None]
        return out.reshape(b.shape)


_QB_T = quat.B.transpose(2, 1, 0).reshape(4, 12)  # [l, (a, i)] = B_i[a, l]: (n2q @ _QB_T)[k, (a, i)] = (B_i n2q_k)[a]


def tangent_band_storage(Dr: np.ndarray, Ur: np.ndarray) -> np.ndarray:
    """LAPACK's gbtrf storage (2 KL + KU + 1, 3 nf), Fortran order, of the block-tridiagonal
    matrix with diagonal blocks Dr_k (3 x 3) and Ur_k (node k to k + 1) above, Ur_k^T below.
    Entry (i, j) sits at row KL + KU + i - j of column j: for column b of node k, a node's three
    rows are contiguous there (nine slice assignments). Rows 0..KL-1 are dgbtrf's workspace."""
    nf = len(Dr)
    d = KL + KU
    out = _work("band", (nf, 3, 2 * KL + KU + 1))  # = ab^T: column 3k + b is out[k, b]
    out[:, :, KL:] = 0.0
    for b in range(3):
        out[:, b, d - b:d - b + 3] = Dr[:, :, b]  # rows 3k + a
        if nf > 1:
            out[1:, b, d - 3 - b:d - b] = Ur[:, :, b]  # rows 3(k-1) + a: Ur_k-1[a, b]
            out[:-1, b, d + 3 - b:d + 6 - b] = Ur[:, b, :]  # rows 3(k+1) + a: Ur_k[b, a]
    return out.reshape(3 * nf, 2 * KL + KU + 1).T


_WORK = threading.local()  # per thread: two solves of one size in two threads would factorise into one array


def _work(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A kept array of this shape (its previous contents): a fresh 100 MB array each Newton
    step costs its page faults, more than the factorisation at 10^5 elements. Kept per thread."""
    kept = _WORK.__dict__
    a = kept.get(name)
    if a is None or a.shape != shape:
        a = kept[name] = np.empty(shape)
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


def residual(D: np.ndarray, U: np.ndarray, n2q: np.ndarray, z: np.ndarray, r: np.ndarray, E: np.ndarray,
             t: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray, np.ndarray]:
    """The band rows' residual res = r - B z - E t of the bordered system (node ordering), max |res_i|,
    max |res_i| / (|r_i| + (|B| |z|)_i + |(E t)_i|) (its size against the scale of the rounding error of
    computing it; a zero scale with a nonzero residual: infinity), E^T z (the border rows' products) and
    |E|^T |z| (the scale of their rounding errors)."""
    Et = E @ t
    res = r - matvec(D, U, n2q, z) - Et
    scale = np.abs(r) + matvec(np.abs(D), np.abs(U), np.abs(n2q), np.abs(z)) + np.abs(Et)
    a = np.abs(res)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(a > 0, a / scale, 0.0)
    return res, float(np.max(a)) if a.size else 0.0, float(np.max(ratio)) if a.size else 0.0, E.T @ z, np.abs(E).T @ np.abs(z)


def bordered_solve(D: np.ndarray, U: np.ndarray, n2q: np.ndarray, E: np.ndarray, r: np.ndarray, s: np.ndarray, *,
                   local: list[tuple[int, int]] = (), deflate: list[tuple[int, int]] = (), refine: int = 3,
                   rtol: float = 1e-10, atol: float = 0.0, compiled: CompiledElements | None = None,
                   overwrite_D: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Solve [[B, E], [E^T, 0]] [z; t] = [r; s] (module doc). B: the band of (D, U, n2q) (node
    ordering, 5 nf); E (5 nf, k): dense border columns in the node ordering. ``local`` lists
    (column, node) of the border rows nonzero at one node only (gauge rows: rho e e^T goes into
    the band, rho e s into r); ``deflate`` lists (column, node) of extra columns e, nonzero at
    one node, that are no rows of the system: the band gets rho e e^T and the column the corner
    1/rho, [[B + rho e e^T, e], [e^T, 1/rho]] [z; tau] = [r; 0] being B z = r again (tau = -rho
    e.z); their t is 0 on return. Where a symmetry that a dense row gauges leaves B singular,
    e is that symmetry's direction at one node. Iterative refinement stops once the residual is
    below ``rtol`` of the right-hand side or below ``atol`` (absolute: the caller's own need, a
    Newton step's a fraction of its tolerance), or is rounding noise in every row. Raises
    BandedSingular where B's factorisation fails (a zero q_k, a singular band) or the residual
    after ``refine`` steps stays above 1e-8 of the right-hand side and above ``atol``.
    ``compiled``: the generated library (rodopt.variational.compiled_elements), whose loops
    reduce to the tangent band and solve with its factors; numpy does the same without it.
    ``overwrite_D``: D may be changed (the regularisations go into it in place of a copy)."""
    D = np.array(D, float) if (local or deflate) and not overwrite_D else np.asarray(D, float)
    r = np.array(r, float)
    s = np.array(s, float)
    k = E.shape[1]
    C = np.zeros(k)
    scale = max(float(max(D.max(), -D.min())) if D.size else 1.0, 1e-300)  # max |D| without a copy of D
    for j, node in list(local) + list(deflate):
        e = E[5 * node:5 * node + 4, j]
        rho = scale / float(e @ e)
        D[node] += rho * np.outer(e, e)
        if (j, node) in local:
            r[5 * node:5 * node + 4] += rho * e * s[j]
        else:
            C[j], s[j] = 1.0 / rho, 0.0
    band = TangentBand(D, U, n2q, compiled)
    rhs = np.empty((len(r), k + 1))  # r and the border: one pass over the factors
    rhs[:, 0] = r
    rhs[:, 1:] = E
    Y = band.solve(rhs, overwrite_b=True)
    G = E.T @ Y  # [E^T Y_r, E^T Y_E] in one product with Y whole (its columns are strided)
    S = G[:, 1:] - np.diag(C)
    if not np.all(np.isfinite(S)):
        raise BandedSingular("banded LU: the border's Schur complement is not finite")

    def finish(yr, s_, first=False):
        if not k:
            return yr, np.zeros(0)
        t_ = np.linalg.solve(S, (G[:, 0] if first else E.T @ yr) - s_)
        if first:  # z = Y_r - Y_E t: one product with Y
            return Y @ np.r_[1.0, -t_], t_
        yr -= Y @ np.r_[0.0, t_]
        return yr, t_

    size = max(float(np.max(np.abs(r))) if r.size else 0.0, float(np.max(np.abs(s))) if s.size else 0.0, 1e-300)
    # the computed residual of a row with n products is within gamma_(n+1) (|r| + |A| |z|) of the true one
    # (Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., (3.11), section 12.1): below that
    # it is rounding noise. A band row has 13 + k products (the border rows' scale is taken smaller still).
    gamma = rounding_gamma(14 + k)
    try:
        z, t = finish(Y[:, 0], s, first=True)
        best = None
        for i in range(refine + 1):
            rr, err, ratio, Ez, Eaz = (compiled.band_residual if compiled is not None else residual)(D, U, n2q, z, r, E, t)
            rs = s - Ez - C * t
            err = max(err, float(np.max(np.abs(rs))) if rs.size else 0.0)
            if best is not None and not err < 0.5 * best[0]:
                # no longer halving: at the rounding floor of the system (LAPACK's dgerfs stops there too);
                # the better of the two kept, the earlier one where this step's residual is NaN
                if not err < best[0]:
                    err, z, t = best
                break
            if not err > max(rtol * size, atol) or i == refine:  # met (or NaN: refused below), or no refinement left
                break
            # |E t| <= |E| |t| (and |E^T z| <= |E|^T |z|): the scale taken no larger than the bound's
            if ratio <= gamma and _border_below(Eaz, s, rs, C * t, gamma):
                break  # every row's residual within its own rounding error: a refinement step cannot tell more
            best = (err, z, t)
            dz, dt = finish(band.solve(rr, overwrite_b=True), rs)
            z, t = z + dz, t + dt
    except np.linalg.LinAlgError as e:
        raise BandedSingular(f"the border's Schur complement is singular ({e})") from None
    if not np.isfinite(err) or err > max(1e-8 * size, atol):
        raise BandedSingular(f"the bordered banded solve leaves a residual {err:.2e} of {size:.2e}")
    for j, _ in deflate:
        t[j] = 0.0
    return z, t


def rounding_gamma(n: int) -> float:
    """gamma_n = n u / (1 - n u), u the unit roundoff: the relative rounding error bound of a sum of n products."""
    unit = np.finfo(float).eps / 2
    return n * unit / (1 - n * unit)


def _border_below(Eaz: np.ndarray, s: np.ndarray, rs: np.ndarray, Ct: np.ndarray, gamma: float) -> bool:
    """Whether every border row's residual is rounding noise, |rs_j| <= gamma (|s_j| + |E_j|^T |z| + |C_j t_j|)
    (Eaz: |E|^T |z|)."""
    return bool(np.all(np.abs(rs) <= gamma * (np.abs(s) + Eaz + np.abs(Ct))))


def release() -> None:
    """Drop this thread's kept work arrays (after a solve: they are the size of the finest mesh)."""
    _WORK.__dict__.clear()
