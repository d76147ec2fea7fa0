"""The clamps' rotations in words: radians, degrees and turns, and a note where an angle in
radians is so large that degrees were probably meant."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import quaternion as quat
from .schema import Rotation, Scene

# More than two turns given in radians: still legal (twisting experiments count turns), but
# 'angle: 180' with degrees in mind is the usual reason, and it fails only after a long solve.
LARGE_ANGLE = 4 * math.pi


def _num(x: float) -> str:
    return f"{x:.6g}"


def describe_rotation(rot: Rotation) -> str:
    """'3.14159 rad = 180 deg = 0.5 turns about [0, 0, 1]' (the literal angle, as given)."""
    if rot.kind == "identity":
        return "identity (0 rad = 0 deg = 0 turns)"
    if rot.kind == "axis-angle":
        a, axis, how = rot.angle, np.asarray(rot.axis), ""
    else:
        omega = np.asarray(rot.rotation_vector)
        a = float(np.linalg.norm(omega))
        axis = omega / a if a > 0 else np.array([0.0, 0.0, 1.0])
        how = f"quaternion {[round(x, 6) for x in rot.quaternion]}: "
    axis_text = "[" + ", ".join(_num(x + 0.0) for x in axis) + "]"
    return f"{how}{_num(a)} rad = {_num(math.degrees(a))} deg = {_num(a / (2 * math.pi))} turns about {axis_text}"


def angle_notes(scene: Scene) -> list[str]:
    """One line per clamp whose ``angle:`` (radians) exceeds LARGE_ANGLE."""
    notes = []
    for name in ("start", "end"):
        rot = getattr(scene.ends, name).rotation
        if rot is not None and rot.unit == "angle" and abs(rot.angle) > LARGE_ANGLE:
            notes.append(f"ends.{name}.rotation.angle = {rot.value:g} rad = {rot.value / (2 * math.pi):.3g} turns; "
                         f"for degrees use angle_deg")
    return notes


def relative_turn(scene: Scene, axis: np.ndarray) -> float | None:
    """The end clamp's literal rotation relative to the start clamp about ``axis`` (radians),
    when both rotations are about that axis (or the identity); None otherwise."""
    total = 0.0
    for sign, name in ((-1.0, "start"), (1.0, "end")):
        rot = getattr(scene.ends, name).rotation
        if rot is None:
            return None
        omega = np.asarray(rot.rotation_vector, float)
        if np.linalg.norm(np.cross(omega, axis)) > 1e-12 * max(1.0, np.linalg.norm(omega)):
            return None
        total += sign * float(omega @ axis)
    return total


def relative_turn_mod(scene: Scene, axis: np.ndarray) -> float | None:
    """The same from the quaternions alone (known modulo 4 pi), for clamps given otherwise."""
    q0 = np.asarray(scene.ends.start.rotation.quaternion)
    q1 = np.asarray(scene.ends.end.rotation.quaternion)
    rel = quat.multiply(q1, quat.conjugate(q0))  # fixed-frame rotation from start to end clamp
    if np.linalg.norm(np.cross(rel[:3], axis)) > 1e-9:
        return None
    return 2 * math.atan2(float(rel[:3] @ axis), float(rel[3]))
