"""A symmetric block tridiagonal matrix (3 x 3 blocks, one per free node: the reduced second
variation of the discrete energy (7.137), rodopt.stability.reduced) minus a shift, factored
as L Delta L^T in its natural order by generated C: its inertia and its solves in one O(n) pass
each, where a C compiler exists (rodopt.codegen's cache); where none does, the numpy cyclic
reduction of rodopt.stability.blocks and LAPACK's banded LU do the same work.

With M = tridiag(U^T, D, U) - shift I, the block pivots are S_0 = D_0 - shift I and
S_{k+1} = D_{k+1} - shift I - U_k^T S_k^-1 U_k (the discrete Riccati matrices of the inertia
count, rodopt.stability.inertia), and L_{k+1,k} = U_k^T S_k^-1 = W_k^T with W_k = S_k^-1 U_k.
Sylvester's law gives inertia(M) = sum_k inertia(S_k), each S_k's from the signs of its leading
principal minors (the pivots of its own unpivoted LDL^T), as ``blocks._negatives``. A solve
reads S_k^-1 and W_k (18 numbers a node, 14 MB at 10^5 nodes) where LAPACK's banded LU of the
same matrix reads its 16-row band twice (38 MB): the shift-invert Lanczos is bound by that
memory traffic.

No pivoting: an exactly zero or non-finite pivot raises PivotError (the inertia count nudges its
shift), and nothing bounds the growth of the pivots, which the backward error of the
factorisation and of every solve is proportional to (Higham, Accuracy and Stability of
Numerical Algorithms, 2nd ed., ch. 9 and 11: |M - L Delta L^T| <= gamma |L| |Delta| |L^T|).
``Factored.growth`` is the largest entry of the diagonal blocks of |L| |Delta| |L^T|
(|S_k| + |W_k-1|^T |S_k-1| |W_k-1|) over max |M|, computed during the factorisation; where
it exceeds MAX_GROWTH (near-singular leading blocks: a rod near a conjugate point of its
natural order, a free end's zero mode) the callers use the cyclic reduction or the banded LU,
whose orders keep the error at rounding. On the rods of the test suite a growth below MAX_GROWTH
gives solves with residuals below 3e-15 ||M|| ||x||; one of 5e7 gave 1e-3 and a wrong count.
"""

from __future__ import annotations

import numpy as np

from .blocks import PivotError

