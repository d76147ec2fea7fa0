"""The element terms of rodopt.variational.numeric as generated C: the law's SX for one element
(rodopt.variational.elements' strains, the constitutive law's energy), generated once per law by
CasADi, compiled with loops over the elements into one library and kept in the disk cache
(rodopt.codegen), called by ctypes on numpy's own memory. 10^5 elements' terms take a few
milliseconds and their Hessian blocks a few tens, where the numpy closed forms take tenths of
a second; without a C compiler numpy computes the same (a test compares them). The library
also holds the triangular solves of a banded LU and the tangent reduction around it
(rodopt.variational.banded)."""

from __future__ import annotations

import numpy as np

from .. import block_ldlt
from ..constitutive import Law


def _sx_functions(law: Law) -> list:
    """The SX functions of ``element_terms`` and ``element_hessian`` (sigma = 1) for one element:
    terms(qa, qb, h, k, uh) = [W, T, dW/dqa, dW/dqb, vec dT/dqa] and
    blocks(qa, qb, h, k, uh, c) = [vec Haa, vec Hab, vec Hbb] (column-major 4 x 4 each)."""
    import casadi as ca

    from .elements import element_sx

    qa, qb = ca.SX.sym("qa", 4), ca.SX.sym("qb", 4)
    h = ca.SX.sym("h")
    k, uh, c = ca.SX.sym("k", law.size), ca.SX.sym("uh", 3), ca.SX.sym("c", 3)
    W, T = element_sx(law, qa, qb, h, k, uh)
    JT = ca.jacobian(T, qa)
    z = ca.vertcat(qa, qb)
    H = ca.hessian(W + ca.dot(c, T), z)[0]
    terms = ca.Function("rodopt_element_terms", [qa, qb, h, k, uh],
                        [ca.vertcat(W, T, ca.gradient(W, qa), ca.gradient(W, qb), ca.vec(JT))])
    blocks = ca.Function("rodopt_element_blocks", [qa, qb, h, k, uh, c],
                         [ca.vertcat(ca.vec(H[:4, :4]), ca.vec(H[:4, 4:]), ca.vec(H[4:, 4:]))])
    return [terms, blocks]


