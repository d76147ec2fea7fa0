"""Moment balance residuals: body form (7.145-7.147) and fixed-frame form (7.127-7.128).

    m' = m x u + (d2.n, -d1.n, 0)        (7.145-7.147, body components)
    n' = 0,  mbar' + d3 x n = 0          (7.127-7.128, fixed components)

Along a Hamiltonian trajectory m' and mbar' come from the flow (7.159) at each sample:
m_i' = (nu'.B_i q + nu.B_i q')/2, mbar_i' = (nu'.F_i q + nu.F_i q')/2. The residual then
measures whether the integrated vector field is the one the balance laws imply (rounding).
On a discrete variational solution the element moments sit at the midpoints; the centred
difference across node k with node values averaged from its two elements is a consistent
second-order form, so its residual falls like h^2 (a test fits it).
"""

from __future__ import annotations

import numpy as np

from ..constitutive import constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Rod


def _rhs(m: np.ndarray, u: np.ndarray, D: np.ndarray, n: np.ndarray) -> np.ndarray:
    """m x u + (d2.n, -d1.n, 0) for body moments m, strains u, directors D (columns d_i)."""
    d1n = D[..., :, 0] @ n
    d2n = D[..., :, 1] @ n
    return np.cross(m, u) + np.stack([d2n, -d1n, np.zeros_like(d1n)], -1)


def hamiltonian_balance(eq: Equilibrium, rod: Rod) -> dict[str, np.ndarray]:
    """Pointwise residuals (len(s), 3) of both forms along a Hamiltonian trajectory."""
    from ..hamiltonian import system

    law = constitutive_of(rod)
    rows, uhat = law.at(eq.s)
    X = system.state(eq.r, eq.q, eq.force, eq.nu)
    f = system.functions(law.law)["vector_field"].map(len(eq.s))
    dX = np.asarray(f(X.T, rows.T, uhat.T)).T
    q, nu, dq, dnu = X[:, 3:7], X[:, 10:14], dX[:, 3:7], dX[:, 10:14]
    dm = 0.5 * (np.einsum("kj,ijl,kl->ki", dnu, quat.B, q) + np.einsum("kj,ijl,kl->ki", nu, quat.B, dq))
    dmbar = 0.5 * (np.einsum("kj,ijl,kl->ki", dnu, quat.F, q) + np.einsum("kj,ijl,kl->ki", nu, quat.F, dq))
    m = system.body_moments(q, nu)
    u = uhat + law.law.strain(m, rows)
    D = quat.directors(q / np.linalg.norm(q, axis=-1, keepdims=True))
    body = dm - _rhs(m, u, D, eq.force)
    fixed = dmbar + np.cross(quat.d3(q), eq.force)
    return {"s": eq.s, "body": body, "fixed": fixed, "force": dX[:, 7:10]}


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
            for k, v in residuals.items() if k != "s"}