_SOURCE = r"""
#include <math.h>
#include <stdlib.h>
/* M = tridiag(U^T, D, U) - shift I (D: n 3x3 blocks row-major, U: n-1), factored as L Delta L^T:
   Sinv[k] = S_k^-1, W[k] = S_k^-1 U_k. Returns 0, or k + 1 where the pivot S_k has a zero or
   non-finite leading minor; *negative: the negative eigenvalues of M; *growth: max |L||Delta||L^T| / max |M|. */
long long rodopt_bldl_factor(long long n, const double* D, const double* U, double shift, double* Sinv, double* W,
                             long long* negative, double* growth) {
  double S[9], P[9], Sp[9], big = 0.0, norm = 0.0;
  long long neg = 0, k;
  int i, j, a, b;
  for (k = 0; k < n; ++k) {
    for (i = 0; i < 9; ++i) S[i] = D[9 * k + i];
    S[0] -= shift; S[4] -= shift; S[8] -= shift;
    for (i = 0; i < 9; ++i) norm = fmax(norm, fabs(S[i]));
    if (k > 0) { /* S -= U_{k-1}^T W_{k-1}; |L||Delta||L^T| there: |W|^T |S_{k-1}| |W| */
      const double* u = U + 9 * (k - 1);
      const double* w = W + 9 * (k - 1);
      for (i = 0; i < 9; ++i) norm = fmax(norm, fabs(u[i]));
      for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) {
          double t = 0.0, g = 0.0;
          for (a = 0; a < 3; ++a) {
            t += u[3 * a + i] * w[3 * a + j];
            for (b = 0; b < 3; ++b) g += fabs(w[3 * a + i]) * fabs(Sp[3 * a + b]) * fabs(w[3 * b + j]);
          }
          S[3 * i + j] -= t;
          big = fmax(big, g);
        }
      S[3] = S[1] = 0.5 * (S[1] + S[3]); /* symmetric to rounding: keep it exactly so */
      S[6] = S[2] = 0.5 * (S[2] + S[6]);
      S[7] = S[5] = 0.5 * (S[5] + S[7]);
    }
    double m1 = S[0], m2 = S[0] * S[4] - S[1] * S[1];
    P[0] = S[4] * S[8] - S[5] * S[5];
    P[1] = S[2] * S[5] - S[1] * S[8];
    P[2] = S[1] * S[5] - S[2] * S[4];
    double m3 = S[0] * P[0] + S[1] * P[1] + S[2] * P[2];
    if (!(isfinite(m1) && isfinite(m2) && isfinite(m3)) || m1 == 0.0 || m2 == 0.0 || m3 == 0.0) return k + 1;
    for (i = 0; i < 9; ++i) { Sp[i] = S[i]; big = fmax(big, fabs(S[i])); }
    neg += (m1 < 0) + ((m2 < 0) != (m1 < 0)) + ((m3 < 0) != (m2 < 0));
    P[3] = P[1];
    P[4] = S[0] * S[8] - S[2] * S[2];
    P[5] = S[1] * S[2] - S[0] * S[5];
    P[6] = P[2];
    P[7] = P[5];
    P[8] = m2;
    double* s = Sinv + 9 * k;
    for (i = 0; i < 9; ++i) s[i] = P[i] / m3;
    if (k < n - 1) {
      const double* u = U + 9 * k;
      double* w = W + 9 * k;
      for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) w[3 * i + j] = s[3 * i] * u[j] + s[3 * i + 1] * u[3 + j] + s[3 * i + 2] * u[6 + j];
    }
  }
  *negative = neg;
  *growth = norm > 0.0 ? big / norm : INFINITY;
  return 0;
}
/* M^-1 b in place for nrhs right-hand sides stored row by row (b[i nrhs + r], i < 3n). */
int rodopt_bldl_solve(long long n, const double* Sinv, const double* W, long long nrhs, double* b) {
  long long k, r;
  int i, a;
  double* t = malloc(3 * nrhs * sizeof(double));
  if (!t) return 1;
  for (k = 0; k + 1 < n; ++k) { /* y_{k+1} = b_{k+1} - W_k^T y_k */
    const double* w = W + 9 * k;
    const double* y = b + 3 * k * nrhs;
    double* z = b + 3 * (k + 1) * nrhs;
    for (i = 0; i < 3; ++i)
      for (r = 0; r < nrhs; ++r) z[i * nrhs + r] -= w[i] * y[r] + w[3 + i] * y[nrhs + r] + w[6 + i] * y[2 * nrhs + r];
  }
  for (k = n - 1; k >= 0; --k) { /* x_k = S_k^-1 y_k - W_k x_{k+1} */
    const double* s = Sinv + 9 * k;
    double* y = b + 3 * k * nrhs;
    for (i = 0; i < 3; ++i)
      for (r = 0; r < nrhs; ++r) t[i * nrhs + r] = s[3 * i] * y[r] + s[3 * i + 1] * y[nrhs + r] + s[3 * i + 2] * y[2 * nrhs + r];
    if (k + 1 < n) {
      const double* w = W + 9 * k;
      const double* x = b + 3 * (k + 1) * nrhs;
      for (i = 0; i < 3; ++i)
        for (r = 0; r < nrhs; ++r)
          t[i * nrhs + r] -= w[3 * i] * x[r] + w[3 * i + 1] * x[nrhs + r] + w[3 * i + 2] * x[2 * nrhs + r];
    }
    for (a = 0; a < 3 * nrhs; ++a) y[a] = t[a];
  }
  free(t);
  return 0;
}
"""

MAX_GROWTH = 1e3  # the largest growth |L||Delta||L^T| / |M| for which the factorisation is used
_LIB: list = []  # [the ctypes library or None], loaded on first use


