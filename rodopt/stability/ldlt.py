"""A symmetric block tridiagonal matrix (3 x 3 blocks, one per free node: the reduced second
variation of the discrete energy (7.137), rodopt.stability.reduced) minus a shift, factored
as L Delta L^T in its natural order by generated C: its inertia and its solves in one O(n) pass
each, where a C compiler exists (rodopt.codegen's cache); where none does, the numpy cyclic
reduction of rodopt.stability.blocks and LAPACK's banded LU do the same work.

The factorisation and its solve are rodopt.block_ldlt's C (the pivots S_k are the discrete
Riccati matrices of the inertia count, rodopt.stability.inertia; the inertia of each from the
signs of its leading principal minors, as ``blocks._pivot_blocks``). A solve reads S_k^-1 and W_k
(18 numbers a node, 14 MB at 10^5 nodes) where LAPACK's banded LU of the same matrix reads its
16-row band twice (38 MB): the shift-invert Lanczos is bound by that memory traffic.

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

from ..block_ldlt import MAX_GROWTH, SOURCE
from .blocks import PivotError

_LIB: list = []  # [the ctypes library or None], loaded on first use


def _library():
    """The compiled factor and solve (rodopt.codegen's disk cache), None where nothing compiles."""
    if not _LIB:
        import ctypes
        import logging
        from pathlib import Path

        from .. import codegen

        try:
            sources = [Path(__file__), Path(__file__).parents[1] / "block_ldlt.py"]
            path = codegen.cached_source("blockldl", "3x3", sources, lambda: ([], SOURCE), what="the block LDL^T of the label")
            lib = ctypes.CDLL(str(path))
        except (OSError, codegen.CompileError) as e:
            logging.getLogger("rodopt.stability").info("block LDL^T in numpy: %s", str(e).splitlines()[0])
            lib = None
        if lib is not None:
            p, ll = ctypes.c_void_p, ctypes.c_longlong
            lib.rodopt_bldl_factor.argtypes = [ll, p, p, ctypes.c_double, p, p, p, p]
            lib.rodopt_bldl_factor.restype = ll
            lib.rodopt_bldl_solve.argtypes = [ll, p, p, ll, ll, p]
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
        if self._lib.rodopt_bldl_solve(self.n, self.Sinv.ctypes.data, self.W.ctypes.data, nrhs, 3, x.ctypes.data):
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
