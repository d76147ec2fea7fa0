"""Moment balance residuals: body form (7.145-7.147) and fixed-frame form (7.127-7.128).

    m' = m x u + (d2.n, -d1.n, 0)        (7.145-7.147, body components)
    n' = 0,  mbar' + d3 x n = 0          (7.127-7.128, fixed components)

Both are measured on the samples a solution carries, never on the equations that produced
it. Along a Hamiltonian trajectory (its samples at s_k, as integrated):
  - fixed frame, integrated between neighbouring samples: since r' = d3 and n' = 0,
    mbar(s_k+1) - mbar(s_k) + (r(s_k+1) - r(s_k)) x n = 0 exactly for any spacing, so the
    residual (per unit length) is the integrator's error and nothing else;
  - body frame, by second-order centred differences of the sampled m (non-uniform spacing):
    the residual carries the difference formula's O(h^2) error besides (stencils across a
    breakpoint of the material tables, where u jumps, are left out).
On a discrete variational solution the element moments sit at the midpoints; the centred
difference across node k with node values averaged from its two elements is a consistent
second-order form, so its residual falls like h^2 (a test fits it).
"""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Rod
from . import material


def _rhs(m: np.ndarray, u: np.ndarray, D: np.ndarray, n: np.ndarray) -> np.ndarray:
    """m x u + (d2.n, -d1.n, 0) for body moments m, strains u, directors D (columns d_i)."""
    d1n = np.einsum("...i,...i->...", D[..., :, 0], n)
    d2n = np.einsum("...i,...i->...", D[..., :, 1], n)
    return np.cross(m, u) + np.stack([d2n, -d1n, np.zeros_like(d1n)], -1)


def _centred_derivative(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dv/ds at the interior samples, second order on a non-uniform grid."""
    a, b = np.diff(s)[:-1, None], np.diff(s)[1:, None]  # h-, h+
    return (a**2 * v[2:] - b**2 * v[:-2] + (b**2 - a**2) * v[1:-1]) / (a * b * (a + b))


def hamiltonian_balance(eq: Equilibrium, rod: Rod) -> dict[str, np.ndarray]:
    """Residuals along a sampled trajectory: body form at the interior samples (centred
    differences), fixed form and n' per interval between neighbouring samples (exact)."""
    s = np.asarray(eq.s, float)
    q = eq.q / np.linalg.norm(eq.q, axis=-1, keepdims=True)
    n_along = np.asarray(eq.extras.get("n_along", np.tile(eq.force, (len(s), 1))), float)
    n = np.asarray(eq.force, float)
    K, uhat = material.at(rod, s)
    u = uhat + eq.m / K
    D = quat.directors(q[1:-1])
    body = _centred_derivative(s, eq.m) - _rhs(eq.m[1:-1], u[1:-1], D, n_along[1:-1])
    # a stencil across a breakpoint of the material tables differentiates a kink (u jumps)
    from ..hamiltonian.material import breakpoints

    breaks = breakpoints(rod)
    if len(breaks):
        across = np.any((breaks[None, :] > s[:-2, None]) & (breaks[None, :] < s[2:, None]), axis=1)
        body = body[~across]
        s_body = s[1:-1][~across]
    else:
        s_body = s[1:-1]
    h = np.diff(s)[:, None]
    mbar = quat.body_to_fixed(q, eq.m)
    fixed = (np.diff(mbar, axis=0) + np.cross(np.diff(eq.r, axis=0), n)) / h
    force = np.diff(n_along, axis=0) / h
    return {"s": s_body, "body": body, "fixed": fixed, "force": force, "s_fixed": 0.5 * (s[1:] + s[:-1])}


def discrete_balance(eq: Equilibrium) -> dict[str, np.ndarray]:
    """Centred finite-difference residuals at the interior nodes of a discrete solution."""
    ex = eq.extras
    s_mid, m_mid, u_mid = ex["s_mid"], ex["m_mid"], ex["u_mid"]
    h = np.diff(s_mid)
    qn = eq.q / np.linalg.norm(eq.q, axis=-1, keepdims=True)
    inner = qn[1:-1]
    D = quat.directors(inner)
    dm = (m_mid[1:] - m_mid[:-1]) / h[:, None]
    m_node = 0.5 * (m_mid[1:] + m_mid[:-1])
    u_node = 0.5 * (u_mid[1:] + u_mid[:-1])
    body = dm - _rhs(m_node, u_node, D, eq.force)
    qm = quat.make_continuous(eq.q)
    q_mid = 0.5 * (qm[1:] + qm[:-1])
    mbar_mid = quat.body_to_fixed(q_mid / np.linalg.norm(q_mid, axis=-1, keepdims=True), m_mid)
    fixed = (mbar_mid[1:] - mbar_mid[:-1]) / h[:, None] + np.cross(quat.d3(inner), eq.force)
    return {"s": eq.s[1:-1], "body": body, "fixed": fixed, "force": np.zeros((len(inner), 3))}


def balance(eq: Equilibrium, rod: Rod) -> dict[str, np.ndarray]:
    """The residuals appropriate to how the equilibrium was computed."""
    if eq.method == "hamiltonian" or "m_mid" not in eq.extras:
        return hamiltonian_balance(eq, rod)
    return discrete_balance(eq)


def largest(residuals: dict[str, np.ndarray]) -> dict[str, float]:
    """Max over s of the Euclidean norm of each form."""
    return {k: float(np.max(np.linalg.norm(v, axis=-1))) if len(v) else 0.0
            for k, v in residuals.items() if not k.startswith("s")}
