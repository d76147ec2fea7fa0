"""YAML scenes (YAML 1.2, so 1e-8 is a number) -> validated Scene, errors with their line."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .build import build_scene
from .errors import SceneError
from .paths import parse_path
from .schema import Scene


def _plain(node: Any, loc: tuple, lines: dict) -> Any:
    """ruamel's round-trip nodes -> plain Python, recording the line of every key and item."""
    from ruamel.yaml.comments import CommentedMap, CommentedSeq

    if isinstance(node, CommentedMap):
        out = {}
        for key in node:
            line = node.lc.key(key)[0] + 1 if node.lc.data and key in node.lc.data else None
            lines[loc + (str(key),)] = line
            out[str(key)] = _plain(node[key], loc + (str(key),), lines)
        return out
    if isinstance(node, CommentedSeq):
        out = []
        for i, item in enumerate(node):
            if node.lc.data and i in node.lc.data:
                lines[loc + (i,)] = node.lc.item(i)[0] + 1
            out.append(_plain(item, loc + (i,), lines))
        return out
    if isinstance(node, bool) or node is None:
        return node
    if isinstance(node, int):
        return int(node)
    if isinstance(node, float):
        return float(node)
    if isinstance(node, str):
        return str(node)
    return node


def read_yaml(text: str, source: str = "<scene>") -> tuple[Any, dict]:
    from ruamel.yaml import YAML
    from ruamel.yaml.error import MarkedYAMLError, YAMLError

    yaml = YAML(typ="rt")
    try:
        data = yaml.load(text)
    except MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        problem = (e.problem or e.context or "malformed YAML").strip()
        raise SceneError("", f"malformed YAML: {problem}", source=source, line=mark.line + 1 if mark else None) from None
    except YAMLError as e:
        raise SceneError("", f"malformed YAML: {str(e).splitlines()[0]}", source=source) from None
    lines: dict = {}
    return _plain(data, (), lines), lines


def _line_of(path: str, lines: dict) -> int | None:
    try:
        loc = tuple(parse_path(path)) if path else ()
    except SceneError:
        return None
    while loc:
        if lines.get(loc):
            return lines[loc]
        loc = loc[:-1]
    return None


def load_scene(source: str | os.PathLike | dict) -> Scene:
    """A validated scene from a YAML file path or a mapping; raises SceneError on bad input."""
    if isinstance(source, dict):
        return build_scene(source)
    path = Path(source)
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError("", f"cannot read the scene file: {e.strerror or e}", source=str(path)) from None
    except UnicodeDecodeError:
        raise SceneError("", "the scene file is not text (UTF-8)", source=str(path)) from None
    data, lines = read_yaml(text, str(path))
    if data is None:
        raise SceneError("", "the scene file is empty", source=str(path))
    try:
        return build_scene(data, name=path.stem)
    except SceneError as e:
        raise e.located(str(path), _line_of(e.path, lines)) from None
