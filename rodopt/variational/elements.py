"""One element of the discretised energy (7.137), written once in CasADi SX.

On element [s_k, s_k+1] with node parameters qa = q_k, qb = q_k+1 and length h:
  q' ~ (qb - qa)/h, q ~ (qa + qb)/2, so by the skew-symmetry of B_i
  u_i = 2 q'.B_i q ~ (2/h) qb.B_i qa                                    (7.134)
  W   = h W(u - u^; k)  (the rod's constitutive law, rodopt.constitutive; for the
        quadratic (7.130) (h/2) sum K_i (u_i - u^_i)^2)
  T   = h d3(qm)/|qm|^2, qm = (qa + qb)/2  (the element's share of r(L) - r(0), 7.140)
Every quantity is a midpoint rule, so the discretisation error expands in even powers of h.
k holds the law's material numbers of the element (``Law.rows``).
Dead loads add w.T per element (w: the load carried beyond the element, rodopt.variational.loads).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..constitutive import Diagonal, Law
from ..geometry.quaternion import A, B, d3
from ..geometry.symbolic import d3_sx

ORDER = 2  # declared order of the discretisation; tests fit it.

# Upper-triangular entries of a 4x4 block in compressed-column order.
TRIU4 = [(r, c) for c in range(4) for r in range(c + 1)]


def strains_sx(qa: ca.SX, qb: ca.SX, h: ca.SX | float) -> ca.SX:
    """The element strains u_i = (2/h) q_{k+1}.B_i q_k at the midpoint (7.134 discretised), in
    CasADi symbols."""
    return ca.vertcat(*[2 / h * ca.dot(qb, ca.mtimes(ca.DM(Bi), qa)) for Bi in B])


def element_sx(law: Law, qa: ca.SX, qb: ca.SX, h: ca.SX, K: ca.SX, uh: ca.SX) -> tuple[ca.SX, ca.SX]:
    """One element's energy W_e = h W(u - u^; K) and tangent integral T_e = h d3(qm)/|qm|^2
    (qm the midpoint quaternion) of (7.137), in CasADi symbols."""
    W = law.energy_sx(strains_sx(qa, qb, h) - uh, K, h)
    qm = 0.5 * (qa + qb)
    return W, h * d3_sx(qm) / ca.dot(qm, qm)


@lru_cache(maxsize=None)
def element_functions(law: Law = Diagonal()) -> dict[str, ca.Function]:
    qa, qb = ca.SX.sym("qa", 4), ca.SX.sym("qb", 4)
    h = ca.SX.sym("h")
    K, uh = ca.SX.sym("K", law.size), ca.SX.sym("uh", 3)
    w, c = ca.SX.sym("w", 3), ca.SX.sym("c", 3)
    sigma = ca.SX.sym("sigma")
    n = ca.SX.sym("n", 3)
    z = ca.vertcat(qa, qb)

    u = strains_sx(qa, qb, h)
    W, T = element_sx(law, qa, qb, h, K, uh)

    objective = W + ca.dot(w, T)
    grad = ca.gradient(objective, z)
    JT = ca.jacobian(T, z)
    H, _ = ca.hessian(sigma * W + ca.dot(c, T), z)
    Haa = ca.vertcat(*[H[r, col] for r, col in TRIU4])
    Hab = ca.vec(H[0:4, 4:8])
    Hbb = ca.vertcat(*[H[4 + r, 4 + col] for r, col in TRIU4])

    # Discrete Legendre transforms of L_d = W - n.T: the conjugate nu at either node.
    Ld = W - ca.dot(n, T)
    pa = -ca.gradient(Ld, qa)
    pb = ca.gradient(Ld, qb)

    return {
        "value": ca.Function("element_value", [qa, qb, h, K, uh], [W, T], ["qa", "qb", "h", "K", "uh"], ["W", "T"]),
        "gradient": ca.Function("element_gradient", [qa, qb, h, K, uh, w], [grad[0:4], grad[4:8]]),
        "tangent_jacobian": ca.Function("element_tangent_jacobian", [qa, qb, h], [ca.vec(JT[:, 0:4]), ca.vec(JT[:, 4:8])]),
        "hessian": ca.Function("element_hessian", [qa, qb, h, K, uh, sigma, c], [Haa, Hab, Hbb]),
        "strains": ca.Function("element_strains", [qa, qb, h], [u]),
        "legendre": ca.Function("element_legendre", [qa, qb, h, K, uh, n], [pa, pb]),
    }


# B_i (7.134) and A_j laid out for one matrix product over all elements (numpy's three-operand
# einsums over them loop per element: 5x slower at 10^5 elements)
B_LJ = B.transpose(1, 0, 2).reshape(4, 12)  # [l, (i, j)] = B_i[l, j]
B_JL = B.transpose(2, 0, 1).reshape(4, 12)  # [l, (i, j)] = B_i[j, l]
B_FLAT = B.reshape(3, 16)
A_FLAT = A.reshape(3, 16)  # d3_j(q) = q^T A_j q


def strains(qa: np.ndarray, qb: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Element strains (N, 3) from node parameters (N, 4), numpy version of strains_sx."""
    Bqa = (np.asarray(qa, float) @ B_JL).reshape(len(qa), 3, 4)  # B_i qa
    return (2.0 / np.asarray(h))[:, None] * np.einsum("kij,kj->ki", Bqa, qb)


def tangents(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Element unit tangents d3(qm)/|qm|^2 (N, 3)."""
    qm = 0.5 * (qa + qb)
    return d3(qm) / np.add.reduce(qm * qm, -1, keepdims=True)  # np.sum's numbers without its dispatch


def legendre(qa: np.ndarray, qb: np.ndarray, h: np.ndarray, m: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete Legendre transforms of L_d = W - n.T at both nodes of every element, (N, 4)
    each: numpy version of element_functions()["legendre"] (no SX to build after a solve),
    from the element moments m = dW/dw(u - u^) (7.149); n is one force (3,) or the force on
    each element (N, 3), loads along the rod.
    dW/dqa = 2 sum m_i B_i^T qb, dW/dqb = 2 sum m_i B_i qa, and
    dT/dqa = dT/dqb = (h/2) (J(qm)/|qm|^2 - 2 d3(qm) qm^T/|qm|^4)."""
    h = np.asarray(h, float)
    N = len(h)
    M = (np.asarray(m, float) @ B_FLAT).reshape(N, 4, 4)  # sum_i m_i B_i
    dWa = 2 * np.einsum("kl,klj->kj", qb, M)
    dWb = 2 * np.einsum("kjl,kl->kj", M, qa)
    qm = 0.5 * (qa + qb)
    s = np.add.reduce(qm * qm, -1, keepdims=True)  # np.sum's numbers without its dispatch
    n = np.asarray(n, float)
    if n.shape != qm.shape[:1] + (3,):
        n = np.broadcast_to(n, qm.shape[:1] + (3,))
    nJ = 2 * np.einsum("kab,kb->ka", (n @ A_FLAT).reshape(N, 4, 4), qm)  # n^T dd3/dq = 2 (sum_j n_j A_j) qm
    dnT = 0.5 * h[:, None] * (nJ / s - 2 * np.add.reduce(d3(qm) * n, -1)[:, None] * qm / s**2)
    return -(dWa - dnT), dWb - dnT
