"""How the answers change along a symmetry of the scene: what two routes' derivatives may
differ by without either being wrong.

A scene with a family of equilibria (rodopt.scene.supports: an isotropic rod spinning about
its axis between moment-free ends, a free rigid rotation about a pinned chord or a load's
line, the rotation with counter-spin about the common axis of the clamps of an isotropic
rod) has its member fixed by a gauge, and each route fixes it its own way (the variational
one by a node's half-plane, the shooting one by its unknowns). A change of the scene moves
the members the two gauges hold differently, so the two derivatives of a quantity that is
not invariant (the force's direction about the axis, the moments, the shape) differ by a
multiple of the symmetry's generator; the invariants (|n|, n along the axis, the energy)
agree. The generators, in the outputs of rodopt.sensitivity.outputs:

- a fixed-frame rotation about the axis a through p: dr = a x (r - p), dn = a x n,
  dm = a x m, dq = (a, 0) q / 2 (the rotation applied after q, Hamilton's product);
- the spin of the frames about their d3: dq = q (e3, 0) / 2, nothing else moves;
- the counter-spin: the rotation about a with the frames spun back, the sum of both
  with the spin reversed (the clamps' frames, d3 = a, stay put).
"""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.supports import Supports

_E3 = np.array([0.0, 0.0, 1.0, 0.0])


def _rotation(a: np.ndarray, p: np.ndarray, eq: Equilibrium) -> dict[str, np.ndarray]:
    a = np.asarray(a, float) / np.linalg.norm(a)
    aq = np.r_[a, 0.0]
    r = np.asarray(eq.r, float)
    return {"force": np.cross(a, eq.force), "start_moment": np.cross(a, eq.start_moment),
            "end_moment": np.cross(a, eq.end_moment), "end_position": np.cross(a, eq.end_position - p),
            "end_quaternion": 0.5 * quat.multiply(aq, eq.end_quaternion), "energy": np.array(0.0),
            "r": np.cross(a, r - p), "q": 0.5 * quat.multiply(aq, eq.q)}


def _spin(eq: Equilibrium, sign: float = 1.0) -> dict[str, np.ndarray]:
    zero3 = np.zeros(3)
    return {"force": zero3, "start_moment": zero3, "end_moment": zero3, "end_position": zero3,
            "end_quaternion": sign * 0.5 * quat.multiply(eq.end_quaternion, _E3), "energy": np.array(0.0),
            "r": np.zeros_like(eq.r), "q": sign * 0.5 * quat.multiply(eq.q, _E3)}


def generators(sup: Supports, eq: Equilibrium) -> list[dict[str, np.ndarray]]:
    """The change of every output along each symmetry the supports leave (empty: none)."""
    out = []
    if sup.spin:
        out.append(_spin(eq))
    if sup.rotation_axis is not None:
        out.append(_rotation(sup.rotation_axis, np.asarray(sup.rotation_point, float), eq))
    if sup.counter_axis is not None:
        turn, spin = _rotation(sup.counter_axis, np.asarray(sup.counter_point, float), eq), _spin(eq, -1.0)
        out.append({k: turn[k] + spin[k] for k in turn})
    return out


def gauge_part(difference: dict[str, np.ndarray], gens: list[dict[str, np.ndarray]],
               sizes: dict[str, float]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The multiples c of the generators that best explain a difference of two derivatives
    (least squares with every output measured against its size), and the difference with
    them taken out."""
    if not gens:
        return np.zeros(0), difference
    keys = list(difference)
    A = np.column_stack([np.concatenate([np.ravel(g[k]) / sizes[k] for k in keys]) for g in gens])
    b = np.concatenate([np.ravel(difference[k]) / sizes[k] for k in keys])
    c = np.linalg.lstsq(A, b, rcond=1e-10)[0]
    rest = {k: np.asarray(difference[k], float) - sum(cj * g[k] for cj, g in zip(c, gens)) for k in keys}
    return c, rest
