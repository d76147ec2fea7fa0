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

from ..constitutive import Law


def _sx_functions(law: Law) -> list:
    """The SX functions of ``element_terms`` and ``element_hessian`` (sigma = 1) for one element:
    terms(qa, qb, h, k, uh) = [W, T, dW/dqa, dW/dqb, vec dT/dqa] and
    blocks(qa, qb, h, k, uh, c) = [vec Haa, vec Hab, vec Hbb] (column-major 4 x 4 each)."""
    import casadi as ca

    from ..geometry.symbolic import d3_sx
    from .elements import strains_sx

    qa, qb = ca.SX.sym("qa", 4), ca.SX.sym("qb", 4)
    h = ca.SX.sym("h")
    k, uh, c = ca.SX.sym("k", law.size), ca.SX.sym("uh", 3), ca.SX.sym("c", 3)
    W = law.energy_sx(strains_sx(qa, qb, h) - uh, k, h)
    qm = 0.5 * (qa + qb)
    T = h * d3_sx(qm) / ca.dot(qm, qm)
    JT = ca.jacobian(T, qa)
    z = ca.vertcat(qa, qb)
    H = ca.hessian(W + ca.dot(c, T), z)[0]
    terms = ca.Function("rodopt_element_terms", [qa, qb, h, k, uh],
                        [ca.vertcat(W, T, ca.gradient(W, qa), ca.gradient(W, qb), ca.vec(JT))])
    blocks = ca.Function("rodopt_element_blocks", [qa, qb, h, k, uh, c],
                         [ca.vertcat(ca.vec(H[:4, :4]), ca.vec(H[:4, 4:]), ca.vec(H[4:, 4:]))])
    return [terms, blocks]


