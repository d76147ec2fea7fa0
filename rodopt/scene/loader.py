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


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def _meaningful(lines: list[str], before: int) -> list[str]:
    """The lines above line index ``before`` that hold something (no blanks or comments)."""
    return [ln for ln in lines[:before] if ln.strip() and not ln.lstrip().startswith("#")]


def yaml_problem(problem: str, context: str, line: int, column: int, context_line: int | None, text: str) -> str:
    """What a YAML parser's complaint means, in one line naming the cause (ruamel's own words
    are about its tokens: 'expected <block end>, but found <block mapping start>')."""
    lines = text.splitlines()
    here = lines[line - 1] if 0 < line <= len(lines) else ""
    shown = here.strip()
    above = _meaningful(lines, line - 1)
    if "mapping values are not allowed" in problem:
        if above and _indent(here) > _indent(above[-1]):
            return (f"'{shown}' is indented deeper than the line above it, so YAML reads it as part of that "
                    "line's value: indent it like its neighbours")
        if above and ":" not in above[-1]:
            return f"the line above, '{above[-1].strip()}', has no ':' after its key"
        return f"a second ': ' in '{shown}' (column {column + 1}): quote a value that contains ': '"
    if "expected <block end>" in problem:
        levels = sorted({_indent(ln) for ln in above})
        if _indent(here) in levels:
            return (f"'{shown}' stands among the items of a list ('- ...') at its indentation: a list holds "
                    "'- item' lines, a mapping 'key: value' lines, not both")
        n = _indent(here)
        return (f"'{shown}' is indented by {n} space{'s' if n != 1 else ''}, which matches none of the levels above it "
                f"({', '.join(map(str, levels))}): indent it like the keys it belongs with")
    if "\t" in problem or "'\\t'" in problem:
        return "a tab character in the indentation: YAML indents with spaces only"
    if "duplicate key" in problem:
        key = problem.split('"')[1] if '"' in problem else "?"
        return f"the key '{key}' appears twice in one mapping" + (f" (first on line {context_line})" if context_line else "")
    if "flow mapping" in context or "flow sequence" in context:
        brackets = "{ }" if "mapping" in context else "[ ]"
        where = f" on line {context_line}" if context_line else ""
        return f"the '{brackets[0]}' opened{where} is not closed by '{brackets[2]}', or its items lack a ',' between them"
    if "quoted scalar" in context:
        return f"the quoted text that starts on line {context_line or line} is never closed"
    if "could not find expected ':'" in problem:
        return f"'{shown}': a key without ':' after it"
    return f"{problem}" + (f" ({context})" if context else "")


def read_yaml(text: str, source: str = "<scene>") -> tuple[Any, dict]:
    """(plain data, {key path: line}) of a YAML text; malformed YAML raises SceneError with
    the line and what is wrong."""
    from ruamel.yaml import YAML
    from ruamel.yaml.error import MarkedYAMLError, YAMLError

    yaml = YAML(typ="rt")
    try:
        data = yaml.load(text)
    except MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark else None
        what = yaml_problem((e.problem or "").strip(), (e.context or "").strip(), line or 0, mark.column if mark else 0,
                            e.context_mark.line + 1 if e.context_mark else None, text)
        raise SceneError("", f"malformed YAML: {what}", source=source, line=line) from None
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
