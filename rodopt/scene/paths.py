"""Dotted key paths into a scene: 'ends.end.rotation.angle', 'ends.end.force[0]'."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import SceneError

if TYPE_CHECKING:
    from .schema import Scene

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def parse_path(path: str) -> list[str | int]:
    """The parts of a key path: 'ends.end.force[0]' -> ['ends', 'end', 'force', 0]; SceneError
    for anything else."""
    parts: list[str | int] = []
    pos = 0
    for chunk in path.split("."):
        for m in _PART.finditer(chunk):
            parts.append(m.group(1) if m.group(1) else int(m.group(2)))
        rebuilt = "".join(p if isinstance(p, str) else f"[{p}]" for p in parts[pos:])
        if not chunk or rebuilt != chunk:
            raise SceneError(path, "not a key path (expected e.g. ends.end.force[0])")
        pos = len(parts)
    return parts


def get_path(mapping: dict, path: str) -> Any:
    """The value at a key path of a mapping; SceneError where there is no such key."""
    node: Any = mapping
    for part in parse_path(path):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            raise SceneError(path, "no such key in the scene") from None
    return node


def _mirror(mapping: dict, parts: list) -> list | None:
    """The transposed entry of an off-diagonal element of a stiffness matrix (rod.stiffness[i][j],
    rod.stiffness.values[r][i][j]), or None."""
    head = parts[:-2]
    if head not in (["rod", "stiffness"], ["rod", "stiffness", "values", *parts[3:4]]) or len(parts) < 4:
        return None
    i, j = parts[-2], parts[-1]
    if not (isinstance(i, int) and isinstance(j, int)) or i == j:
        return None
    try:
        rows = get_path(mapping, ".".join(str(p) for p in head[:2]) + "".join(
            f".{p}" if isinstance(p, str) else f"[{p}]" for p in head[2:]))
    except SceneError:
        return None
    square = isinstance(rows, list) and len(rows) == 3 and all(isinstance(r, list) and len(r) == 3 for r in rows)
    return head + [j, i] if square else None


def set_path(mapping: dict, path: str, value: Any) -> dict:
    """Set the value at path in place, creating mappings on the way; returns mapping. An
    off-diagonal entry of a stiffness matrix sets its transpose too: the matrix stays symmetric
    (a sweep or a sensitivity can follow a coupling)."""
    parts = parse_path(path)
    mirror = _mirror(mapping, parts)
    if mirror is not None:
        _set(mapping, mirror, path, value)
    return _set(mapping, parts, path, value)


def _set(mapping: dict, parts: list, path: str, value: Any) -> dict:
    node: Any = mapping
    for part, nxt in zip(parts[:-1], parts[1:]):
        if isinstance(part, str):
            if not isinstance(node, dict):
                raise SceneError(path, "no such key in the scene")
            if part not in node or node[part] is None:
                node[part] = [None, None, None] if isinstance(nxt, int) else {}
            node = node[part]
        else:
            if not isinstance(node, list) or part >= len(node):
                raise SceneError(path, "index out of range")
            node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise SceneError(path, "index out of range")
    elif not isinstance(node, dict):
        raise SceneError(path, "no such key in the scene")
    node[last] = value
    return mapping


def replace_path(scene: Scene, path: str, value: Any) -> Scene:
    """A new scene, validated again, from ``scene``'s input with the value at ``path`` replaced."""
    from .build import build_scene

    return build_scene(set_path(scene.raw, path, value))


_UNITS = {"angle": "rad", "angle_deg": "deg", "turns": "turns"}


def unit_of(path: str) -> str | None:
    """The unit a key path's number is in, where the key says it (angles); None otherwise."""
    try:
        last = parse_path(path)[-1]
    except SceneError:
        return None
    return _UNITS.get(last) if isinstance(last, str) else None


def twist_quaternion(scene: Scene, path: str) -> Callable[[float], tuple[str, np.ndarray]] | None:
    """A shortcut for a sweep of a clamp's twist: for ``ends.<start|end>.rotation.<angle|angle_deg|turns>``
    of an axis-angle clamp about +-e3 (the rod's tangent at an unturned clamp), the function
    value -> (the end, the clamp's literal quaternion at that value), by the schema's own
    rotation validator on that rotation alone (bit for bit the quaternion a revalidated scene
    holds; SceneError where the schema refuses the angle). Turning a clamp about its own d3
    leaves d3, hence every symmetry of the supports (``supports.counter_spin``,
    ``rigid_rotations``), the held positions and the loads as they are: only the clamp's
    quaternion changes. None for any other path (those are revalidated)."""
    from .schema import ANGLE_KEYS, _rotation

    parts = parse_path(path)
    if len(parts) != 4 or parts[0] != "ends" or parts[1] not in ("start", "end") or parts[2] != "rotation" \
            or parts[3] not in ANGLE_KEYS:
        return None
    end, key = parts[1], parts[3]
    rotation = getattr(scene.ends, end).rotation
    if rotation is None or rotation.kind != "axis-angle" or rotation.unit != key:
        return None
    if rotation.axis[0] != 0 or rotation.axis[1] != 0:  # about +-e3 alone: d3 stays e3
        return None
    raw = get_path(scene.raw, ".".join(parts[:3]))  # an axis-angle rotation was given as a mapping

    def quaternion(value: float) -> tuple[str, np.ndarray]:
        try:
            q = _rotation({**raw, key: float(value)})["quaternion"]
        except ValueError as e:  # the schema's BelowKey too
            raise SceneError(path, str(e)) from None
        return end, np.asarray(q, float)

    return quaternion
