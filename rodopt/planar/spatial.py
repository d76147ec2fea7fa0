"""The full 3-D discretisation (7.137) at a planar solution, in numpy: what the planar model
needs to hand its answer to the 3-D pipeline (the multipliers of |q_k| = 1) and to label it
(the second variation sees out-of-plane modes: lateral-torsional buckling).

Element derivatives for the quadratic energy with diagonal stiffness (the planar model's
scope), with u_i = (2/h) qb.B_i qa, W = (h/2) sum K_i (u_i - u^_i)^2 and c.T = h qm^T M qm /
qm^T qm, qm = (qa + qb)/2, M = sum_j c_j A_j (d3_j(q) = q^T A_j q):
    dW/dqa = h sum m_i (2/h) B_i^T qb,  dW/dqb = h sum m_i (2/h) B_i qa      (m = K (u - u^))
    d2W    = h sum K_i grad u_i grad u_i^T + h sum m_i (2/h) [[0, B_i^T], [B_i, 0]]
    phi = f/g: grad = 2Mq/g - 2 f q/g^2,
    hess = 2M/g - 4 (Mq q^T + q q^T M)/g^2 - 2 f I/g^2 + 8 f q q^T/g^3, each qm block / 4.
The same expressions CasADi differentiates in rodopt.variational.elements; a test compares them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat
from ..variational.elements import strains
from ..variational.numeric import strain_gradients

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ..scene.schema import Scene
    from ..variational.solve import VariationalResult

def _ratio(qm, c, hessian: bool = True):
    """phi = qm^T M qm / qm^T qm (M = sum c_j A_j per element): gradient and Hessian in qm
    (the gradient alone, Hessian None, without ``hessian``)."""
    M = np.einsum("kj,jab->kab", c, quat.A)
    Mq = np.einsum("kab,kb->ka", M, qm)
    g = np.sum(qm * qm, 1)[:, None]
    f = np.sum(qm * Mq, 1)[:, None]
    grad = 2 * Mq / g - 2 * f * qm / g**2
    if not hessian:
        return grad, None
    outer = np.einsum("ka,kb->kab", Mq, qm)
    hess = (2 * M / g[:, :, None] - 4 * (outer + outer.transpose(0, 2, 1)) / g[:, :, None] ** 2
            - 2 * (f / g**2)[:, :, None] * np.eye(4) + 8 * (f / g**3)[:, :, None] * np.einsum("ka,kb->kab", qm, qm))
    return grad, hess


def element_gradients(q: np.ndarray, h: np.ndarray, K: np.ndarray, uhat: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d/dqa, d/dqb (N, 4 each) of W + c.T per element (c: (N, 3) or (3,))."""
    qa, qb = q[:-1], q[1:]
    m = K * (strains(qa, qb, h) - uhat)
    ga, gb = strain_gradients(qa, qb, h)
    gphi, _ = _ratio(0.5 * (qa + qb), np.broadcast_to(c, (len(h), 3)), hessian=False)
    da = h[:, None] * np.einsum("ki,kij->kj", m, ga) + 0.5 * h[:, None] * gphi
    db = h[:, None] * np.einsum("ki,kij->kj", m, gb) + 0.5 * h[:, None] * gphi
    return da, db


def element_hessians(q: np.ndarray, h: np.ndarray, K: np.ndarray, uhat: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The 8 x 8 Hessian of W + c.T per element, (N, 8, 8), nodes (qa, qb)."""
    qa, qb = q[:-1], q[1:]
    m = K * (strains(qa, qb, h) - uhat)
    ga, gb = strain_gradients(qa, qb, h)
    G = np.concatenate([ga, gb], 2)  # (N, 3, 8)
    # sum_i K_i G_ia G_ib as ((K_i G_ia) G_ib) summed over i: the three-operand einsum's products in
    # its order (bit for bit), in two thirds of its time
    H = h[:, None, None] * np.einsum("kia,kib->kab", K[:, :, None] * G, G)
    cross = 2 * np.einsum("ki,ilj->klj", m, quat.B)  # h sum m_i (2/h) B_i, rows qb, columns qa
    H[:, 4:, :4] += cross
    H[:, :4, 4:] += cross.transpose(0, 2, 1)
    _, hphi = _ratio(0.5 * (qa + qb), np.broadcast_to(c, (len(h), 3)))
    quarter = 0.25 * h[:, None, None] * hphi
    for a in (slice(0, 4), slice(4, 8)):
        for b in (slice(0, 4), slice(4, 8)):
            H[:, a, b] += quarter
    return H


def node_sum(da: np.ndarray, db: np.ndarray) -> np.ndarray:
    """Node values (N+1, 4) from element contributions at their first and second node."""
    out = np.zeros((len(da) + 1, da.shape[1]))
    out[:-1] += da
    out[1:] += db
    return out


def chord_jacobian(q: np.ndarray, h: np.ndarray, components: Sequence[int]) -> np.ndarray:
    """d (sum_k T_k)_j / d q at every node, (len(components), N+1, 4)."""
    qm = 0.5 * (q[:-1] + q[1:])
    rows = []
    for j in components:
        e = np.zeros(3)
        e[j] = 1.0
        gphi, _ = _ratio(qm, np.broadcast_to(e, (len(h), 3)), hessian=False)
        half = 0.5 * h[:, None] * gphi
        rows.append(node_sum(half, half))
    return np.array(rows).reshape(len(components), len(q), 4)


def hessian_blocks(result: VariationalResult, scene: Scene | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Hessian of the spatial Lagrangian at a VariationalResult, by node blocks of the free
    nodes: (D (nf, 4, 4) diagonal, U (nf-1, 4, 4) upper, chord Jacobian (r, nf, 4)), with the
    2 mu_k I of the unit-norm rows and the multipliers of the chord rows (gauge rows have zero
    multipliers at a critical point: their symmetry leaves the energy unchanged)."""
    from ..variational.nlp import parameter_layout

    lay = result.layout
    off = parameter_layout(lay).offsets
    p = result.p
    N = lay.elements
    h = np.asarray(p[off["h"]])
    K = np.asarray(p[off["material"]]).reshape(N, 3)  # the diagonal law's rows: K1, K2, K3
    uhat = np.asarray(p[off["uhat"]]).reshape(N, 3)
    q = np.asarray(result.equilibrium.q, float)
    rows = lay.row_slices()
    lam = np.asarray(result.lam_g)
    coeff = np.asarray(p[off["w"]], float).reshape(N, 3).copy()  # per element
    for j, c in zip(lay.chord, lam[rows["chord"]]):
        coeff[:, j] += c
    He = element_hessians(q, h, K, uhat, coeff)
    D = np.zeros((N + 1, 4, 4))
    D[:-1] += He[:, :4, :4]
    D[1:] += He[:, 4:, 4:]
    U = He[:, :4, 4:]
    free = lay.free_nodes
    mu = np.zeros(N + 1)
    mu[free] = lam[rows["norm"]]
    D += 2 * mu[:, None, None] * np.eye(4)
    Jc = chord_jacobian(q, h, lay.chord)[:, free] if lay.chord else np.zeros((0, len(free), 4))
    return D[free], U[free[:-1]], Jc