# loops over the elements around the generated functions and the banded solves, called by ctypes on numpy's memory
_LOOPS = block_ldlt.SOURCE + """
#include <stdlib.h>
#include <math.h>
/* Solve with dgbtrf's factors (column-major, ldab = 2 kl + ku + 1; pivots 0-based, as scipy returns them) for nrhs
   right-hand sides stored row by row, b[i nrhs + r]: LAPACK's dgbtrs, with each row's
   right-hand sides side by side (dgbtrs calls dger and dswap once per row). */
int rodopt_gbtrs(long long n, long long kl, long long ku, const double* ab, const int* ipiv, long long nrhs, double* b) {
  long long kv = ku + kl, ld = 2 * kl + ku + 1, j, i, r;
  for (j = 0; j < n - 1; ++j) {
    long long lm = kl < n - 1 - j ? kl : n - 1 - j, l = ipiv[j];
    double* bj = b + j * nrhs;
    if (l != j) {
      double* bl = b + l * nrhs;
      for (r = 0; r < nrhs; ++r) { double t = bl[r]; bl[r] = bj[r]; bj[r] = t; }
    }
    const double* m = ab + j * ld + kv + 1;
    for (i = 0; i < lm; ++i) {
      double* bi = b + (j + 1 + i) * nrhs;
      for (r = 0; r < nrhs; ++r) bi[r] -= m[i] * bj[r];
    }
  }
  for (j = n - 1; j >= 0; --j) {
    double* bj = b + j * nrhs;
    const double* col = ab + j * ld + kv - j;  /* U(i, j) = col[i] */
    double d = col[j];
    if (d == 0.0) return 1;
    for (r = 0; r < nrhs; ++r) bj[r] /= d;
    for (i = (j - kv > 0 ? j - kv : 0); i < j; ++i) {
      double* bi = b + i * nrhs;
      for (r = 0; r < nrhs; ++r) bi[r] -= col[i] * bj[r];
    }
  }
  return 0;
}
/* The tangent reduction of rodopt.variational.banded.TangentBand. Node blocks row-major: D (nf, 4, 4), U (nf - 1, 4, 4)
   (node k to k + 1), n2q (nf, 4), T (nf, 4, 3) the tangent bases: T_k[a, i] = (B_i n2q_k)[a] / |n2q_k| (B: quaternion.B,
   (3, 4, 4)), aux[22 k + 21] = 1 / |n2q_k|^2. Returns 1 where some n2q_k is 0. */
static int rodopt_tangent_bases(long long nf, const double* n2q, const double* B, double* T, double* aux) {
  long long k;
  int a, i, l;
  for (k = 0; k < nf; ++k) {
    const double* n = n2q + 4 * k;
    double s = n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3];
    if (!(s > 0.0)) return 1;
    aux[22 * k + 21] = 1.0 / s;
    s = 1.0 / sqrt(s);
    for (a = 0; a < 4; ++a)
      for (i = 0; i < 3; ++i) { double v = 0.0; for (l = 0; l < 4; ++l) v += B[16 * i + 4 * a + l] * n[l]; T[12 * k + 3 * a + i] = v * s; }
  }
  return 0;
}
/* Node k's tangent blocks: dr = T_k^T D_k T_k, ur = T_k^T U_k T_k+1 (where k + 1 < nf: the block of row k, column k + 1)
   and x = aux + 22 k, what a solve needs of D and U (rodopt_tangent_solve). */
static void rodopt_tangent_node(long long k, long long nf, const double* D, const double* U, const double* n2q, const double* T,
                                double* dr, double* ur, double* x) {
  const double* t = T + 12 * k;
  const double* n = n2q + 4 * k;
  const double* d = D + 16 * k;
  double dt[12], v4[4];
  int a, b, i, j;
  for (a = 0; a < 4; ++a)
    for (j = 0; j < 3; ++j) { double v = 0.0; for (b = 0; b < 4; ++b) v += d[4 * a + b] * t[3 * b + j]; dt[3 * a + j] = v; }
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) { double v = 0.0; for (a = 0; a < 4; ++a) v += t[3 * a + i] * dt[3 * a + j]; dr[3 * i + j] = v; }
  for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += d[4 * a + b] * n[b]; v4[a] = v; }
  for (i = 0; i < 3; ++i) x[i] = t[i] * v4[0] + t[3 + i] * v4[1] + t[6 + i] * v4[2] + t[9 + i] * v4[3];  /* p0 = T^T D n2q */
  for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += d[4 * b + a] * n[b]; x[9 + a] = v; }  /* D^T n2q */
  for (i = 3; i < 9; ++i) x[i] = 0.0;
  for (i = 13; i < 21; ++i) x[i] = 0.0;
  if (k + 1 < nf) {
    const double* u = U + 16 * k;
    const double* tn = T + 12 * (k + 1);
    const double* nn = n2q + 4 * (k + 1);
    for (a = 0; a < 4; ++a)
      for (j = 0; j < 3; ++j) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * a + b] * tn[3 * b + j]; dt[3 * a + j] = v; }
    for (i = 0; i < 3; ++i)
      for (j = 0; j < 3; ++j) { double v = 0.0; for (a = 0; a < 4; ++a) v += t[3 * a + i] * dt[3 * a + j]; ur[3 * i + j] = v; }
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * a + b] * nn[b]; v4[a] = v; }
    for (i = 0; i < 3; ++i) x[3 + i] = t[i] * v4[0] + t[3 + i] * v4[1] + t[6 + i] * v4[2] + t[9 + i] * v4[3];  /* p1 = T_k^T U_k n2q_k+1 */
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * b + a] * n[b]; x[13 + a] = v; }  /* U_k^T n2q_k */
  }
  if (k > 0) {
    const double* u = U + 16 * (k - 1);
    const double* np_ = n2q + 4 * (k - 1);
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * b + a] * np_[b]; v4[a] = v; }
    for (i = 0; i < 3; ++i) x[6 + i] = t[i] * v4[0] + t[3 + i] * v4[1] + t[6 + i] * v4[2] + t[9 + i] * v4[3];  /* p2 = T_k^T U_k-1^T n2q_k-1 */
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * a + b] * n[b]; x[17 + a] = v; }  /* U_k-1 n2q_k */
  }
}
/* The band of the tangent blocks for dgbtrf: ab^T (nf, 3, 16), column 3k + b at ab[(3k + b) 16], entry (i, j) at row
   kl + ku + i - j = 10 + i - j; rows 5..15 written, 0..4 dgbtrf's workspace. Returns 1 where some n2q_k is 0. */
int rodopt_tangent_band(long long nf, const double* D, const double* U, const double* n2q, const double* B, double* T,
                        double* ab, double* aux) {
  long long k;
  int a, b, j;
  if (rodopt_tangent_bases(nf, n2q, B, T, aux)) return 1;
  for (j = 0; j < 48 && nf > 0; ++j) ab[j] = 0.0;
  for (k = 0; k < nf; ++k) {
    double dr[9], ur[9];
    double* col = ab + 48 * k;  /* zeroed before: node k - 1 wrote its coupling into it */
    rodopt_tangent_node(k, nf, D, U, n2q, T, dr, ur, aux + 22 * k);
    for (b = 0; b < 3; ++b)
      for (a = 0; a < 3; ++a) col[16 * b + 10 + a - b] = dr[3 * a + b];
    if (k + 1 < nf) {  /* Ur_k above (rows of node k in the columns of k + 1), its transpose below */
      double* next = ab + 48 * (k + 1);
      for (j = 0; j < 48; ++j) next[j] = 0.0;
      for (b = 0; b < 3; ++b)
        for (a = 0; a < 3; ++a) {
          col[16 * b + 13 + a - b] = ur[3 * b + a];  /* row 3(k+1) + a, column 3k + b: Ur_k[b, a] */
          next[16 * b + 7 + a - b] = ur[3 * a + b];  /* row 3k + a, column 3(k+1) + b: Ur_k[a, b] */
        }
    }
  }
  return 0;
}
/* The tangent blocks factored as they are made, by rodopt.block_ldlt's L Delta L^T (no band stored): Sinv (nf, 3, 3),
   W (nf - 1, 3, 3), out[0] the pivots' growth. Returns 0, 1 where some n2q_k is 0, k + 2 where pivot k vanishes. */
long long rodopt_tangent_ldl(long long nf, const double* D, const double* U, const double* n2q, const double* B, double* T,
                             double* aux, double* Sinv, double* W, double* out) {
  long long k, neg = 0;
  double dr[9], ur[9], up[9], sp[9], big = 0.0, norm = 0.0;
  int i;
  if (rodopt_tangent_bases(nf, n2q, B, T, aux)) return 1;
  for (k = 0; k < nf; ++k) {
    rodopt_tangent_node(k, nf, D, U, n2q, T, dr, ur, aux + 22 * k);
    if (rodopt_bldl_node(dr, k > 0 ? up : 0, k > 0 ? W + 9 * (k - 1) : 0, 0.0, sp, Sinv + 9 * k, &neg, &big, &norm))
      return k + 2;
    if (k + 1 < nf) {
      rodopt_bldl_w(Sinv + 9 * k, ur, W + 9 * k);
      for (i = 0; i < 9; ++i) up[i] = ur[i];
    }
  }
  out[0] = norm > 0.0 ? big / norm : INFINITY;
  return 0;
}
/* The bordered system's band rows' residual res = r - B z - E t (banded.residual; E (5 nf, k) column-major) and, in the
   same pass, Ez = E^T z (k), Eaz = |E|^T |z| (k), out[0] = max |res_i| and out[1] = max |res_i| / (|r_i| + (|B| |z|)_i +
   |(E t)_i|), against the scale of the rounding error of computing it (a zero scale with a nonzero residual: infinity). */
int rodopt_band_residual(long long nf, const double* D, const double* U, const double* n2q, const double* z, const double* rhs,
                         long long nb, const double* E, const double* t, double* res, double* Ez, double* Eaz, double* out) {
  long long k, n = 5 * nf, j;
  int a, b;
  double err = 0.0, ratio = 0.0;
  double* cz = (double*)calloc(nb > 0 ? nb : 1, sizeof(double));
  if (!cz) return 1;
  for (j = 0; j < nb; ++j) Ez[j] = Eaz[j] = 0.0;
  for (k = 0; k < nf; ++k) {
    const double* d = D + 16 * k;
    const double* nq = n2q + 4 * k;
    const double* zk = z + 5 * k;
    const double* rk = rhs + 5 * k;
    double* o = res + 5 * k;
    double v[5], w[5];
    for (a = 0; a < 4; ++a) {
      double s = nq[a] * zk[4], m = fabs(nq[a] * zk[4]);
      for (b = 0; b < 4; ++b) { double p = d[4 * a + b] * zk[b]; s += p; m += fabs(p); }
      if (k + 1 < nf) { const double* u = U + 16 * k; for (b = 0; b < 4; ++b) { double p = u[4 * a + b] * zk[5 + b]; s += p; m += fabs(p); } }
      if (k > 0) { const double* u = U + 16 * (k - 1); for (b = 0; b < 4; ++b) { double p = u[4 * b + a] * zk[b - 5]; s += p; m += fabs(p); } }
      v[a] = s;
      w[a] = m;
    }
    v[4] = 0.0;
    w[4] = 0.0;
    for (a = 0; a < 4; ++a) { double p = nq[a] * zk[a]; v[4] += p; w[4] += fabs(p); }
    for (a = 0; a < 5; ++a) {
      long long i = 5 * k + a;
      double et = 0.0;
      for (j = 0; j < nb; ++j) {  /* E^T z compensated (Neumaier): a sum over every node, kept to its rounding */
        double e = E[i + j * n], p = e * zk[a], s = Ez[j] + p;
        et += e * t[j];
        Eaz[j] += fabs(p);
        cz[j] += fabs(Ez[j]) >= fabs(p) ? (Ez[j] - s) + p : (p - s) + Ez[j];
        Ez[j] = s;
      }
      double x = rk[a] - v[a] - et, ax = fabs(x), sc = fabs(rk[a]) + w[a] + fabs(et);
      o[a] = x;
      if (!(ax <= err)) err = ax;  /* a NaN propagates */
      if (ax > 0.0) { double q = sc > 0.0 ? ax / sc : INFINITY; if (!(q <= ratio)) ratio = q; }
    }
  }
  for (j = 0; j < nb; ++j) Ez[j] += cz[j];
  free(cz);
  out[0] = err;
  out[1] = ratio;
  return 0;
}
/* B^-1 b through the tangent spaces (TangentBand.solve) with rodopt_tangent_band's T and aux (per node: p0, p1, p2 = T_k^T
   of D_k n2q_k, U_k n2q_k+1, U_k-1^T n2q_k-1; D_k^T n2q_k, U_k^T n2q_k, U_k-1 n2q_k; 1 / |n2q_k|^2). With c_k = bmu_k / |n2q_k|^2,
   w_k = c_k n2q_k: y_k = T_k^T bq_k - p0 c_k - p1 c_k+1 - p2 c_k-1, theta = (T^T H T)^-1 y, dq_k = T_k theta_k + w_k and
   dmu_k = (n2q_k.bq_k - (D_k^T n2q_k).dq_k - (U_k^T n2q_k).dq_k+1 - (U_k-1 n2q_k).dq_k-1) / |n2q_k|^2.
   b (nf, 5, m), overwritten by the solution. y_k: the three rows of node k from y + ys k m, nq_k = n2q_k.bq_k (m) at
   nq + ns k m: separate arrays (ys = 3, ns = 1), or b itself (y = b, ys = 5; nq = b + 3 m, ns = 5: rows 0..2 and 3 of
   each node, which the first half has read before it writes them). The first half: y and nq from b. */
static void rodopt_tangent_project(long long nf, long long m, const double* n2q, const double* T, const double* aux,
                                   const double* bb, double* y, long long ys, double* nq, long long ns) {
  long long k, r;
  int i;
  for (k = 0; k < nf; ++k) {
    const double* t = T + 12 * k;
    const double* n = n2q + 4 * k;
    const double* x = aux + 22 * k;
    const double* bk = bb + 5 * k * m;
    double* yk = y + ys * k * m;
    for (r = 0; r < m; ++r) {
      double c0 = bk[4 * m + r] * x[21], v[3];
      double c1 = k + 1 < nf ? bb[(5 * k + 9) * m + r] * aux[22 * (k + 1) + 21] : 0.0;
      double c2 = k > 0 ? bb[(5 * k - 1) * m + r] * aux[22 * (k - 1) + 21] : 0.0;
      double q = n[0] * bk[r] + n[1] * bk[m + r] + n[2] * bk[2 * m + r] + n[3] * bk[3 * m + r];
      for (i = 0; i < 3; ++i)
        v[i] = t[i] * bk[r] + t[3 + i] * bk[m + r] + t[6 + i] * bk[2 * m + r] + t[9 + i] * bk[3 * m + r]
               - x[i] * c0 - x[3 + i] * c1 - x[6 + i] * c2;
      for (i = 0; i < 3; ++i) yk[i * m + r] = v[i];
      nq[ns * k * m + r] = q;
    }
  }
}
/* The second half: dq and dmu into b from theta (in y) and nq (b's mu rows keep nq between the two passes). */
static void rodopt_tangent_lift(long long nf, long long m, const double* n2q, const double* T, const double* aux,
                                const double* y, long long ys, const double* nq, long long ns, double* bb) {
  long long k, r;
  int a;
  for (k = 0; k < nf; ++k) {  /* dq over bq; n2q.bq over bmu */
    const double* t = T + 12 * k;
    const double* n = n2q + 4 * k;
    const double* yk = y + ys * k * m;
    double* ok = bb + 5 * k * m;
    double inv = aux[22 * k + 21];
    for (r = 0; r < m; ++r) {
      double c0 = ok[4 * m + r] * inv, q = nq[ns * k * m + r], dq[4];
      for (a = 0; a < 4; ++a) dq[a] = t[3 * a] * yk[r] + t[3 * a + 1] * yk[m + r] + t[3 * a + 2] * yk[2 * m + r] + n[a] * c0;
      for (a = 0; a < 4; ++a) ok[a * m + r] = dq[a];
      ok[4 * m + r] = q;
    }
  }
  for (k = 0; k < nf; ++k) {  /* dmu over n2q.bq */
    const double* x = aux + 22 * k;
    double* ok = bb + 5 * k * m;
    for (r = 0; r < m; ++r) {
      double v = ok[4 * m + r];
      for (a = 0; a < 4; ++a) {
        v -= x[9 + a] * ok[a * m + r];
        if (k + 1 < nf) v -= x[13 + a] * ok[(5 + a) * m + r];
        if (k > 0) v -= x[17 + a] * ok[(a - 5) * m + r];
      }
      ok[4 * m + r] = v * x[21];
    }
  }
}
/* With dgbtrf's factors of rodopt_tangent_band's band (y (3 nf, m) and nq (nf, m): work space). */
int rodopt_tangent_solve(long long nf, long long m, const double* n2q, const double* T, const double* aux, const double* lu,
                         const int* piv, double* bb, double* y, double* nq) {
  rodopt_tangent_project(nf, m, n2q, T, aux, bb, y, 3, nq, 1);
  if (rodopt_gbtrs(3 * nf, 5, 5, lu, piv, m, y)) return 1;
  rodopt_tangent_lift(nf, m, n2q, T, aux, y, 3, nq, 1, bb);
  return 0;
}
/* With rodopt_tangent_ldl's factors, in b itself. Returns 2 where there is no memory for the solve's work space. */
int rodopt_tangent_solve_ldl(long long nf, long long m, const double* n2q, const double* T, const double* aux, const double* Sinv,
                             const double* W, double* bb) {
  rodopt_tangent_project(nf, m, n2q, T, aux, bb, bb, 5, bb + 3 * m, 5);
  if (rodopt_bldl_solve(nf, Sinv, W, m, 5, bb)) return 2;
  rodopt_tangent_lift(nf, m, n2q, T, aux, bb, 5, bb + 3 * m, 5, bb);
  return 0;
}
/* The work arrays of one generated function by CasADi's calling convention (at least nin inputs). */
typedef struct { const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w; } rodopt_work_t;
static void rodopt_work_free(rodopt_work_t* k) { free(k->arg); free(k->res); free(k->iw); free(k->w); }
static int rodopt_work_alloc(rodopt_work_t* k, int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*), int nin) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  k->arg = malloc(sizeof(casadi_real*) * (sz_arg > nin ? sz_arg : nin));
  k->res = malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  k->iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  k->w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  if (k->arg && k->res && k->iw && k->w) return 0;
  rodopt_work_free(k);
  return 1;
}
/* What numeric.NumericProblem.point needs of the element terms, summed as they are made (no (N, 24) array): the free
   nodes' (lo .. lo + nf - 1) gradient grad (nf, 4) of W (+ w.T where w, (N, 3), is given), each tangent row's node
   gradients Jt (nrows, nf, 4) and its value sum_e w_r(e).T_e, the row's weight w_r(e) = b_r + (e < cut_r) a_r, and
   sums = [sum W, sum w.T, sum T (3), the rows' values (nrows)]: compensated (Kahan) sums, as exact as numpy's pairwise. */
static void rodopt_kahan(double* s, double* c, double x) { double y = x - *c; double t = *s + y; *c = (t - *s) - y; *s = t; }
int rodopt_point(long long n, const double** in, const long long* stride, long long lo, long long nf, const double* wl,
                 long long nrows, const double* row_a, const double* row_b, const long long* row_cut, double* grad,
                 double* Jt, double* sums) {
  long long e, k, nsum = 5 + nrows;
  int a, i, j;
  double o[24], *comp;
  rodopt_work_t f;
  if (rodopt_work_alloc(&f, rodopt_element_terms_work, 5)) return 1;
  comp = malloc(sizeof(double) * nsum);
  if (!comp) { rodopt_work_free(&f); return 1; }
  for (k = 0; k < 4 * nf; ++k) grad[k] = 0.0;
  for (k = 0; k < 4 * nf * nrows; ++k) Jt[k] = 0.0;
  for (k = 0; k < nsum; ++k) sums[k] = comp[k] = 0.0;
  f.res[0] = o;
  for (e = 0; e < n; ++e) {
    long long na = e - lo, nb = e + 1 - lo;  /* the element's nodes among the free ones */
    int ina = na >= 0 && na < nf, inb = nb >= 0 && nb < nf;
    double dT[4] = {0.0, 0.0, 0.0, 0.0};
    const double* JT = o + 12;  /* JT[i, a] = JT[3 a + i]: column-major 3 x 4 */
    for (i = 0; i < 5; ++i) f.arg[i] = in[i] + stride[i] * e;
    if (rodopt_element_terms(f.arg, f.res, f.iw, f.w, 0)) { rodopt_work_free(&f); free(comp); return 2; }
    rodopt_kahan(sums, comp, o[0]);
    for (j = 0; j < 3; ++j) rodopt_kahan(sums + 2 + j, comp + 2 + j, o[1 + j]);
    if (wl) {
      const double* we = wl + 3 * e;
      rodopt_kahan(sums + 1, comp + 1, we[0] * o[1] + we[1] * o[2] + we[2] * o[3]);
      for (a = 0; a < 4; ++a) dT[a] = we[0] * JT[3 * a] + we[1] * JT[3 * a + 1] + we[2] * JT[3 * a + 2];
    }
    if (ina) for (a = 0; a < 4; ++a) grad[4 * na + a] += o[4 + a] + dT[a];
    if (inb) for (a = 0; a < 4; ++a) grad[4 * nb + a] += o[8 + a] + dT[a];
    for (k = 0; k < nrows; ++k) {
      double wr[3];
      const double* ra = row_a + 3 * k;
      const double* rb = row_b + 3 * k;
      double* J = Jt + 4 * nf * k;
      for (j = 0; j < 3; ++j) wr[j] = rb[j] + (e < row_cut[k] ? ra[j] : 0.0);
      rodopt_kahan(sums + 5 + k, comp + 5 + k, wr[0] * o[1] + wr[1] * o[2] + wr[2] * o[3]);
      for (a = 0; a < 4; ++a) {
        double half = wr[0] * JT[3 * a] + wr[1] * JT[3 * a + 1] + wr[2] * JT[3 * a + 2];
        if (ina) J[4 * na + a] += half;
        if (inb) J[4 * nb + a] += half;
      }
    }
  }
  rodopt_work_free(&f);
  free(comp);
  return 0;
}
/* The element blocks summed into the free nodes' D (nf, 4, 4), 2 mu_k I added, and U (nf - 1, 4, 4) as they are made,
   the free nodes lo .. lo + nf - 1 (numeric.NumericProblem.hessian_blocks; no (N, 48) array in between). */
int rodopt_node_blocks(long long n, const double** in, const long long* stride, long long lo, long long nf, const double* mu,
                       double* D, double* U) {
  long long e, k;
  int i, r, c;
  double hb[48];
  rodopt_work_t f;
  if (rodopt_work_alloc(&f, rodopt_element_blocks_work, 6)) return 1;
  for (k = 0; k < 16 * nf; ++k) D[k] = 0.0;
  f.res[0] = hb;
  for (e = 0; e < n; ++e) {
    long long a = e - lo, b = e + 1 - lo;  /* the element's nodes among the free ones */
    for (i = 0; i < 6; ++i) f.arg[i] = in[i] + stride[i] * e;
    if (rodopt_element_blocks(f.arg, f.res, f.iw, f.w, 0)) { rodopt_work_free(&f); return 2; }
    if (a >= 0 && a < nf) { double* d = D + 16 * a; for (r = 0; r < 4; ++r) for (c = 0; c < 4; ++c) d[4 * r + c] += hb[4 * c + r]; }
    if (b >= 0 && b < nf) { double* d = D + 16 * b; for (r = 0; r < 4; ++r) for (c = 0; c < 4; ++c) d[4 * r + c] += hb[32 + 4 * c + r]; }
    if (a >= 0 && b < nf) { double* u = U + 16 * a; for (r = 0; r < 4; ++r) for (c = 0; c < 4; ++c) u[4 * r + c] = hb[16 + 4 * c + r]; }
  }
  for (k = 0; k < nf; ++k) for (r = 0; r < 4; ++r) D[16 * k + 5 * r] += 2.0 * mu[k];
  rodopt_work_free(&f);
  return 0;
}
"""

