"""The quadratic energy with a diagonal stiffness (7.152-7.153): every formula explicit.

    W = 1/2 sum_i K_i w_i^2,  v = K w,  phi(v) = v / K,  W*(v) = sum_i v_i^2 / (2 K_i).
k = (K1, K2, K3). The expressions are written as rodopt always wrote them (the same operations
in the same order), so that a quadratic rod costs and rounds as it did before the general law.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..scene.supports import isotropic_bending
from .law import Law


@dataclass(frozen=True)
class Diagonal(Law):
    """The quadratic energy W = 1/2 sum K_i w_i^2 (7.152-7.153) with k = (K1, K2, K3): every
    formula explicit."""
    kind = "quadratic"

    @property
    def size(self) -> int:
        return 3

    def rows(self, diagonal: np.ndarray, coupling: np.ndarray, s: np.ndarray, parameters: dict, scale: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
        return np.asarray(diagonal, float) / scale[1] if scale[1] != 1.0 else np.asarray(diagonal, float)

    def energy_sx(self, w: ca.SX, k: ca.SX, h: float | ca.SX = 1.0) -> ca.SX:
        return 0.5 * h * ca.dot(k, w**2)

    def moment_sx(self, w: ca.SX, k: ca.SX) -> ca.SX:
        return k * w

    def strain_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return v / k

    def conjugate_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return ca.sum1(v**2 / (2 * k))

    energy_at_moment_sx = conjugate_sx  # W(phi(v)) = W*(v) for a quadratic

    def energy(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return 0.5 * np.sum(np.asarray(k) * np.asarray(w) ** 2, -1)

    def moment(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.asarray(k) * np.asarray(w)

    def hessian(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        k = np.broadcast_to(np.asarray(k, float), np.shape(w))
        return k[..., :, None] * np.eye(3)

    def strain(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.asarray(v) / np.asarray(k)

    def conjugate(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.sum(np.asarray(v) ** 2 / (2 * np.asarray(k)), -1)

    def isotropic(self, k: np.ndarray, radius: float = 1.0) -> bool:
        return isotropic_bending(np.atleast_2d(k))

    def describe(self) -> str:
        return "quadratic (7.152): W = 1/2 sum K_i w_i^2, diagonal stiffness"