# a loop over the elements around each generated function, called by ctypes on numpy's memory
_LOOPS = """
#include <stdlib.h>
static int rodopt_loop(int (*f)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int),
                       int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                       long long n, int nin, const double** in, const long long* stride, double* out, long long nout) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
  long long e;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > nin ? sz_arg : nin));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  if (!arg || !res || !iw || !w) return 1;
  for (e = 0; e < n; ++e) {
    for (i = 0; i < nin; ++i) arg[i] = in[i] + stride[i] * e;
    res[0] = out + nout * e;
    if (f(arg, res, iw, w, 0)) return 2;
  }
  free(arg); free(res); free(iw); free(w);
  return 0;
}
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
   (node k to k + 1), n2q (nf, 4), T (nf, 4, 3) the tangent bases. The band: ab^T (nf, 3, 16), column 3k + b at
   ab[(3k + b) 16], entry (i, j) at row kl + ku + i - j = 10 + i - j; rows 5..15 written, 0..4 dgbtrf's workspace. */
int rodopt_tangent_band(long long nf, const double* D, const double* U, const double* T, double* ab) {
  long long k;
  int a, b, i, j;
  for (j = 0; j < 48 && nf > 0; ++j) ab[j] = 0.0;
  for (k = 0; k < nf; ++k) {
    const double* t = T + 12 * k;
    double dr[9], ur[9], dt[12];
    double* col = ab + 48 * k;  /* zeroed before: node k - 1 wrote its coupling into it */
    const double* d = D + 16 * k;
    for (a = 0; a < 4; ++a)
      for (j = 0; j < 3; ++j) { double v = 0.0; for (b = 0; b < 4; ++b) v += d[4 * a + b] * t[3 * b + j]; dt[3 * a + j] = v; }
    for (i = 0; i < 3; ++i)
      for (j = 0; j < 3; ++j) { double v = 0.0; for (a = 0; a < 4; ++a) v += t[3 * a + i] * dt[3 * a + j]; dr[3 * i + j] = v; }
    for (b = 0; b < 3; ++b)
      for (a = 0; a < 3; ++a) col[16 * b + 10 + a - b] = dr[3 * a + b];
    if (k + 1 < nf) {  /* Ur_k = T_k^T U_k T_k+1: above (rows of node k in the columns of k + 1), its transpose below */
      const double* u = U + 16 * k;
      const double* tn = T + 12 * (k + 1);
      double* next = ab + 48 * (k + 1);
      for (j = 0; j < 48; ++j) next[j] = 0.0;
      for (a = 0; a < 4; ++a)
        for (j = 0; j < 3; ++j) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * a + b] * tn[3 * b + j]; dt[3 * a + j] = v; }
      for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) { double v = 0.0; for (a = 0; a < 4; ++a) v += t[3 * a + i] * dt[3 * a + j]; ur[3 * i + j] = v; }
      for (b = 0; b < 3; ++b)
        for (a = 0; a < 3; ++a) {
          col[16 * b + 13 + a - b] = ur[3 * b + a];  /* row 3(k+1) + a, column 3k + b: Ur_k[b, a] */
          next[16 * b + 7 + a - b] = ur[3 * a + b];  /* row 3k + a, column 3(k+1) + b: Ur_k[a, b] */
        }
    }
  }
  return 0;
}
/* (H x)_k for one right-hand side column r of x (nf, 4, m): the q-rows of the band's Hessian part. */
static void rodopt_hq(long long nf, long long m, const double* D, const double* U, const double* x, long long k, long long r,
                      double* out) {
  int a, b;
  const double* d = D + 16 * k;
  for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += d[4 * a + b] * x[(4 * k + b) * m + r]; out[a] = v; }
  if (k + 1 < nf) {
    const double* u = U + 16 * k;
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * a + b] * x[(4 * (k + 1) + b) * m + r]; out[a] += v; }
  }
  if (k > 0) {
    const double* u = U + 16 * (k - 1);
    for (a = 0; a < 4; ++a) { double v = 0.0; for (b = 0; b < 4; ++b) v += u[4 * b + a] * x[(4 * (k - 1) + b) * m + r]; out[a] += v; }
  }
}
/* B^-1 b through the tangent spaces (TangentBand.solve): b and out (nf, 5, m); work (nf, 7, m). */
int rodopt_tangent_solve(long long nf, long long m, const double* D, const double* U, const double* n2q, const double* T,
                         const double* lu, const int* piv, const double* bb, double* out, double* work) {
  long long k, r;
  int a, i;
  double* W = work;               /* (nf, 4, m): n2q_k bmu_k / |n2q_k|^2 */
  double* y = work + 4 * nf * m;  /* (3 nf, m): T^T (bq - H W), then theta */
  double* dq = W;                 /* W, once read, becomes dq = T theta + W (nf, 4, m) */
  double hx[4];
  for (k = 0; k < nf; ++k) {
    const double* n = n2q + 4 * k;
    double s = 1.0 / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3]);
    for (r = 0; r < m; ++r) { double c = bb[(5 * k + 4) * m + r] * s; for (a = 0; a < 4; ++a) W[(4 * k + a) * m + r] = n[a] * c; }
  }
  for (k = 0; k < nf; ++k) {
    const double* t = T + 12 * k;
    for (r = 0; r < m; ++r) {
      rodopt_hq(nf, m, D, U, W, k, r, hx);
      for (a = 0; a < 4; ++a) hx[a] = bb[(5 * k + a) * m + r] - hx[a];
      for (i = 0; i < 3; ++i) y[(3 * k + i) * m + r] = t[i] * hx[0] + t[3 + i] * hx[1] + t[6 + i] * hx[2] + t[9 + i] * hx[3];
    }
  }
  if (rodopt_gbtrs(3 * nf, 5, 5, lu, piv, m, y)) return 1;
  for (k = 0; k < nf; ++k) {
    const double* t = T + 12 * k;
    for (r = 0; r < m; ++r)
      for (a = 0; a < 4; ++a)
        dq[(4 * k + a) * m + r] += t[3 * a] * y[(3 * k) * m + r] + t[3 * a + 1] * y[(3 * k + 1) * m + r] + t[3 * a + 2] * y[(3 * k + 2) * m + r];
  }
  for (k = 0; k < nf; ++k) {
    const double* n = n2q + 4 * k;
    double s = 1.0 / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3]);
    for (r = 0; r < m; ++r) {
      double v = 0.0;
      rodopt_hq(nf, m, D, U, dq, k, r, hx);
      for (a = 0; a < 4; ++a) { double bq = bb[(5 * k + a) * m + r]; out[(5 * k + a) * m + r] = dq[(4 * k + a) * m + r]; v += n[a] * (bq - hx[a]); }
      out[(5 * k + 4) * m + r] = v * s;
    }
  }
  return 0;
}
int rodopt_terms_loop(long long n, const double** in, const long long* stride, double* out) {
  return rodopt_loop(rodopt_element_terms, rodopt_element_terms_work, n, 5, in, stride, out, 24);
}
int rodopt_blocks_loop(long long n, const double** in, const long long* stride, double* out) {
  return rodopt_loop(rodopt_element_blocks, rodopt_element_blocks_work, n, 6, in, stride, out, 48);
}
"""

