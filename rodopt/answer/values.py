"""The numbers an answer gives, read off an equilibrium, and how they are combined.

Where the scene's equilibria come in a family turned about an axis (an isotropic rod clamped
along it: the counter-spin, or a rigid rotation about a pinned chord), each solve's gauge
picks its own member, at an angle that differs between meshes by O(h^2). Vectors across
the axis are then compared and extrapolated in each solution's own basis about the axis
(``rodopt.geometry.bending_plane.bending_basis``) and carried back into the basis of the finest one.
"""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..geometry.bending_plane import bending_basis
from ..scene.schema import Scene
from ..scene.supports import supports_of

MEASURES = ("force", "start_moment", "end_moment", "end_position", "end_quaternion", "energy")


def values_of(eq: Equilibrium) -> dict[str, np.ndarray | float]:
    """force, start_moment, end_moment, end_position (fixed frame), end_quaternion (literal,
    unit), elastic energy."""
    q = np.asarray(eq.end_quaternion, float)
    return {
        "force": np.asarray(eq.force, float).copy(),
        "start_moment": np.asarray(eq.start_moment, float).copy(),
        "end_moment": np.asarray(eq.end_moment, float).copy(),
        "end_position": np.asarray(eq.end_position, float).copy(),
        "end_quaternion": q / np.linalg.norm(q),
        "energy": float(eq.energy),
    }


def family_axis(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """(axis, point) of the family of turned equilibria the gauges pick a member of, or None."""
    sup = supports_of(scene)
    if sup.counter_axis is not None:
        return np.asarray(sup.counter_axis, float), np.asarray(sup.counter_point, float)
    if sup.rotation_axis is not None:
        return np.asarray(sup.rotation_axis, float), np.asarray(sup.rotation_point, float)
    return None


def basis_of(eq: Equilibrium, family: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """The solution's own orthonormal basis (columns) about the family's axis; I without one."""
    if family is None:
        return np.eye(3)
    axis, point = family
    d = eq.r - point
    perp = d - np.outer(d @ axis, axis)
    if float(np.linalg.norm(perp, axis=1).max()) < 1e-12 * max(1.0, float(np.abs(eq.r).max())):
        return np.eye(3)  # on the axis: every member is the same
    return bending_basis(eq.r, axis, point)


def to_basis(v: dict, basis: np.ndarray, point: np.ndarray) -> dict:
    """Values expressed in ``basis`` (positions about ``point``)."""
    qb = quat.from_matrix(basis)
    out = dict(v)
    for k in ("force", "start_moment", "end_moment"):
        out[k] = basis.T @ v[k]
    out["end_position"] = basis.T @ (v["end_position"] - point)
    out["end_quaternion"] = quat.multiply(quat.conjugate(qb), v["end_quaternion"])
    return out


def from_basis(v: dict, basis: np.ndarray, point: np.ndarray) -> dict:
    """The measures given in the solution's own basis (rodopt.answer.values.to_basis) back in the fixed
    frame: vectors turned by the basis, the end position moved back by the point, the end frame
    turned back."""
    qb = quat.from_matrix(basis)
    out = dict(v)
    for k in ("force", "start_moment", "end_moment"):
        out[k] = basis @ v[k]
    out["end_position"] = point + basis @ v["end_position"]
    q = quat.multiply(qb, v["end_quaternion"])
    out["end_quaternion"] = q / np.linalg.norm(q)
    return out


def aligned(scene: Scene, solutions: list[Equilibrium]) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """The values of several solutions of one scene in their own bases about the family axis
    (the fixed frame without a family), with the basis and point of the last one."""
    family = family_axis(scene)
    point = np.zeros(3) if family is None else family[1]
    out = []
    basis = np.eye(3)
    for eq in solutions:
        basis = basis_of(eq, family)
        out.append(to_basis(values_of(eq), basis, point))
    return out, basis, point


def difference(name: str, a: np.ndarray | float, b: np.ndarray | float) -> float:
    """|a - b| for a measure; the frame angle (radians, sign-aware: literal quaternions a turn
    apart differ by 2 pi) for end_quaternion."""
    if name == "end_quaternion":
        a, b = np.asarray(a, float), np.asarray(b, float)
        half = np.linalg.norm(quat.multiply(quat.conjugate(a / np.linalg.norm(a)), b / np.linalg.norm(b))[:3])
        dot = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
        return float(2 * np.arctan2(half, dot))
    return float(np.linalg.norm(np.asarray(a, float) - np.asarray(b, float)))
