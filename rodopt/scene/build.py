"""Mapping -> validated Scene, with one clear error naming the key."""

from __future__ import annotations

import copy
import difflib
import typing
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from .consistency import check_scene
from .errors import BelowKey, SceneError, key_path
from .schema import Scene


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The pydantic model that validates the mapping at loc (None where it is not a model)."""
    model: Any = Scene
    for part in loc:
        if isinstance(part, int) or not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        info = model.model_fields.get(part)
        if info is None:
            return None
        model = _first_model(info.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _first_model(annotation: Any):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _first_model(arg)
        if found is not None:
            return found
    return None


def _known_keys(model: type[BaseModel]) -> list[str]:
    return [info.alias or name for name, info in model.model_fields.items()]


def _trim(loc: tuple, data: Any) -> tuple:
    """Keep the parts of a pydantic location that are real keys or indices of the input."""
    out = []
    node = data
    for part in loc:
        if isinstance(node, dict) and part in node:
            out.append(part)
            node = node[part]
        elif isinstance(node, (list, tuple)) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
        elif isinstance(node, dict) and not isinstance(part, int) and part not in node and loc[-1] == part:
            out.append(part)  # a missing or unknown key: name it
    return tuple(out)


def _message(err: dict, loc: tuple) -> str:
    kind = err["type"]
    value = err.get("input")
    if kind == "extra_forbidden":
        parent = _model_at(loc[:-1])
        hint = ""
        if parent is not None:
            close = difflib.get_close_matches(str(loc[-1]), _known_keys(parent), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f"; expected one of {', '.join(_known_keys(parent))}"
        return f"unknown key{hint}"
    if kind == "missing":
        return "required key is missing"
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix):]
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return f"{msg[0].lower()}{msg[1:]}, got {value!r}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a mapping of keys, got {value!r}"
    if kind in ("string_type",):
        return f"expected text, got {value!r}"
    return f"{msg[0].lower()}{msg[1:]} (got {value!r})"


def plain(value: Any) -> Any:
    """numpy arrays and scalars (np.float64, np.array([1., 0, 0]), 0-d arrays) as the plain
    lists and numbers YAML gives, inside mappings and lists too (a copy)."""
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return copy.deepcopy(value)


def build_scene(mapping: Any, *, name: str | None = None, context: dict | None = None) -> Scene:
    """Validate a plain mapping (as read from YAML) into a frozen Scene, or raise SceneError.
    numpy values are taken as the lists and numbers they hold. ``context``: pydantic's
    validation context (rodopt.scene.section.TAPER_LAYOUT)."""
    if not isinstance(mapping, dict):
        raise SceneError("", f"a scene must be a mapping of keys, got {type(mapping).__name__}")
    data = plain(mapping)
    if name is not None and "name" not in data:
        data["name"] = name
    try:
        scene = Scene.model_validate(data, context=context)
    except ValidationError as e:
        errors = e.errors()
        # An unknown key usually explains a missing one (a misspelling): report it first.
        err = next((x for x in errors if x["type"] == "extra_forbidden"), errors[0])
        loc = _trim(tuple(err["loc"]), data)
        cause = (err.get("ctx") or {}).get("error")
        if isinstance(cause, BelowKey):
            raise SceneError(key_path(loc + cause.key), cause.message) from None
        raise SceneError(key_path(loc), _message(err, loc)) from None
    check_scene(scene)
    scene._raw = data
    return scene
