"""The block L Delta L^T of a symmetric block tridiagonal matrix with 3 x 3 blocks, in C: the
source text that two generated libraries compile, the label's (rodopt.stability.ldlt: the
reduced second variation of (7.137), its inertia and shift-invert solves) and the Newton
step's (rodopt.variational.compiled_elements: the first-order conditions' band in each node's
tangent space, rodopt.variational.banded).

With M = tridiag(U^T, D, U) - shift I, the block pivots are S_0 = D_0 - shift I and
S_{k+1} = D_{k+1} - shift I - U_k^T S_k^-1 U_k, and L_{k+1,k} = U_k^T S_k^-1 = W_k^T with
W_k = S_k^-1 U_k. Sylvester's law gives inertia(M) = sum_k inertia(S_k), each S_k's from the
signs of its leading principal minors. A solve reads S_k^-1 and W_k, 18 numbers a node, where
LAPACK's banded LU of the same matrix reads a 16-row band twice.

No pivoting, so nothing bounds the growth of the pivots, which the backward error of the
factorisation and of every solve is proportional to (Higham, Accuracy and Stability of
Numerical Algorithms, 2nd ed., ch. 9 and 11: |M - L Delta L^T| <= gamma |L| |Delta| |L^T|).
The factorisation measures it as it goes: the largest entry of the diagonal blocks of
|L| |Delta| |L^T| (|S_k| + |W_k-1|^T |S_k-1| |W_k-1|) over max |M|. Above MAX_GROWTH the
callers take a pivoting route.

``rodopt_bldl_node`` is one step of the factorisation, so that a caller can form the blocks
as it goes (the Newton step's tangent blocks are never stored); ``rodopt_bldl_factor`` and
``rodopt_bldl_solve`` are the whole factorisation and its solve.
"""

from __future__ import annotations

MAX_GROWTH = 1e3  # the largest growth |L||Delta||L^T| / |M| for which the factorisation is used