_COMPILED: dict = {}


class CompiledElements:
    """The generated C of ``_sx_functions(law)`` with its loops over the elements (ctypes)."""

    def __init__(self, path):
        import ctypes

        self._lib = lib = ctypes.CDLL(str(path))
        for name in ("rodopt_terms_loop", "rodopt_blocks_loop"):
            fn = getattr(lib, name)
            fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
            fn.restype = ctypes.c_int
        lib.rodopt_gbtrs.argtypes = [ctypes.c_longlong] * 3 + [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong,
                                                               ctypes.c_void_p]
        lib.rodopt_gbtrs.restype = ctypes.c_int
        lib.rodopt_tangent_band.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 4
        lib.rodopt_tangent_band.restype = ctypes.c_int
        lib.rodopt_tangent_solve.argtypes = [ctypes.c_longlong] * 2 + [ctypes.c_void_p] * 9
        lib.rodopt_tangent_solve.restype = ctypes.c_int
        self._ctypes = ctypes

    def _call(self, name: str, n: int, arrays: list[np.ndarray], width: int, out: np.ndarray | None = None) -> np.ndarray:
        ct = self._ctypes
        arrays = [np.ascontiguousarray(a, dtype=float) for a in arrays]
        ptrs = (ct.c_void_p * len(arrays))(*[a.ctypes.data for a in arrays])
        strides = (ct.c_longlong * len(arrays))(*[a.size // n if n else 0 for a in arrays])
        if out is None or out.shape != (n, width):
            out = np.empty((n, width))
        if getattr(self._lib, name)(n, ptrs, strides, out.ctypes.data) != 0:
            raise RuntimeError(f"the compiled element functions failed ({name})")
        return out

    def terms(self, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray) -> np.ndarray:
        """(N, 24): W, T, dW/dqa, dW/dqb, vec dT/dqa per element."""
        return self._call("rodopt_terms_loop", len(h), [qa, qb, h, k, uhat], 24)

    def blocks(self, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray,
               c: np.ndarray) -> np.ndarray:
        """(N, 48): vec Haa, vec Hab, vec Hbb per element, in an array kept for the next call
        (above 32 MB every fresh array is new memory to fault in: 10^5 elements take 38 MB)."""
        self._blocks = self._call("rodopt_blocks_loop", len(h), [qa, qb, h, k, uhat, c], 48, getattr(self, "_blocks", None))
        return self._blocks

    def gbtrs(self, lu: np.ndarray, kl: int, ku: int, b: np.ndarray, piv: np.ndarray) -> tuple[np.ndarray, int]:
        """LAPACK's dgbtrs (same arguments and outputs as scipy.linalg.lapack.dgbtrs), on a copy of b."""
        n = lu.shape[1]
        lu = np.asfortranarray(lu)
        piv = np.ascontiguousarray(piv, dtype=np.int32)
        x = np.array(b, dtype=float, order="C")
        nrhs = 1 if x.ndim == 1 else x.shape[1]
        info = self._lib.rodopt_gbtrs(n, kl, ku, lu.ctypes.data, piv.ctypes.data, nrhs, x.ctypes.data)
        return x, info

    def tangent_band(self, D: np.ndarray, U: np.ndarray, T: np.ndarray, ab: np.ndarray) -> None:
        """rodopt.variational.banded.tangent_band_storage of T^T D T and T^T U T (its numpy
        twin), written into ``ab`` (nf, 3, 2 KL + KU + 1), C order: the transposed band."""
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (D, U, T)]
        if not (ab.flags.c_contiguous and ab.shape == (len(D), 3, 16)):
            raise ValueError("tangent_band: ab must be C-contiguous (nf, 3, 16)")
        self._lib.rodopt_tangent_band(len(D), *[a.ctypes.data for a in arrays], ab.ctypes.data)

    def tangent_solve(self, D: np.ndarray, U: np.ndarray, n2q: np.ndarray, T: np.ndarray, lu: np.ndarray,
                      piv: np.ndarray, b: np.ndarray) -> np.ndarray:
        """rodopt.variational.banded.TangentBand.solve (its numpy twin) of b (5 nf, m) or (5 nf,)."""
        nf = len(D)
        m = 1 if b.ndim == 1 else b.shape[1]
        D, U, n2q, T, bb = (np.ascontiguousarray(a, dtype=float) for a in (D, U, n2q, T, b))
        lu = np.asfortranarray(lu)
        piv = np.ascontiguousarray(piv, dtype=np.int32)
        out = np.empty(b.shape)
        work = np.empty(7 * nf * m)
        if self._lib.rodopt_tangent_solve(nf, m, D.ctypes.data, U.ctypes.data, n2q.ctypes.data, T.ctypes.data,
                                          lu.ctypes.data, piv.ctypes.data, bb.ctypes.data, out.ctypes.data,
                                          work.ctypes.data) != 0:
            raise RuntimeError("the compiled tangent solve: a zero pivot")
        return out

    def release(self) -> None:
        """Drop the kept output array."""
        self._blocks = None


def compiled_functions(law: Law) -> CompiledElements | None:
    """The generated C of ``_sx_functions(law)`` from the disk cache (rodopt.codegen; compiled
    there the first time), or None where nothing can be compiled (numpy computes the same)."""
    key = repr(law)
    if key not in _COMPILED:
        from pathlib import Path

        from .. import codegen, constitutive

        here = Path(__file__).parent
        try:
            path = codegen.cached_source("elements", key, [here / "compiled_elements.py", here / "elements.py"] + constitutive.sources(),
                                         lambda: (_sx_functions(law), _LOOPS), what="the element functions of the law")
            _COMPILED[key] = CompiledElements(path)
        except (OSError, codegen.CompileError, RuntimeError) as e:
            import logging

            logging.getLogger("rodopt.variational").info("element functions in numpy: %s", str(e).splitlines()[0])
            _COMPILED[key] = None
    return _COMPILED[key]


def release() -> None:
    """Drop the compiled element functions' kept output arrays (after a solve)."""
    for fns in _COMPILED.values():
        if fns is not None:
            fns.release()


def element_terms_compiled(fns: CompiledElements, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray,
                           uhat: np.ndarray) -> dict:
    """``element_terms`` by the compiled element functions (the same numbers to rounding), with
    the inputs ``element_hessian_compiled`` reads in place of the law's terms."""
    N = len(h)
    out = fns.terms(qa, qb, h, k, uhat)
    return {"k": k, "h": h, "qa": qa, "qb": qb, "uhat": uhat, "compiled": fns,
            "W": out[:, 0], "T": out[:, 1:4], "dWa": out[:, 4:8], "dWb": out[:, 8:12],
            "JT": out[:, 12:24].reshape(N, 4, 3).transpose(0, 2, 1)}


def element_hessian_compiled(e: dict, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``element_hessian`` (sigma = 1) by the compiled element functions (views of an array the
    next call overwrites: copy what is kept)."""
    N = len(e["h"])
    out = e["compiled"].blocks(e["qa"], e["qb"], e["h"], e["k"], e["uhat"], c)
    blk = out.reshape(N, 3, 4, 4).transpose(0, 1, 3, 2)  # column-major vec: entry (r, c) at 4 c + r
    return blk[:, 0], blk[:, 1], blk[:, 2]
