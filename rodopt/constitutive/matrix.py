"""The quadratic energy with a full symmetric positive-definite stiffness matrix: bend-twist
coupling (a quadratic form of 7.152 with off-diagonal terms).

    W = 1/2 w.K w,  v = K w,  phi(v) = K^-1 v,  W*(v) = 1/2 v.K^-1 v.
k = (K11, K22, K33, K23, K13, K12): the diagonal first (the scale of the problem), then the
off-diagonal entries in the order of the axes they do not involve.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..scene.supports import isotropic_bending
from .law import Law, solve3, solve3_sx


def matrix_sx(k: ca.SX) -> ca.SX:
    """The symmetric 3x3 stiffness matrix of a row k = (K11, K22, K33, K23, K13, K12), in SX."""
    return ca.vertcat(ca.horzcat(k[0], k[5], k[4]), ca.horzcat(k[5], k[1], k[3]), ca.horzcat(k[4], k[3], k[2]))


def matrices(k: np.ndarray) -> np.ndarray:
    """(..., 3, 3) from rows (..., 6)."""
    k = np.asarray(k, float)
    out = np.empty(k.shape[:-1] + (3, 3))
    for (i, j), c in {(0, 0): 0, (1, 1): 1, (2, 2): 2, (1, 2): 3, (0, 2): 4, (0, 1): 5}.items():
        out[..., i, j] = out[..., j, i] = k[..., c]
    return out


@dataclass(frozen=True)
class Coupled(Law):
    """The quadratic energy W = 1/2 w.K w with a full symmetric positive-definite stiffness
    matrix (bend-twist coupling); k = (K11, K22, K33, K23, K13, K12)."""
    kind = "quadratic-matrix"

    @property
    def size(self) -> int:
        return 6

    def rows(self, diagonal: np.ndarray, coupling: np.ndarray, s: np.ndarray, parameters: dict, scale: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
        return np.column_stack([np.asarray(diagonal, float), np.asarray(coupling, float)]) / scale[1]

    def energy_sx(self, w: ca.SX, k: ca.SX, h: float | ca.SX = 1.0) -> ca.SX:
        return 0.5 * h * ca.dot(w, ca.mtimes(matrix_sx(k), w))

    def moment_sx(self, w: ca.SX, k: ca.SX) -> ca.SX:
        return ca.mtimes(matrix_sx(k), w)

    def strain_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return solve3_sx(matrix_sx(k), v)

    def conjugate_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return 0.5 * ca.dot(v, self.strain_sx(v, k))

    energy_at_moment_sx = conjugate_sx

    def energy(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        w = np.asarray(w, float)
        return 0.5 * np.einsum("...i,...ij,...j->...", w, matrices(k), w)

    def moment(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.einsum("...ij,...j->...i", matrices(k), np.asarray(w, float))

    def hessian(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.broadcast_to(matrices(k), np.shape(w) + (3,))

    def strain(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        return solve3(matrices(k), v)

    def conjugate(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        return 0.5 * np.sum(np.asarray(v) * self.strain(v, k), -1)

    def isotropic(self, k: np.ndarray, radius: float = 1.0) -> bool:
        k = np.atleast_2d(k)
        return isotropic_bending(k[:, :3], k[:, 3:])

    def describe(self) -> str:
        return "quadratic with a coupled stiffness matrix: W = 1/2 w.K w (bend-twist coupling)"
