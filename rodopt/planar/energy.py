"""The discrete energy (7.137) restricted to a plane: one angle per node, in numpy.

On element k with node angles theta_k, theta_k+1 (d = theta_k+1 - theta_k, thetam their mean):
    kappa_k = (2/h) sin(d/2)                 the 3-D strain (2/h) q_k+1.B_a q_k, times sigma
    W_k     = (h/2) K_a (kappa_k - sigma u^_a)^2
    T_k     = h (cos thetam, sin thetam)     the element's share of the chord, plane coordinates
(rodopt.planar.model derives both). With the load potential w . sum T and the held chord rows
R sum T = rho (multipliers nu), the Lagrangian couples neighbouring nodes only: its Hessian is
tridiagonal and the constraint Jacobian has r <= 2 dense rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlanarEnergy:
    """Element data of one planar scene: h, K_a and sigma u^_a per element (arrays of N)."""

    h: np.ndarray
    K: np.ndarray
    ubar: np.ndarray
    load: np.ndarray  # w (N, 2) per element (or (2,)): the load potential sum_k w_k . T_k
    rows: np.ndarray  # R (r x 2)
    target: np.ndarray  # rho (r)

    def strains(self, theta: np.ndarray) -> np.ndarray:
        """The element strains kappa_k = (2/h) sin((theta_k+1 - theta_k)/2), (N,): the 3-D strain of
        (7.137) in the plane."""
        return 2.0 / self.h * np.sin(0.5 * np.diff(theta))

    def elastic(self, theta: np.ndarray) -> float:
        """The elastic energy sum_k (h/2) K_a (kappa_k - sigma u^_a)^2."""
        return float((0.5 * self.h * self.K * (self.strains(theta) - self.ubar) ** 2).sum())

    def chord(self, theta: np.ndarray) -> np.ndarray:
        """chi = sum_k h_k (cos thetam_k, sin thetam_k)."""
        m = 0.5 * (theta[1:] + theta[:-1])
        return np.array([self.h @ np.cos(m), self.h @ np.sin(m)])

    def value(self, theta: np.ndarray) -> float:
        """The energy with the load potential (no constraints)."""
        m = 0.5 * (theta[1:] + theta[:-1])
        w = np.asarray(self.load)  # (2,) or per element (N, 2): the same products either way
        return self.elastic(theta) + float((self.h * (w[..., 0] * np.cos(m) + w[..., 1] * np.sin(m))).sum())

    def constraints(self, theta: np.ndarray) -> np.ndarray:
        """The held chord rows R chi - rho, (r,): zero at an admissible shape."""
        if not len(self.rows):
            return np.zeros(0)
        return self.rows @ self.chord(theta) - self.target

    def derivatives(self, theta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Gradient of the Lagrangian at every node (N+1), its tridiagonal Hessian (diagonal
        N+1, off-diagonal N) and the constraint Jacobian (r x N+1)."""
        d = np.diff(theta)
        m = 0.5 * (theta[1:] + theta[:-1])
        c, s = np.cos(0.5 * d), np.sin(0.5 * d)
        moment = self.K * (2.0 / self.h * s - self.ubar)  # K (kappa - u^)
        dW = moment * c  # dW/dd, dkappa/dd = cos(d/2)/h
        d2W = self.K * c * c / self.h - 0.5 * moment * s  # d2W/dd2
        coeff = np.asarray(self.load) + self.rows.T @ nu  # T's coefficients in L: (2,) or per element (N, 2)
        cm, sm = np.cos(m), np.sin(m)
        dphi = self.h * (-coeff[..., 0] * sm + coeff[..., 1] * cm)  # d(coeff . T)/dthetam
        d2phi = -self.h * (coeff[..., 0] * cm + coeff[..., 1] * sm)
        grad = np.zeros(len(theta))
        grad[:-1] += -dW + 0.5 * dphi
        grad[1:] += dW + 0.5 * dphi
        diag = np.zeros(len(theta))
        diag[:-1] += d2W + 0.25 * d2phi
        diag[1:] += d2W + 0.25 * d2phi
        off = -d2W + 0.25 * d2phi
        jac = np.zeros((len(self.rows), len(theta)))
        if len(self.rows):
            per = 0.5 * self.h * (-np.outer(self.rows[:, 0], sm) + np.outer(self.rows[:, 1], cm))
            jac[:, :-1] += per
            jac[:, 1:] += per
        return grad, diag, off, jac

    def moments(self, theta: np.ndarray) -> np.ndarray:
        """Element moments K (kappa - u^) (planar, about e)."""
        return self.K * (self.strains(theta) - self.ubar)