SOURCE = r"""
#include <math.h>
#include <stdlib.h>
/* One node of L Delta L^T: the pivot S = d - shift I - u^T w (u = U_k-1, w = W_k-1; none at the first node)
   into sinv = S^-1 and sp = S (the previous pivot on entry, for the growth |w|^T |sp| |w|), the negative
   eigenvalues of S added to *neg, max |S| and the growth term into *big, max |d|, |u| into *norm.
   Returns 1 where S has a zero or non-finite leading minor. */
static int rodopt_bldl_node(const double* d, const double* u, const double* w, double shift, double* sp, double* sinv,
                            long long* neg, double* big, double* norm) {
  double S[9], P[9];
  int i, j, a;
  for (i = 0; i < 9; ++i) S[i] = d[i];
  S[0] -= shift; S[4] -= shift; S[8] -= shift;
  for (i = 0; i < 9; ++i) *norm = fmax(*norm, fabs(S[i]));
  if (u) { /* S -= U_{k-1}^T W_{k-1}; |L||Delta||L^T| there: |W|^T (|S_{k-1}| |W|) */
    double aw[9], sw[9];
    for (i = 0; i < 9; ++i) { *norm = fmax(*norm, fabs(u[i])); aw[i] = fabs(w[i]); }
    for (i = 0; i < 3; ++i)
      for (j = 0; j < 3; ++j) sw[3 * i + j] = fabs(sp[3 * i]) * aw[j] + fabs(sp[3 * i + 1]) * aw[3 + j] + fabs(sp[3 * i + 2]) * aw[6 + j];
    for (i = 0; i < 3; ++i)
      for (j = 0; j < 3; ++j) {
        double t = 0.0, g = 0.0;
        for (a = 0; a < 3; ++a) {
          t += u[3 * a + i] * w[3 * a + j];
          g += aw[3 * a + i] * sw[3 * a + j];
        }
        S[3 * i + j] -= t;
        *big = fmax(*big, g);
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
  if (!(isfinite(m1) && isfinite(m2) && isfinite(m3)) || m1 == 0.0 || m2 == 0.0 || m3 == 0.0) return 1;
  for (i = 0; i < 9; ++i) { sp[i] = S[i]; *big = fmax(*big, fabs(S[i])); }
  *neg += (m1 < 0) + ((m2 < 0) != (m1 < 0)) + ((m3 < 0) != (m2 < 0));
  P[3] = P[1];
  P[4] = S[0] * S[8] - S[2] * S[2];
  P[5] = S[1] * S[2] - S[0] * S[5];
  P[6] = P[2];
  P[7] = P[5];
  P[8] = m2;
  for (i = 0; i < 9; ++i) sinv[i] = P[i] / m3;
  return 0;
}
/* w = sinv u: the next node's multiplier block W_k = S_k^-1 U_k. */
static void rodopt_bldl_w(const double* s, const double* u, double* w) {
  int i, j;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) w[3 * i + j] = s[3 * i] * u[j] + s[3 * i + 1] * u[3 + j] + s[3 * i + 2] * u[6 + j];
}
/* M = tridiag(U^T, D, U) - shift I (D: n 3x3 blocks row-major, U: n-1), factored as L Delta L^T:
   Sinv[k] = S_k^-1, W[k] = S_k^-1 U_k. Returns 0, or k + 1 where the pivot S_k has a zero or
   non-finite leading minor; *negative: the negative eigenvalues of M; *growth: max |L||Delta||L^T| / max |M|. */
long long rodopt_bldl_factor(long long n, const double* D, const double* U, double shift, double* Sinv, double* W,
                             long long* negative, double* growth) {
  double Sp[9], big = 0.0, norm = 0.0;
  long long neg = 0, k;
  for (k = 0; k < n; ++k) {
    if (rodopt_bldl_node(D + 9 * k, k > 0 ? U + 9 * (k - 1) : 0, k > 0 ? W + 9 * (k - 1) : 0, shift, Sp, Sinv + 9 * k,
                         &neg, &big, &norm))
      return k + 1;
    if (k < n - 1) rodopt_bldl_w(Sinv + 9 * k, U + 9 * k, W + 9 * k);
  }
  *negative = neg;
  *growth = norm > 0.0 ? big / norm : INFINITY;
  return 0;
}
/* M^-1 b in place for nrhs right-hand sides stored row by row, node k's three rows from b[ld k nrhs] (ld >= 3 rows
   a node: b[(ld k + i) nrhs + r], i < 3; rows 3 .. ld - 1 of each node are left alone). */
int rodopt_bldl_solve(long long n, const double* Sinv, const double* W, long long nrhs, long long ld, double* b) {
  long long k, r;
  int i, a;
  double* t = malloc(3 * nrhs * sizeof(double));
  if (!t) return 1;
  for (k = 0; k + 1 < n; ++k) { /* y_{k+1} = b_{k+1} - W_k^T y_k */
    const double* w = W + 9 * k;
    const double* y = b + ld * k * nrhs;
    double* z = b + ld * (k + 1) * nrhs;
    for (i = 0; i < 3; ++i)
      for (r = 0; r < nrhs; ++r) z[i * nrhs + r] -= w[i] * y[r] + w[3 + i] * y[nrhs + r] + w[6 + i] * y[2 * nrhs + r];
  }
  for (k = n - 1; k >= 0; --k) { /* x_k = S_k^-1 y_k - W_k x_{k+1} */
    const double* s = Sinv + 9 * k;
    double* y = b + ld * k * nrhs;
    for (i = 0; i < 3; ++i)
      for (r = 0; r < nrhs; ++r) t[i * nrhs + r] = s[3 * i] * y[r] + s[3 * i + 1] * y[nrhs + r] + s[3 * i + 2] * y[2 * nrhs + r];
    if (k + 1 < n) {
      const double* w = W + 9 * k;
      const double* x = b + ld * (k + 1) * nrhs;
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
