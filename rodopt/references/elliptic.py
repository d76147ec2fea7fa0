"""Incomplete elliptic integrals by Gauss-Legendre quadrature (scipy's parameter m = k^2).

Not scipy's ``ellipeinc``, which returns wrong values at isolated amplitudes
(scipy 1.17.1: ellipeinc(1.27714625532249, 0.6975955793907668) = 1.3873; the integral is
1.0765).
"""

from __future__ import annotations

import numpy as np
from scipy.special import ellipe

_GL_X, _GL_W = np.polynomial.legendre.leggauss(80)


def _gauss(f, phi):
    """int_0^phi f(t) dt for |phi| <= pi/2 and an analytic integrand, to rounding."""
    phi = np.asarray(phi, float)
    t = 0.5 * phi[..., None] * (_GL_X + 1)
    return 0.5 * phi * np.sum(_GL_W * f(t), -1)


def incomplete_e(phi: np.ndarray | float, m: float) -> np.ndarray | float:
    """E(phi, m), any real phi (reduced by periods of pi)."""
    phi = np.asarray(phi, float)
    n = np.round(phi / np.pi)
    return 2 * n * ellipe(m) + _gauss(lambda t: np.sqrt(1 - m * np.sin(t) ** 2), phi - n * np.pi)


def incomplete_f(phi: np.ndarray | float, m: float) -> np.ndarray | float:
    """F(phi, m) for |phi| <= pi/2, by the same quadrature."""
    return _gauss(lambda t: 1 / np.sqrt(1 - m * np.sin(t) ** 2), phi)