def _library():
    """The compiled factor and solve (rodopt.codegen's disk cache), None where nothing compiles."""
    if not _LIB:
        import ctypes
        import logging
        from pathlib import Path

        from .. import codegen

        try:
            path = codegen.cached_source("blockldl", "3x3", [Path(__file__)], lambda: ([], _SOURCE),
                                         what="the block LDL^T of the label")
            lib = ctypes.CDLL(str(path))
        except (OSError, codegen.CompileError) as e:
            logging.getLogger("rodopt.stability").info("block LDL^T in numpy: %s", str(e).splitlines()[0])
            lib = None
        if lib is not None:
            p, ll = ctypes.c_void_p, ctypes.c_longlong
            lib.rodopt_bldl_factor.argtypes = [ll, p, p, ctypes.c_double, p, p, p, p]
            lib.rodopt_bldl_factor.restype = ll
            lib.rodopt_bldl_solve.argtypes = [ll, p, p, ll, p]
            lib.rodopt_bldl_solve.restype = ctypes.c_int
        _LIB.append(lib)
    return _LIB[0]


def available() -> bool:
    """Whether the compiled factorisation exists (a C compiler, or the cached library)."""
    return _library() is not None


class Factored:
    """L Delta L^T of tridiag(U^T, D, U) - shift I (D (n, 3, 3) symmetric, U (n-1, 3, 3) with
    U[k] = M[k, k+1]): ``negative`` its negative eigenvalues, ``solve`` M^-1 b, ``growth`` the
    pivots' growth and ``stable`` whether it is below MAX_GROWTH. Raises PivotError at an exactly
    zero or non-finite pivot, RuntimeError where nothing compiles (``available``)."""

    def __init__(self, D: np.ndarray, U: np.ndarray, shift: float = 0.0):
        import ctypes

        lib = _library()
        if lib is None:
            raise RuntimeError("no compiled block LDL^T (no C compiler)")
        self._lib = lib
        D = np.ascontiguousarray(D, dtype=float)
        U = np.ascontiguousarray(U, dtype=float)
        self.n = n = len(D)
        if U.shape != (max(n - 1, 0), 3, 3) or D.shape != (n, 3, 3):
            raise ValueError(f"blocks of shapes {D.shape} and {U.shape}: not (n, 3, 3) and (n - 1, 3, 3)")
        self.size = 3 * n
        self.shift = float(shift)
        self.Sinv = np.empty((n, 3, 3))
        self.W = np.empty((max(n - 1, 1), 3, 3))
        neg, growth = ctypes.c_longlong(0), ctypes.c_double(0.0)
        bad = lib.rodopt_bldl_factor(n, D.ctypes.data, U.ctypes.data, self.shift, self.Sinv.ctypes.data,
                                     self.W.ctypes.data, ctypes.byref(neg), ctypes.byref(growth))
        if bad:
            raise PivotError(f"zero pivot at node {bad - 1}")
        self.negative = int(neg.value)
        self.growth = float(growth.value)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """M^-1 b for b of shape (3n,) or (3n, r) (a new array)."""
        x = np.array(b, dtype=float, order="C")
        if x.shape[0] != self.size:
            raise ValueError(f"a right-hand side of {x.shape[0]} rows for a matrix of {self.size}")
        nrhs = 1 if x.ndim == 1 else x.shape[1]
        if self._lib.rodopt_bldl_solve(self.n, self.Sinv.ctypes.data, self.W.ctypes.data, nrhs, x.ctypes.data):
            raise MemoryError("block LDL^T solve: no work space")
        return x

    @property
    def stable(self) -> bool:
        """Whether the pivots' growth keeps the factorisation's backward error near rounding."""
        return self.growth <= MAX_GROWTH


def factored(blocks: tuple | None, shift: float) -> Factored | None:
    """The compiled factorisation of the node blocks ``(D, U)`` minus ``shift``, None where there
    are no blocks, nothing compiles, a pivot vanishes or the pivots grow (``Factored.stable``):
    the caller then takes its pivoting or cyclic route."""
    if blocks is None or not available():
        return None
    try:
        F = Factored(*blocks, shift)
    except PivotError:
        return None
    return F if F.stable else None
