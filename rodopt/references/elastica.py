"""The inflectional elastica between held ends: clamped-clamped and pinned-pinned, first mode.

Planar, in the canonical frame of the package (rod along +e_z, bending toward +e_x), from
the first integral K theta'^2/2 + n.d3 = const (the Hamiltonian H of 7.158 in a plane).
"""

from __future__ import annotations

import numpy as np
from scipy.special import ellipe, ellipj, ellipk

from .elliptic import incomplete_e


def elastica_parameter(D_over_L: float) -> float:
    """m with D/L = 2E(m)/K(m) - 1 (inflectional elastica, first mode)."""
    from scipy.optimize import brentq  # here: importing scipy.optimize costs every run 0.1-0.5 s

    return brentq(lambda m: 2 * ellipe(m) / ellipk(m) - 1 - D_over_L, 1e-14, 1 - 1e-14, xtol=1e-15)


def elastica_clamped_clamped(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First clamped-clamped mode, sin(theta/2) = k sn(lambda s), lambda = 4K(m)/L:
    P L^2/K = 16 K(m)^2, end moment 8 k K(m) K/L, and with theta' = 2 k lambda cn(lambda s)
    the elastic energy int K theta'^2/2 = 8 K lambda (E(m) - (1 - m) K(m))."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    lam = 4 * ellipk(m) / L

    def shape(s):
        sn, cn, dn, ph = ellipj(lam * np.asarray(s), m)
        return np.stack([2 * k / lam * (1 - cn), np.zeros_like(s), -s + 2 / lam * incomplete_e(ph, m)], -1)

    return {
        "m": m,
        "P": 16 * ellipk(m) ** 2 * K / L**2,
        "end_moment": 8 * k * ellipk(m) * K / L,
        "energy": 8 * K * lam * (ellipe(m) - (1 - m) * ellipk(m)),
        "shape": shape,
    }


def elastica_pinned_pinned(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First pinned-pinned mode, sin(theta/2) = k sn(lambda s + K(m)), lambda = 2K(m)/L:
    P L^2/K = 4 K(m)^2, end tangent angle theta(L) = -2 arcsin k, energy
    4 K lambda (E(m) - (1 - m) K(m)); the shape bulges toward +x."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    Km = ellipk(m)
    lam = 2 * Km / L

    def shape(s):
        s = np.asarray(s)
        sn, cn, dn, ph = ellipj(lam * s + Km, m)
        _, _, _, ph0 = ellipj(Km, m)
        return np.stack([-2 * k / lam * cn, np.zeros_like(s), -s + 2 / lam * (incomplete_e(ph, m) - incomplete_e(ph0, m))], -1)

    return {
        "m": m,
        "P": 4 * Km**2 * K / L**2,
        "end_angle": -2 * np.arcsin(k),
        "energy": 4 * K * lam * (ellipe(m) - (1 - m) * Km),
        "shape": shape,
    }
