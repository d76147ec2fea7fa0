"""Writhe, twist and link of a rod (Călugăreanu–White–Fuller: Lk = Tw + Wr).

Writhe is the Gauss double integral ``Wr = (1/4π) ∮∮ (r1 - r2)·(dr1 × dr2) / |r1 - r2|³`` of a
closed curve. For a polygon it is a sum over pairs of non-adjacent edges of the solid angle
one edge sees the other sweep (Klenin & Langowski, Biopolymers 54, 2000, eq. 13-16), exact for
the polygon and robust where edges nearly touch. The Gauss linking number of two closed
polygons is the same sum over the pairs of one edge of each, an integer up to rounding.
Twist is ``Tw = (1/2π) ∫ u3 ds`` (``d1'·d2 = u3``), summed from the literal rotations between
neighbouring frames (exact for a uniformly twisted or helical rod).

An open rod has a writhe only once it is closed. rodopt closes a rod whose clamps share one
axis ``a`` (both clamps' ``d3 = a``, both ends on the line through ``r(0)`` along ``a``, ``r(L)``
ahead of ``r(0)``) by the two rays of the axis outside the rod, joined at infinity (Fuller
1978; van der Heijden et al. 2003): the rays are straight and the far join contributes
nothing, so ``Lk = Tw + Wr`` is then the end clamp's literal turn about the axis relative to
the start clamp, divided by 2π, for every shape that neither passes through itself nor
through the rays (each such passage changes Wr by ±2).
"""

from __future__ import annotations

import numpy as np

from ..geometry import quaternion as quat

MAX_EDGES = 800  # above this the polygon is taken through every k-th node (error O((k h)^2))
RAY = 1.0e6  # length of the closing rays, in units of the rod's length (truncation ~ RAY^-2)


def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _unit(v):
    n = np.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    n = np.where(n > 0, n, 1.0)
    return v[0] / n, v[1] / n, v[2] / n


def _asin_dot(x, y):
    return np.arcsin(np.clip(x[0] * y[0] + x[1] * y[1] + x[2] * y[2], -1.0, 1.0))


def _solid_angles(a0, a1, b0, b1) -> np.ndarray:
    """Signed solid angle Ω of each pair of edges (a0->a1, b0->b1), the arguments given as
    component triples of equally shaped arrays; Ω/4π is the pair's share of the Gauss
    integral, zero for edges that share a vertex or are coplanar."""
    r13 = [b0[k] - a0[k] for k in range(3)]
    r14 = [b1[k] - a0[k] for k in range(3)]
    r23 = [b0[k] - a1[k] for k in range(3)]
    r24 = [b1[k] - a1[k] for k in range(3)]
    n1, n2 = _unit(_cross(r13, r14)), _unit(_cross(r14, r24))
    n3, n4 = _unit(_cross(r24, r23)), _unit(_cross(r23, r13))
    omega = _asin_dot(n1, n2) + _asin_dot(n2, n3) + _asin_dot(n3, n4) + _asin_dot(n4, n1)
    c = _cross([b1[k] - b0[k] for k in range(3)], [a1[k] - a0[k] for k in range(3)])
    return omega * np.sign(c[0] * r13[0] + c[1] * r13[1] + c[2] * r13[2])


def _pairs(a0, a1, b0, b1, i, j) -> float:
    """Σ Ω over the pairs (a[i], b[j]), summed in slices of about 2^18 pairs; each slice's
    angles computed 2^13 at a time, whose few dozen temporaries stay in cache (three times as fast
    as whole slices, and the same sums)."""
    total, step, part = 0.0, 1 << 18, 1 << 13
    omega = np.empty(min(step, len(i)))
    for k in range(0, len(i), step):
        ii, jj = i[k:k + step], j[k:k + step]
        for c in range(0, len(ii), part):
            x, y = ii[c:c + part], jj[c:c + part]
            omega[c:c + len(x)] = _solid_angles(a0[:, x], a1[:, x], b0[:, y], b1[:, y])
        total += float(np.sum(omega[:len(ii)]))
    return total


def polygon(points: np.ndarray, max_edges: int = MAX_EDGES) -> tuple[np.ndarray, int]:
    """The points taken through every k-th one (first and last kept) so that at most
    max_edges edges remain, and k."""
    n = len(points) - 1
    k = max(1, -(-n // max_edges))
    idx = np.r_[np.arange(0, n, k), n]
    return points[idx], k


def writhe(points: np.ndarray, *, closed: bool) -> float:
    """Writhe of the polygon through ``points`` ((n, 3)); ``closed``: the last point joins the
    first (give each vertex once: a repeated first point would make a closing edge of zero
    length, whose neighbours' pair is then ill-conditioned)."""
    p = np.asarray(points, float)
    a0 = p if closed else p[:-1]
    a1 = np.roll(p, -1, axis=0) if closed else p[1:]
    m = len(a0)
    i, j = np.triu_indices(m, 2)  # pairs i < j that do not share a vertex ...
    if closed:
        keep = ~((i == 0) & (j == m - 1))  # ... nor the closing one
        i, j = i[keep], j[keep]
    # Ω_ij = Ω_ji: Wr = Σ_{i != j} Ω/4π = Σ_{i < j} Ω/2π
    return _pairs(a0.T, a1.T, a0.T, a1.T, i, j) / (2 * np.pi)


def linking_number(curve_a: np.ndarray, curve_b: np.ndarray) -> float:
    """Gauss linking number of two disjoint closed polygons (points (n, 3) each, the last
    joining the first); an integer up to rounding."""
    a, b = np.asarray(curve_a, float), np.asarray(curve_b, float)
    i, j = (x.ravel() for x in np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij"))
    return _pairs(a.T, np.roll(a, -1, 0).T, b.T, np.roll(b, -1, 0).T, i, j) / (4 * np.pi)


def axis_closure(points: np.ndarray, axis: np.ndarray, ray: float) -> np.ndarray:
    """The open polygon with the two rays of the axis outside it (each one long edge of
    length ``ray``): from r(0) - ray a to r(0), the rod, r(L) to r(L) + ray a."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.vstack([points[0] - ray * a, points, points[-1] + ray * a])


def open_writhe_on_axis(points: np.ndarray, axis: np.ndarray, ray: float | None = None) -> float:
    """Writhe of an open curve whose ends lie on the axis with their tangents along it,
    closed by the axis's rays (the join at infinity adds nothing)."""
    p = np.asarray(points, float)
    length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    return writhe(axis_closure(p, axis, (RAY if ray is None else ray) * length), closed=False)


def frame_turns(q: np.ndarray) -> np.ndarray:
    """Body-frame rotation vectors between consecutive frames, (n-1, 3): the rotation taking
    d_i(q_k) to d_i(q_k+1), in the components of the frame k. For constant strains
    (a helix) it is h u exactly, where the element strain (2/h) q_k+1.B_i q_k is
    2 sin(θ/2)/θ times it; otherwise the two agree to O(h²)."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return quat.to_rotation_vector(quat.multiply(quat.conjugate(q[:-1]), q[1:]))


def twist(q: np.ndarray) -> float:
    """Tw = (1/2π) ∫ u3 ds, from the turns of the frame about d3 between the nodes."""
    return float(np.sum(frame_turns(q)[:, 2])) / (2 * np.pi)