_COMPILED: dict = {}


class CompiledElements:
    """The generated C of ``_sx_functions(law)`` with its loops over the elements (ctypes)."""

    def __init__(self, path):
        import ctypes

        self._lib = lib = ctypes.CDLL(str(path))
        lib.rodopt_point.argtypes = ([ctypes.c_longlong] + [ctypes.c_void_p] * 2 + [ctypes.c_longlong] * 2 + [ctypes.c_void_p]
                                     + [ctypes.c_longlong] + [ctypes.c_void_p] * 6)
        lib.rodopt_point.restype = ctypes.c_int
        lib.rodopt_node_blocks.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 2 + [ctypes.c_longlong] * 2 + [ctypes.c_void_p] * 3
        lib.rodopt_node_blocks.restype = ctypes.c_int
        lib.rodopt_tangent_band.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 7
        lib.rodopt_tangent_band.restype = ctypes.c_int
        lib.rodopt_tangent_solve.argtypes = [ctypes.c_longlong] * 2 + [ctypes.c_void_p] * 8
        lib.rodopt_tangent_solve.restype = ctypes.c_int
        lib.rodopt_tangent_ldl.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 9
        lib.rodopt_tangent_ldl.restype = ctypes.c_longlong
        lib.rodopt_tangent_solve_ldl.argtypes = [ctypes.c_longlong] * 2 + [ctypes.c_void_p] * 6
        lib.rodopt_tangent_solve_ldl.restype = ctypes.c_int
        lib.rodopt_band_residual.argtypes = ([ctypes.c_longlong] + [ctypes.c_void_p] * 5 + [ctypes.c_longlong]
                                             + [ctypes.c_void_p] * 6)
        lib.rodopt_band_residual.restype = ctypes.c_int
        self._ctypes = ctypes

    def point_terms(self, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray,
                    w: np.ndarray | None, lo: int, nf: int, rows: list[tuple[np.ndarray, np.ndarray, int]]) -> dict:
        """The sums rodopt.variational.numeric.NumericProblem.point makes of the element terms,
        made as the terms are (no (N, 24) array): ``grad`` (nf, 4) of W (+ w.T where the loads
        along w (N, 3) are given) at the free nodes lo .. lo + nf - 1, each tangent row's node
        gradients ``Jt`` (len(rows), nf, 4) and value ``rows`` (sum_e w_r(e).T_e, the weight
        w_r(e) = b + (e < cut) a of each row (a, b, cut)), ``W`` = sum W, ``wT`` = sum w.T and
        ``T`` = sum T (3); compensated sums."""
        ct = self._ctypes
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (qa, qb, h, k, uhat)]
        n = len(h)
        ptrs = (ct.c_void_p * 5)(*[a.ctypes.data for a in arrays])
        strides = (ct.c_longlong * 5)(*[a.size // n if n else 0 for a in arrays])
        wl = None if w is None else np.ascontiguousarray(w, dtype=float)
        nr = len(rows)
        ra = np.ascontiguousarray([r[0] for r in rows], dtype=float).reshape(nr, 3)
        rb = np.ascontiguousarray([r[1] for r in rows], dtype=float).reshape(nr, 3)
        cut = np.ascontiguousarray([r[2] for r in rows], dtype=np.int64).reshape(nr)
        grad, Jt, sums = np.empty((nf, 4)), np.empty((nr, nf, 4)), np.empty(5 + nr)
        if self._lib.rodopt_point(n, ptrs, strides, lo, nf, None if wl is None else wl.ctypes.data, nr, ra.ctypes.data,
                                  rb.ctypes.data, cut.ctypes.data, grad.ctypes.data, Jt.ctypes.data, sums.ctypes.data) != 0:
            raise RuntimeError("the compiled element functions failed (rodopt_point)")
        return {"grad": grad, "Jt": Jt, "W": float(sums[0]), "wT": float(sums[1]), "T": sums[2:5].copy(),
                "rows": sums[5:].copy()}

    def node_blocks(self, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray, c: np.ndarray,
                    lo: int, nf: int, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Hessian of the Lagrangian by free-node blocks (the free nodes lo .. lo + nf - 1):
        D (nf, 4, 4) with 2 mu_k I and U (nf - 1, 4, 4), the element blocks of sigma W + c.T
        summed into them as they are made (rodopt.variational.numeric.NumericProblem.hessian_blocks
        sums the numpy ``element_hessian`` the same way)."""
        ct = self._ctypes
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (qa, qb, h, k, uhat, c)]
        n = len(h)
        ptrs = (ct.c_void_p * 6)(*[a.ctypes.data for a in arrays])
        strides = (ct.c_longlong * 6)(*[a.size // n if n else 0 for a in arrays])
        mu = np.ascontiguousarray(mu, dtype=float)
        D, U = np.empty((nf, 4, 4)), np.empty((max(nf - 1, 0), 4, 4))
        if self._lib.rodopt_node_blocks(n, ptrs, strides, lo, nf, mu.ctypes.data, D.ctypes.data, U.ctypes.data) != 0:
            raise RuntimeError("the compiled element functions failed (rodopt_node_blocks)")
        return D, U

    def tangent_band(self, D: np.ndarray, U: np.ndarray, n2q: np.ndarray, ab: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The tangent bases T (nf, 4, 3) of rodopt.variational.banded.TangentBand and what its
        solves need of D and U (nf, 22: rodopt_tangent_solve), the band of T^T D T and T^T U T
        written into ``ab`` (nf, 3, 2 KL + KU + 1), C order (the transposed band;
        banded.tangent_band_storage is the numpy twin); None where some q_k is 0."""
        from ..geometry.quaternion import B

        nf = len(D)
        D, U, n2q = (np.ascontiguousarray(a, dtype=float) for a in (D, U, n2q))
        if not (ab.flags.c_contiguous and ab.shape == (nf, 3, 16)):
            raise ValueError("tangent_band: ab must be C-contiguous (nf, 3, 16)")
        T, aux = np.empty((nf, 4, 3)), np.empty((nf, 22))
        Bc = np.ascontiguousarray(B, dtype=float)
        if self._lib.rodopt_tangent_band(nf, D.ctypes.data, U.ctypes.data, n2q.ctypes.data, Bc.ctypes.data,
                                         T.ctypes.data, ab.ctypes.data, aux.ctypes.data) != 0:
            return None
        return T, aux

    def tangent_ldl(self, D: np.ndarray, U: np.ndarray, n2q: np.ndarray, Sinv: np.ndarray,
                    W: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | str:
        """The tangent bases T and aux of ``tangent_band`` and the tangent blocks T^T D T, T^T U T
        factored as they are made by rodopt.block_ldlt's L Delta L^T into ``Sinv`` (nf, 3, 3) and
        ``W`` (max(nf - 1, 1), 3, 3), C-contiguous: (T, aux, the pivots' growth), or a string
        saying why not (some q_k is 0, a pivot vanishes)."""
        from ..geometry.quaternion import B

        nf = len(D)
        D, U, n2q = (np.ascontiguousarray(a, dtype=float) for a in (D, U, n2q))
        _check_factors("tangent_ldl", nf, Sinv, W)
        T, aux, out = np.empty((nf, 4, 3)), np.empty((nf, 22)), np.empty(1)
        Bc = np.ascontiguousarray(B, dtype=float)
        bad = self._lib.rodopt_tangent_ldl(nf, D.ctypes.data, U.ctypes.data, n2q.ctypes.data, Bc.ctypes.data, T.ctypes.data,
                                           aux.ctypes.data, Sinv.ctypes.data, W.ctypes.data, out.ctypes.data)
        if bad == 1:
            return "a zero row of the unit norms (q_k = 0)"
        if bad:
            return f"a zero pivot of the block LDL^T at node {bad - 2}"
        return T, aux, float(out[0])

    def tangent_solve(self, n2q: np.ndarray, T: np.ndarray, aux: np.ndarray, lu: np.ndarray, piv: np.ndarray,
                      b: np.ndarray, *, overwrite_b: bool = False) -> np.ndarray:
        """rodopt.variational.banded.TangentBand.solve (its numpy twin) of b (5 nf, m) or (5 nf,),
        with what ``tangent_band`` returned and dgbtrf's factors of its band; in b itself with
        ``overwrite_b`` where b is a C-contiguous float array."""
        nf = len(n2q)
        m = 1 if b.ndim == 1 else b.shape[1]
        n2q, T, aux = (np.ascontiguousarray(a, dtype=float) for a in (n2q, T, aux))
        _check_rows("tangent_solve", nf, b)
        out = b if overwrite_b and b.flags.c_contiguous and b.dtype == float else np.array(b, dtype=float, order="C")
        lu = np.asfortranarray(lu)
        piv = np.ascontiguousarray(piv, dtype=np.int32)
        y, nq = np.empty(3 * nf * m), np.empty(nf * m)
        if self._lib.rodopt_tangent_solve(nf, m, n2q.ctypes.data, T.ctypes.data, aux.ctypes.data, lu.ctypes.data,
                                          piv.ctypes.data, out.ctypes.data, y.ctypes.data, nq.ctypes.data) != 0:
            raise RuntimeError("the compiled tangent solve: a zero pivot")
        return out

    def tangent_solve_ldl(self, n2q: np.ndarray, T: np.ndarray, aux: np.ndarray, Sinv: np.ndarray, W: np.ndarray,
                          b: np.ndarray, *, overwrite_b: bool = False) -> np.ndarray:
        """``tangent_solve`` with ``tangent_ldl``'s factors (no work arrays: the tangent components go through b's rows)."""
        nf = len(n2q)
        m = 1 if b.ndim == 1 else b.shape[1]
        n2q, T, aux = (np.ascontiguousarray(a, dtype=float) for a in (n2q, T, aux))
        _check_rows("tangent_solve_ldl", nf, b)
        _check_factors("tangent_solve_ldl", nf, Sinv, W)
        out = b if overwrite_b and b.flags.c_contiguous and b.dtype == float else np.array(b, dtype=float, order="C")
        if self._lib.rodopt_tangent_solve_ldl(nf, m, n2q.ctypes.data, T.ctypes.data, aux.ctypes.data, Sinv.ctypes.data,
                                              W.ctypes.data, out.ctypes.data) != 0:
            raise MemoryError("the compiled tangent solve: no memory for its work space")
        return out

    def band_residual(self, D: np.ndarray, U: np.ndarray, n2q: np.ndarray, z: np.ndarray, r: np.ndarray, E: np.ndarray,
                      t: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray, np.ndarray]:
        """rodopt.variational.banded.residual (its numpy twin), in one pass over the band and E."""
        D, U, n2q, z, r, t = (np.ascontiguousarray(a, dtype=float) for a in (D, U, n2q, z, r, t))
        E = np.asfortranarray(E, dtype=float)
        res, Ez, Eaz, out = np.empty(z.shape), np.empty(E.shape[1]), np.empty(E.shape[1]), np.empty(2)
        if self._lib.rodopt_band_residual(len(D), D.ctypes.data, U.ctypes.data, n2q.ctypes.data, z.ctypes.data,
                                          r.ctypes.data, E.shape[1], E.ctypes.data, t.ctypes.data, res.ctypes.data,
                                          Ez.ctypes.data, Eaz.ctypes.data, out.ctypes.data) != 0:
            raise MemoryError("the compiled band residual: no memory for its sums")
        return res, float(out[0]), float(out[1]), Ez, Eaz


def _check_rows(what: str, nf: int, b: np.ndarray) -> None:
    """ValueError unless b has the 5 nf rows a tangent solve reads and writes (the C loops index
    past the end of a shorter array where numpy's reshape would refuse it)."""
    if b.ndim not in (1, 2) or b.shape[0] != 5 * nf:
        raise ValueError(f"{what}: a right-hand side of shape {b.shape} for a band of {nf} nodes (5 nf rows)")


def _check_factors(what: str, nf: int, Sinv: np.ndarray, W: np.ndarray) -> None:
    """ValueError unless Sinv (nf, 3, 3) and W (max(nf - 1, 1), 3, 3) are C-contiguous float arrays
    (the C reads and writes them through their pointers)."""
    for a, shape in ((Sinv, (nf, 3, 3)), (W, (max(nf - 1, 1), 3, 3))):
        if not (a.flags.c_contiguous and a.shape == shape and a.dtype == float):
            raise ValueError(f"{what}: a factor array must be C-contiguous {shape}")


def compiled_functions(law: Law) -> CompiledElements | None:
    """The generated C of ``_sx_functions(law)`` from the disk cache (rodopt.codegen; compiled
    there the first time), or None where nothing can be compiled (numpy computes the same)."""
    key = repr(law)
    if key not in _COMPILED:
        from pathlib import Path

        from .. import codegen, constitutive

        here = Path(__file__).parent
        try:
            sources = [here / "compiled_elements.py", here / "elements.py", here.parent / "block_ldlt.py"] + constitutive.sources()
            path = codegen.cached_source("elements", key, sources, lambda: (_sx_functions(law), _LOOPS), what="the element functions of the law")
            _COMPILED[key] = CompiledElements(path)
        except (OSError, codegen.CompileError, RuntimeError) as e:
            import logging

            logging.getLogger("rodopt.variational").info("element functions in numpy: %s", str(e).splitlines()[0])
            _COMPILED[key] = None
    return _COMPILED[key]


def node_blocks_compiled(e: dict, c: np.ndarray, lo: int, nf: int, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Hessian of the Lagrangian by free-node blocks (D with 2 mu_k I, U; the free nodes lo ..
    lo + nf - 1) by the compiled loops, as rodopt.variational.numeric.NumericProblem.hessian_blocks
    sums the numpy ``element_hessian``."""
    return e["compiled"].node_blocks(e["qa"], e["qb"], e["h"], e["k"], e["uhat"], c, lo, nf, mu)
