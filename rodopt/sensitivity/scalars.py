"""The numbers of a scene that an equilibrium can be differentiated by, or fitted to data.

A scalar is named by its key path (``rodopt.scene.paths``): ``ends.end.force[0]``,
``rod.stiffness[1]``, ``rod.intrinsic_strains.values[2][0]`` (a table's value at its third
breakpoint), ``ends.end.rotation.angle``, ``rod.length``. It must be written in the scene
(an omitted force is not a number there) and must be a number the equilibrium depends on:
the settings of the solve, of the cross-check, of the pictures and the mesh size are not.

A scene at another value of a scalar is the scene revalidated (``Scene.replace``), so no
derivative or fit ever leaves the scenes the schema accepts. The ``reference:`` section is
dropped first (a closed form names the numbers of one scene and would refuse any other).
``rod.length`` stretches the tables with the rod: their ``s`` are scaled by the same factor,
the only reading under which a table can stay defined on [0, L].
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scene.build import build_scene
from ..scene.errors import SceneError
from ..scene.paths import get_path, parse_path, set_path
from ..scene.schema import Scene
from ..scene.section import TAPER_LAYOUT

# Sections and keys that set up the computation, not the rod or what holds it.
SETTINGS = ("name", "solver", "initial_guess", "reference", "hamiltonian", "render", "sweep")
# and settings inside the other sections: the mesh, the tolerance a taper's stiffness table is built to
SETTING_PATHS = ("discretisation.elements", "discretisation.coarse_to_fine", "rod.section.tolerance")

# The size of a key's numbers where its value is zero (a step must have a scale): by name.
_UNITS = {"force": "force", "position": "length", "length": "length", "s": "length", "stiffness": "stiffness",
          "intrinsic_strains": "strain", "angle": "angle", "axis": "angle", "quaternion": "angle",
          "angle_deg": "degree", "turns": "turn", "poissons_ratio": "ratio",
          # loads along the rod (rodopt.scene.loads)
          "force_per_length": "force_per_length", "weight_per_length": "force_per_length", "from": "length",
          "to": "length", "direction": "ratio",
          # a section's dimensions are measured against the section, not the rod's length (a
          # step of 1e-3 L would be several times a strip's thickness)
          **{k: "dimension" for k in ("width", "thickness", "diameter", "outer_diameter", "inner_diameter")},
          **{k: "modulus" for k in ("youngs_modulus", "shear_modulus")}}

WILDCARD = "[*]"


@dataclass(frozen=True)
class Scalar:
    """One number of a scene: its path, its value, and the size a step is measured against."""

    path: str
    value: float
    scale: float

    @property
    def step(self) -> float:
        """The difference step of the chain rule (see rodopt.sensitivity.stencil)."""
        return 1e-3 * self.scale


def read(scene: Scene, path: str) -> Any:
    """The value at a key path of the scene's input, read without copying it (Scene.raw
    copies the whole mapping: a derivative reads a path per stencil point)."""
    return get_path(scene._raw, path)


def _unit(scene: Scene, parts: list) -> float:
    from ..hamiltonian.material import scales_of

    sc = scales_of(scene.rod)
    kind = next((_UNITS[p] for p in reversed(parts) if isinstance(p, str) and p in _UNITS), None)
    if kind == "dimension":  # the section's smallest dimension (its values are positive)
        sec = scene.rod.section.at_stations()
        return float(min(np.min(v) for v in sec.dimensions.values() if np.max(v) > 0))
    if kind == "modulus":
        return float(scene.rod.material.youngs_modulus)
    return {"force": sc.force, "force_per_length": sc.force / sc.length, "length": sc.length, "stiffness": sc.stiffness,
            "strain": 1.0 / sc.length,
            "angle": 1.0, "degree": 180 / math.pi, "turn": 1 / (2 * math.pi), "ratio": 1.0, None: 1.0}[kind]


def _hint(node) -> str:
    if isinstance(node, dict) and "values" in node:
        return " (a table: name one value, e.g. .values[0][0], or its breakpoint .s[1])"
    if isinstance(node, (list, tuple)):
        return f" (a list of {len(node)}: name one, e.g. [0])"
    return ""


def scalar(scene: Scene, path: str, *, key: str) -> Scalar:
    """The scalar at ``path``, or a SceneError under ``key`` (the option that named it) saying
    why it is not one: not a key path, not in the scene, not a number, a setting."""
    if not isinstance(path, str) or not path.strip():
        raise SceneError(key, f"expected a key path such as ends.end.force[0], got {path!r}")
    try:
        parts = parse_path(path)
    except SceneError:
        raise SceneError(key, f"{path!r} is not a key path (expected e.g. ends.end.force[0])") from None
    if parts[0] in SETTINGS or path in SETTING_PATHS:
        raise SceneError(key, f"{path!r} is a setting of the computation, not a number the equilibrium depends on")
    try:
        node = read(scene, path)
    except SceneError:
        raise SceneError(key, f"{path!r} is not a key of the scene (write it in the scene explicitly, "
                              "e.g. ends.end.force: [0, 0, 0], to differentiate or fit it)") from None
    if node is None:
        raise SceneError(key, f"{path!r} is null in the scene (a free coordinate), not a number")
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise SceneError(key, f"{path!r} holds {_describe(node)}, not one number{_hint(node)}")
    if not math.isfinite(node):
        raise SceneError(key, f"{path!r} holds {node}, not a finite number")
    value = float(node)
    return Scalar(path=path, value=value, scale=max(abs(value), _unit(scene, parts)))


def _describe(node) -> str:
    text = repr(node)
    return text if len(text) <= 40 else text[:37] + "..."


def expand(scene: Scene, path: str, *, key: str, tables: bool = False) -> list[str]:
    """The scalar paths a path names: itself, or with ``[*]`` every index there
    (``rod.intrinsic_strains.values[*][0]``); with ``tables``, a list or a table of numbers
    stands for all of its numbers (a table: its values at every breakpoint)."""
    if WILDCARD in path:
        head, _, tail = path.partition(WILDCARD)
        try:
            node = read(scene, head)
        except SceneError:
            raise SceneError(key, f"{head!r} is not a key of the scene") from None
        if not isinstance(node, list):
            raise SceneError(key, f"{head!r} is not a list: [*] has nothing to range over")
        out = []
        for i in range(len(node)):
            out += expand(scene, f"{head}[{i}]{tail}", key=key, tables=tables)
        return out
    if tables:
        try:
            node = read(scene, path)
        except SceneError:
            node = None
        if isinstance(node, dict) and "values" in node and "s" in node:
            return expand(scene, f"{path}.values[*][*]", key=key, tables=False)
        if isinstance(node, list) and node and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in node):
            return [f"{path}[{i}]" for i in range(len(node))]
    scalar(scene, path, key=key)
    return [path]


def base_scene(scene: Scene) -> Scene:
    """The scene without its ``reference:`` section (which would refuse any other value)."""
    if scene.reference is None:
        return scene
    raw = scene.raw
    raw.pop("reference", None)
    return build_scene(raw)


_LENGTH = "rod.length"


def scene_with(scene: Scene, values: dict[str, float], *, hold_table: bool = False) -> Scene:
    """The (revalidated) scene with the scalars at the paths set to the values, in one
    validation; SceneError if the schema refuses it. ``rod.length`` stretches the material
    tables and a tapered section's table with it (their s scale with the rod), applied before
    the other paths. ``hold_table``: a stiffness table derived from a tapered section keeps
    the points of ``scene``'s (rodopt.scene.section.derived_stiffness), so that a stencil of
    such scenes differentiates a smooth function, not the jumps of points added or dropped
    for the tolerance."""
    if not values:
        return scene
    raw = scene.raw
    if _LENGTH in values:
        ratio = float(values[_LENGTH]) / scene.rod.length
        for key in ("stiffness", "intrinsic_strains", "section"):
            table = raw["rod"].get(key)
            if isinstance(table, dict) and isinstance(table.get("s"), list):
                table["s"] = [x * ratio if isinstance(x, (int, float)) and not isinstance(x, bool) else x for x in table["s"]]
    for path, value in values.items():
        set_path(raw, path, float(value))
    layout = scene.rod.taper_layout if hold_table else None
    return build_scene(raw, context=None if layout is None else {TAPER_LAYOUT: layout})


def scene_at(scene: Scene, path: str, value: float, *, hold_table: bool = False) -> Scene:
    """The scene with one scalar changed (see scene_with)."""
    return scene_with(scene, {path: value}, hold_table=hold_table)


def split_paths(text: str) -> list[str]:
    """'a[0],b.c' -> ['a[0]', 'b.c'] (commas inside brackets do not split)."""
    return [p.strip() for p in re.split(r",(?![^\[]*\])", text) if p.strip()]
