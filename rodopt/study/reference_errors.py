"""Errors of an equilibrium against the closed form its scene names (rodopt.scene.reference)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat
from ..geometry.bending_plane import bending_basis
from ..scene.reference import ReferenceSolution

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium


def measured(eq: Equilibrium, ref: ReferenceSolution) -> dict[str, np.ndarray | float]:
    """The equilibrium's values of the reference's measures (in the reference's frame)."""
    basis = bending_basis(eq.r, ref.chord, ref.axis_point) if ref.plane_from_solution else np.eye(3)
    origin = eq.r[0] if ref.axis_point is None else ref.axis_point
    out: dict = {}
    if ref.force is not None:
        out["force"] = basis.T @ eq.force
    if ref.moment is not None:
        out["moment"] = basis.T @ eq.start_moment
    if ref.position is not None:
        out["position"] = basis.T @ (eq.end_position - origin) if ref.plane_from_solution else eq.end_position
    if ref.frame is not None:
        out["frame"] = (basis.T @ quat.d3(eq.end_quaternion)) if ref.frame_kind == "tangent" else eq.end_quaternion
    if ref.energy is not None:
        out["energy"] = eq.energy
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


def error_of(name: str, value: np.ndarray | float, ref: ReferenceSolution) -> float:
    """The error of ``value`` in measure ``name`` against the reference: a distance, or the angle
    between frames (between tangents where only the tangent is prescribed)."""
    exact = getattr(ref, name)
    if name == "frame":
        return _angle(value, exact) if ref.frame_kind == "tangent" else float(quat.frame_angle(value, exact))
    return float(np.linalg.norm(np.asarray(value, float) - np.asarray(exact, float)))


def reference_errors(eq: Equilibrium, ref: ReferenceSolution) -> dict[str, float]:
    """Absolute errors: |n - n*|, |m(0) - m*(0)|, |r(L) - r*(L)|, the end frame's angle
    (radians) and |E - E*|, for the measures the reference fixes."""
    return {k: error_of(k, v, ref) for k, v in measured(eq, ref).items()}
