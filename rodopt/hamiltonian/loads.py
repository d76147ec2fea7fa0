"""Loads along the rod in the Hamiltonian system: the field term f(s).r and the jumps of n.

Derivation (generalising 7.154-7.159 and the integrals 7.160-7.162). A dead force per length
f(s) adds -f.r to the Lagrangian density, which with the constraint r' = d3 (multiplier n)
and q.q' = 0 is
    L = W(u - u^, s) - f.r + n.(r' - d3(q)),   u_i = 2 q'.B_i q.
The Legendre transform in (r', q') with conjugates n and nu (7.149-7.155) gives
    H = W*(m, s) + m.u^ + n.d3(q) + f(s).r                                     (7.154 + f.r)
with m_i = nu.B_i q / 2, and Hamilton's equations
    r'  =  dH/dn  = d3(q),            q'  =  dH/dnu = 1/2 sum_i u_i B_i q,
    n'  = -dH/dr  = -f(s),            nu' = -dH/dq  = 1/2 sum_i u_i B_i nu - (dd3/dq)^T n,
the system (7.159) with n' = 0 replaced by n' = -f: only the n row changes, and the r
equation, the q equation and the nu equation keep their form with n = n(s).
A dead point force P at s_p adds -P.r(s_p): r, q and nu are continuous there, and n jumps,
    n(s_p+) = n(s_p-) - P,
the force balance of a short piece around s_p (n is the force of the s+ side on the s- side).
The balance laws become n' + f = 0, m' + d3 x n = 0 (7.127-7.128), and the body form
(7.145-7.147) is unchanged with n = n(s).

What happens to the integrals (7.160-7.162) along a solution:
  - |q|^2: still an integral (q.q' = 0 by skew-symmetry);
  - m3 for an isotropic rod: still an integral (its derivation uses the q and nu rows only);
  - n: (n + int_0^s f + sum_{s_p <= s} P)' = 0 instead;
  - mbar + r x n: (mbar + r x n)' = mbar' + d3 x n + r x n' = -r x f, and r x n jumps by
    -r(s_p) x P: mbar + r x n + int_0^s r x f + sum_{s_p <= s} r(s_p) x P is constant;
  - the gauge: (nu.q)' = -2 n.d3 as before (Euler: (dd3/dq) q = 2 d3), (r.n)' = d3.n - r.f, so
    (nu.q + 2 r.n)' = -2 r.f and it jumps by -2 r(s_p).P;
  - H: dH/ds = dH/ds|explicit = dW*/ds + m.du^/ds + f'.r, so H is an integral when K, u^ and f
    do not depend on s (a uniform rod under a uniform load), and it jumps by -P.d3 at s_p.

In the dimensionless shooting (rodopt.hamiltonian.material.Scales) f is divided by K0/L^3 and
P by K0/L^2, so that the scaled system is the same expression.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..scene.loads import LoadModel
from .material import Scales

if TYPE_CHECKING:
    import casadi as ca

LOAD = 9  # per interval: f at its start (3), f at its end (3), the jump of n at its end (3)


def density_sx(p: ca.SX, tau: ca.SX) -> ca.SX:
    """f at tau in [0, 1] of an interval from its load parameters p (LOAD): f is linear inside."""
    fa, fb = p[0:3], p[3:6]
    return fa + tau * (fb - fa)


def jump_of(p: ca.SX) -> ca.SX:
    """The change of n where the interval ends (-P of a point load there, else 0)."""
    return p[6:9]


def interval_loads(model: LoadModel, nodes: np.ndarray, scales: Scales) -> np.ndarray:
    """Per interval [nodes_j, nodes_j+1] (physical s, cut at every load breakpoint): the scaled
    f at both ends (right limit at the start, left limit at the end) and the scaled jump -P of
    the point loads at its end, shape (J, LOAD)."""
    a, b = nodes[:-1], nodes[1:]
    per_length = scales.force / scales.length
    fa = model.density(a, side="right") / per_length
    fb = model.density(b, side="left") / per_length
    jump = np.zeros((len(a), 3))
    if len(model.point_s):
        tol = 1e-12 * model.length
        for s, P in zip(model.point_s, model.point_forces):
            j = int(np.argmin(np.abs(b - s)))
            if abs(b[j] - s) > tol:
                raise ValueError(f"a point load at s = {s:g} is not an interval node of the shooting")
            jump[j] -= P / scales.force
    return np.column_stack([fa, fb, jump])


def segment_forces(model: LoadModel, n0: np.ndarray, s: np.ndarray) -> np.ndarray:
    """n at the starts of shooting segments (after a point load there), from n(0)."""
    return model.force_along(n0, s, side="right")


def potential(model: LoadModel, s: np.ndarray, r: np.ndarray, tangent: np.ndarray) -> float:
    """-int f.r ds - sum P.r(s_p) along a sampled solution (``LoadModel.work_along``: O(h^4) in
    the sample spacing; the samples hold the point-load positions and the ends of load ranges)."""
    return -float(model.work_along(s, r, tangent)[-1]) if model.active else 0.0

