"""Euler parameters (unit quaternions) and the directors they describe (7.132-7.134).

Convention: ``q = (q1, q2, q3, q4)`` with ``q4`` the scalar part; ``d_i = R(q) e_i`` where
``R(q)`` is the rotation matrix of the Hamilton quaternion, so that ``R(p * q) = R(p) R(q)``.
Every function accepts arrays whose last axis holds the four parameters.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

# Generators of rotation about the body axes d_i (7.134): u_i = 2 q'.B_i q.
B = np.array(
    [
        [[0, 0, 0, 1], [0, 0, 1, 0], [0, -1, 0, 0], [-1, 0, 0, 0]],
        [[0, 0, -1, 0], [0, 0, 0, 1], [1, 0, 0, 0], [0, -1, 0, 0]],
        [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0]],
    ],
    dtype=float,
)

# The tangent director as quadratic forms (7.133): d3_j(q) = q^T A_j q.
A = np.zeros((3, 4, 4))
A[0, 0, 2] = A[0, 2, 0] = A[0, 1, 3] = A[0, 3, 1] = 1.0
A[1, 1, 2] = A[1, 2, 1] = 1.0
A[1, 0, 3] = A[1, 3, 0] = -1.0
A[2] = np.diag([-1.0, -1.0, 1.0, 1.0])

# Generators of rotation about the fixed axes e_i (7.160): mbar_i = nu.F_i q / 2.
F = np.array(
    [
        [[0, 0, 0, 1], [0, 0, -1, 0], [0, 1, 0, 0], [-1, 0, 0, 0]],
        [[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, 0, 0], [0, -1, 0, 0]],
        [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0]],
    ],
    dtype=float,
)

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


# directors and d3 fill their output in place (no moveaxis and stack): they are called a few
# dozen times a solve on a few hundred nodes, where numpy's call overheads are the cost.
def directors(q: np.ndarray) -> np.ndarray:
    """Matrix whose columns are d1, d2, d3 (7.132-7.133); shape (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    q1, q2, q3, q4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    D = np.empty(q.shape[:-1] + (3, 3))
    D[..., 0, 0] = q1**2 - q2**2 - q3**2 + q4**2
    D[..., 1, 0] = 2 * (q1 * q2 + q3 * q4)
    D[..., 2, 0] = 2 * (q1 * q3 - q2 * q4)
    D[..., 0, 1] = 2 * (q1 * q2 - q3 * q4)
    D[..., 1, 1] = -(q1**2) + q2**2 - q3**2 + q4**2
    D[..., 2, 1] = 2 * (q2 * q3 + q1 * q4)
    D[..., :, 2] = d3(q)
    return D


def d3(q: np.ndarray) -> np.ndarray:
    """The tangent director d3(q) (7.133); quadratic, so it scales with |q|^2."""
    q = np.asarray(q, dtype=float)
    q1, q2, q3, q4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3,))
    out[..., 0] = 2 * (q1 * q3 + q2 * q4)
    out[..., 1] = 2 * (q2 * q3 - q1 * q4)
    out[..., 2] = -(q1**2) - q2**2 + q3**2 + q4**2
    return out


def d3_jacobian(q: np.ndarray) -> np.ndarray:
    """The 3x4 matrix dd3/dq of (7.159); shape (..., 3, 4)."""
    q = np.asarray(q, dtype=float)
    q1, q2, q3, q4 = np.moveaxis(q, -1, 0)
    rows = [
        np.stack([q3, q4, q1, q2], -1),
        np.stack([-q4, q3, q2, -q1], -1),
        np.stack([-q1, -q2, q3, q4], -1),
    ]
    return 2.0 * np.stack(rows, -2)


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p*q (scalar last): the rotation q followed by p."""
    p, q = np.broadcast_arrays(np.asarray(p, float), np.asarray(q, float))
    pv, pw = p[..., :3], p[..., 3:]
    qv, qw = q[..., :3], q[..., 3:]
    # the cross product written out: np.cross costs more than the rest of the product
    out = np.empty(p.shape)
    p1, p2, p3, p4 = (p[..., i] for i in range(4))
    q1, q2, q3, q4 = (q[..., i] for i in range(4))
    out[..., 0] = p4 * q1 + q4 * p1 + (p2 * q3 - p3 * q2)
    out[..., 1] = p4 * q2 + q4 * p2 + (p3 * q1 - p1 * q3)
    out[..., 2] = p4 * q3 + q4 * p3 + (p1 * q2 - p2 * q1)
    out[..., 3] = p4 * q4 - (p1 * q1 + p2 * q2 + p3 * q3)
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of 3-vectors (..., 3), broadcast: np.cross's numbers (the same products and
    differences) without its axis handling, which costs more than the product on a few
    hundred nodes."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a2 * b3 - a3 * b2
    out[..., 1] = a3 * b1 - a1 * b3
    out[..., 2] = a1 * b2 - a2 * b1
    return out


def norms(v: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """|v| along the last axis: np.linalg.norm(v, axis=-1)'s numbers (the same squares, sum and
    root) without its dispatch, which costs more than the norm of a few hundred 3-vectors."""
    v = np.asarray(v, float)
    return np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=keepdims))


def conjugate(q: np.ndarray) -> np.ndarray:
    """The conjugate quaternion (-q1, -q2, -q3, q4): the inverse rotation of a unit q."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1
    return q


