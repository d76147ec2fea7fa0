"""Closed-form references for the tests. The shared ones are the library's
(rodopt.references: one copy); the ones only tests use are written here.

Conventions: clamp frames along +z; the buckled elastica lies in the x-z plane bending
toward +x; scipy's parameter m = k^2.
"""

from __future__ import annotations

import numpy as np

from rodopt.references import (  # noqa: F401
    bisshopp_drucker,
    elastica_clamped_clamped,
    elastica_parameter,
    elastica_pinned_pinned,
    helix_frames,
    incomplete_e,
    incomplete_f,
)


def tension_boundary_layer(T: float, beta: float, L: float = 1.0, K: float = 1.0) -> dict:
    """Cantilever clamped along +z with a dead tip force of size T at the angle beta from z in
    the x-z plane, in the limit of strong tension (lambda = sqrt(T/K), lambda L >> 1).

    The tangent angle theta(s) from z obeys K theta'' = -T sin(beta - theta); with phi =
    beta - theta the solution that aligns with the force is the pendulum's separatrix,
    tan(phi/4) = tan(beta/4) exp(-lambda s), so that m(0) = K theta'(0) = 2 sqrt(K T) sin(beta/2)
    and, integrating sin theta and cos theta with ds = -dphi / (2 lambda sin(phi/2)),
        x(L) = L sin(beta) - (2/lambda)(sin(beta) - sin(beta/2)),
        z(L) = L cos(beta) - (2/lambda)(cos(beta) - cos(beta/2)).
    The finite rod's m(L) = 0 differs from the separatrix by O(exp(-lambda L))."""
    lam = np.sqrt(T / K)

    def theta(s):
        return beta - 4 * np.arctan(np.tan(beta / 4) * np.exp(-lam * np.asarray(s)))

    return {
        "lambda": lam,
        "start_moment": 2 * np.sqrt(K * T) * np.sin(beta / 2),
        "tip": np.array([L * np.sin(beta) - 2 / lam * (np.sin(beta) - np.sin(beta / 2)), 0.0,
                         L * np.cos(beta) - 2 / lam * (np.cos(beta) - np.cos(beta / 2))]),
        "theta": theta,
        "force": T * np.array([np.sin(beta), 0.0, np.cos(beta)]),
    }
