"""The one error type for bad scenes: it names the key path and, where known, the YAML line."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping


class SceneError(ValueError):
    def __init__(self, path: str, message: str, *, source: str | None = None, line: int | None = None):
        self.path = path
        self.message = message
        self.source = source
        self.line = line
        super().__init__(str(self))

    def located(self, source: str | None, line: int | None) -> "SceneError":
        """The same error with the YAML file and line it came from."""
        return SceneError(self.path, self.message, source=source, line=line)

    def __str__(self) -> str:
        where = ""
        if self.source:
            where = f"{self.source}:{self.line}: " if self.line else f"{self.source}: "
        elif self.line:
            where = f"line {self.line}: "
        key = f"{self.path}: " if self.path else ""
        return f"{where}{key}{self.message}"


def key_path(loc: Iterable[str | int]) -> str:
    """('rod', 'stiffness', 1) -> 'rod.stiffness[1]'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).isidentifier():
            out += ("." if out else "") + str(part)
        else:  # odd keys (spaces, newlines, empty) shown quoted so the message stays one line
            out += f"[{str(part)!r}]"
    return out


class BelowKey(ValueError):
    """Raised inside a validator about a key below the one it validates: pydantic reports the
    validated model's location, and the scene builder appends ``key`` (a tuple of parts)."""

    def __init__(self, key: tuple, message: str):
        self.key = tuple(key)
        self.message = message
        super().__init__(message)


def switch_setting(name: str, environ: Mapping[str, str] | None = None) -> str:
    """An environment switch (RODOPT_PLOTS_PROCESS, RODOPT_SIDE_BY_SIDE) as ``1``, ``0`` or
    ``auto`` (unset or empty). Any other value is refused as bad input, a SceneError naming the
    variable (exit status 2), rather than read as ``0``: ``yes`` or ``true`` would silently mean
    never."""
    import os

    chosen = (os.environ if environ is None else environ).get(name, "").strip().lower() or "auto"
    if chosen not in ("1", "0", "auto"):
        raise SceneError(name, f"{chosen!r} is not one of 1, 0, auto (unset: auto)")
    return chosen
