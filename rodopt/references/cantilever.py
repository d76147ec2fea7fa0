"""The large-deflection cantilever under a dead tip force (Bisshopp & Drucker 1945)."""

from __future__ import annotations

import numpy as np
from scipy.special import ellipe, ellipk

from .elliptic import incomplete_e, incomplete_f


def bisshopp_drucker(alpha: float) -> dict:
    """Cantilever with a dead tip force P perpendicular to the clamp, alpha = P L^2/K
    (Bisshopp & Drucker 1945): sqrt(alpha) = K(m) - F(phi1, m), sin(phi1) = 1/(k sqrt 2);
    tip deflection along the force delta/L = 1 - (2/sqrt(alpha)) (E(m) - E(phi1, m)).

    With 1 + sin(theta) = 2 m sin^2(phi) the tip angle has sin(theta_L) = 2m - 1; the first
    integral K theta'^2/2 = P (sin theta_L - sin theta) gives the tip position along the
    clamp z_L/L = sqrt(2 sin(theta_L)/alpha) and the elastic energy
    P (L sin theta_L - delta)."""

    def phi1(m):
        return np.arcsin(min(1.0, 1 / np.sqrt(2 * m)))

    f = lambda m: ellipk(m) - incomplete_f(phi1(m), m) - np.sqrt(alpha)  # noqa: E731
    from scipy.optimize import brentq

    m = brentq(f, 0.5 + 1e-15, 1 - 1e-15, xtol=1e-16)
    delta = 1 - 2 / np.sqrt(alpha) * (ellipe(m) - incomplete_e(phi1(m), m))
    sin_tip = 2 * m - 1
    return {
        "m": m,
        "delta_over_L": delta,
        "along_over_L": np.sqrt(2 * sin_tip / alpha),
        "tip_angle": np.arcsin(sin_tip),
        "energy_over_PL": sin_tip - delta,
    }
