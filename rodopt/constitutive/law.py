"""What every constitutive law provides, symbolically (CasADi SX) and in numpy.

A law is the *form* of the strain energy W(w; k) in the strain deviation w = u - u^ (7.148),
with a vector k of P material numbers per point of the rod (the law's ``rows`` say which:
the stiffness, s, the parameters). The form is hashable and holds no numbers, so it keys
the caches of built problems and generated code; the numbers travel as k. Each law gives
    W(w),  v = dW/dw (7.149),  d2W/dw2,  w = phi(v) = (dW/dw)^-1(v) (7.150),
    W*(v) = v.phi(v) - W(phi(v)) (7.151),
and the elastic energy at a moment, W(phi(v)), which the Hamiltonian side integrates.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def solve3_sx(H: ca.SX, r: ca.SX) -> ca.SX:
    """H^-1 r for a symmetric 3x3 SX matrix: by division where H is structurally diagonal
    (exactly v/K for a diagonal quadratic), else by the explicit inverse."""
    if H.sparsity().is_diag():
        return ca.vertcat(*[r[i] / H[i, i] for i in range(3)])
    a, b, c = H[0, 0], H[0, 1], H[0, 2]
    d, e, f = H[1, 1], H[1, 2], H[2, 2]
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * A + b * B + c * C
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    return ca.vertcat(A * r[0] + B * r[1] + C * r[2], B * r[0] + D * r[1] + E * r[2],
                      C * r[0] + E * r[1] + F * r[2]) / det


def solve3(H: np.ndarray, r: np.ndarray) -> np.ndarray:
    """H^-1 r for stacks of symmetric 3x3 matrices (..., 3, 3) and vectors (..., 3); by
    division where every H is diagonal."""
    H, r = np.broadcast_arrays(np.asarray(H, float), np.asarray(r, float)[..., None])
    r = r[..., 0]
    off = H[..., [0, 0, 1], [1, 2, 2]]
    if not np.any(off):
        return r / np.diagonal(H, axis1=-2, axis2=-1)
    return np.linalg.solve(H, r[..., None])[..., 0]


class Law:
    """Interface of a constitutive form; the subclasses are frozen dataclasses."""

    kind: str = ""
    explicit: bool = True  # phi in closed form (a quadratic W)

    @property
    def size(self) -> int:
        """P: material numbers per point."""
        raise NotImplementedError

    def scaled(self) -> "Law":
        """The form of this law in dimensionless variables (w~ = w L, W~ = W L^2/K0): the same
        form for a quadratic, whose numbers simply scale (K/K0)."""
        return self

    def rows(self, diagonal: np.ndarray, coupling: np.ndarray, s: np.ndarray, parameters: dict,
             scale: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
        """k (n, P) from the stiffness diagonal (n, 3), its off-diagonal (K23, K13, K12) (n, 3)
        and s (n,), in the units ``scale = (length, stiffness)``."""
        raise NotImplementedError

    def diagonal(self, k: np.ndarray) -> np.ndarray:
        """The stiffness diagonal (..., 3) of material rows, in their units (the problem's scale)."""
        return np.asarray(k)[..., :3]

    # -- symbolic (SX) --------------------------------------------------------------------
    def energy_sx(self, w: ca.SX, k: ca.SX, h: float | ca.SX = 1.0) -> ca.SX:
        """h W(w)."""
        raise NotImplementedError

    def moment_sx(self, w: ca.SX, k: ca.SX) -> ca.SX:
        """v = dW/dw (7.149), symbolically."""
        raise NotImplementedError

    def strain_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        """phi(v)."""
        raise NotImplementedError

    def conjugate_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        """W*(v)."""
        raise NotImplementedError

    def energy_at_moment_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        """W(phi(v)): the elastic energy density at the moment v."""
        raise NotImplementedError

    # -- numpy, vectorised over leading axes ------------------------------------------------
    def energy(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        """W(w) at material rows k, in numpy."""
        raise NotImplementedError

    def moment(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        """v = dW/dw (7.149) at material rows k, in numpy."""
        raise NotImplementedError

    def hessian(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        """d2W/dw2, (..., 3, 3): what the second variation (stability) reads."""
        raise NotImplementedError

    def strain(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        """w = phi(v) = (dW/dw)^-1(v) (7.150), in numpy."""
        raise NotImplementedError

    def conjugate(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The Legendre transform W*(v) = v.phi(v) - W(phi(v)) (7.151), in numpy."""
        w = self.strain(v, k)
        return np.sum(np.asarray(v) * w, -1) - self.energy(w, k)

    def inverse_residual(self, v: np.ndarray, k: np.ndarray) -> float:
        """max |dW/dw(phi(v)) - v| / |v| with phi as the CasADi graphs compute it: 0 where phi is
        explicit; for a law solved by Newton, how well that Newton did at these moments."""
        return 0.0

    def isotropic(self, k: np.ndarray, radius: float = 1.0) -> bool:
        """W unchanged by every rotation of (w1, w2) at each material row (the spin about d3);
        ``radius``: the strain scale to test at, in the rows' units (an expression's only)."""
        raise NotImplementedError

    def describe(self) -> str:
        """The form in one line (result.json's constitutive.law)."""
        raise NotImplementedError