def from_rotation_vector(omega: np.ndarray) -> np.ndarray:
    """exp map R^3 -> S^3 taken literally: |omega| and |omega| + 2 pi give q and -q."""
    omega = np.asarray(omega, dtype=float)
    angle = np.linalg.norm(omega, axis=-1, keepdims=True)
    # sin(a/2)/a written so that it stays exact as a -> 0
    half_sinc = 0.5 * np.sinc(angle / (2 * np.pi))
    return np.concatenate([omega * half_sinc, np.cos(angle / 2)], -1)


def from_axis_angle(axis: np.ndarray | Sequence[float], angle: float) -> np.ndarray:
    """The unit quaternion of a rotation by ``angle`` about ``axis`` (normalised), taken
    literally: ``angle`` and ``angle + 2 pi`` give q and -q (7.132)."""
    axis = np.asarray(axis, dtype=float)
    return from_rotation_vector(axis / np.linalg.norm(axis) * angle)


def to_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rodopt.geometry.quaternion.from_rotation_vector` with the angle in [0, 2 pi]."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    v, w = q[..., :3], q[..., 3]
    s = np.linalg.norm(v, axis=-1)
    angle = 2 * np.arctan2(s, w)
    scale = np.where(s > 1e-300, angle / np.where(s > 1e-300, s, 1.0), 2.0)
    return v * scale[..., None]


def from_matrix(R: np.ndarray) -> np.ndarray:
    """A unit quaternion (q4 >= 0) with directors(q) == R."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    candidates = np.array([1 + 2 * R[0, 0] - tr, 1 + 2 * R[1, 1] - tr, 1 + 2 * R[2, 2] - tr, 1 + tr])
    i = int(np.argmax(candidates))
    q = np.empty(4)
    q[i] = 0.5 * np.sqrt(candidates[i])
    f = 0.25 / q[i]
    if i == 3:
        q[:3] = f * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    elif i == 0:
        q[1:] = f * np.array([R[1, 0] + R[0, 1], R[0, 2] + R[2, 0], R[2, 1] - R[1, 2]])
    elif i == 1:
        q[[0, 2, 3]] = f * np.array([R[1, 0] + R[0, 1], R[2, 1] + R[1, 2], R[0, 2] - R[2, 0]])
    else:
        q[[0, 1, 3]] = f * np.array([R[0, 2] + R[2, 0], R[2, 1] + R[1, 2], R[1, 0] - R[0, 1]])
    return q if q[3] >= 0 else -q


def frame_angle(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle of the rotation taking frame qa to frame qb (the same for q and -q)."""
    qa = np.asarray(qa, float)
    qb = np.asarray(qb, float)
    both = norms(qa) * norms(qb)  # once: 10^5 samples, 4 ms a norm
    c = np.abs(np.add.reduce(qa * qb, -1)) / both
    s = norms(relative_vector(qa, qb)) / both
    return 2 * np.arctan2(s, c)


def relative_vector(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """The vector part of conj(qa) * qb (..., 3), broadcast: |.| = |qa| |qb| sin(theta/2), theta the
    literal angle from qa to qb, without cancellation near theta = 0. The numbers of
    multiply(conjugate(qa), qb)[..., :3] (the same products and sums; a zero may differ in
    sign) without its scalar part and copies."""
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    a1, a2, a3, a4 = qa[..., 0], qa[..., 1], qa[..., 2], qa[..., 3]
    b1, b2, b3, b4 = qb[..., 0], qb[..., 1], qb[..., 2], qb[..., 3]
    out = np.empty(np.broadcast_shapes(qa.shape[:-1], qb.shape[:-1]) + (3,))
    out[..., 0] = a4 * b1 - b4 * a1 - (a2 * b3 - a3 * b2)
    out[..., 1] = a4 * b2 - b4 * a2 - (a3 * b1 - a1 * b3)
    out[..., 2] = a4 * b3 - b4 * a3 - (a1 * b2 - a2 * b1)
    return out


def body_to_fixed(q: np.ndarray, body: np.ndarray) -> np.ndarray:
    """Fixed-frame components sum_i body_i d_i(q)."""
    return np.einsum("...ij,...j->...i", directors(q), body)


def fixed_to_body(q: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Body components fixed . d_i(q) of fixed-frame vectors: the inverse of body_to_fixed."""
    return np.einsum("...ji,...j->...i", directors(q), fixed)


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along a sequence so that neighbours lie in the same hemisphere of S^3."""
    q = np.array(q, dtype=float)
    flips = np.where(np.sum(q[1:] * q[:-1], -1) < 0, -1.0, 1.0)
    q[1:] *= np.cumprod(flips)[:, None]
    return q
