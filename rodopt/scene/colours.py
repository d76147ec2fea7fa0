"""Colours and colormaps of the ``render`` keys, validated without importing matplotlib.

The accepted forms are matplotlib's (``to_hex``): a name (CSS4, ``tab:``, ``xkcd:``, the
one-letter base colours, case-insensitive but for the one-letter ones), ``#rgb``,
``#rgba``, ``#rrggbb``, ``#rrggbbaa``, a grey level ``"0.5"``, ``"C0"``... (the default
colour cycle), ``"none"``, ``[r, g, b]`` or ``[r, g, b, a]`` in 0..1, ``[colour, alpha]``.
The names, the cycle and the colormaps are a table (rodopt/data/colours.json, written by
scripts/make_colour_table.py); tests/test_colours.py holds it to the installed matplotlib.
"""

from __future__ import annotations

import json
import re
from functools import lru_cache
from numbers import Real
from pathlib import Path
from typing import Any

TABLE = Path(__file__).resolve().parents[1] / "data" / "colours.json"


@lru_cache(maxsize=1)
def table() -> dict:
    """The colour table: ``names`` (name -> '#rrggbb'), ``cycle`` (C0, C1, ...), ``colormaps``."""
    return json.loads(TABLE.read_text())


def _rgba(c: Any) -> tuple[float, ...]:
    """(r, g, b, a) in 0..1, or ValueError (matplotlib.colors.to_rgba's rules)."""
    if isinstance(c, tuple) and len(c) == 2:
        c, alpha = c
        if not isinstance(alpha, Real) or not 0 <= alpha <= 1:
            raise ValueError("alpha must be between 0 and 1")
        return _rgba(c)[:3] + (float(alpha),)
    if isinstance(c, str):
        t = table()
        if re.fullmatch(r"C[0-9]+", c):
            c = t["cycle"][int(c[1:]) % len(t["cycle"])]
        elif c.lower() == "none":
            return (0.0, 0.0, 0.0, 0.0)
        else:
            c = t["names"].get(c, t["names"].get(c.lower(), c) if len(c) != 1 else c)
        if re.fullmatch("#[a-fA-F0-9]+", c):
            if len(c) in (7, 9):
                return tuple(n / 0xFF for n in bytes.fromhex(c[1:])) + ((1.0,) if len(c) == 7 else ())
            if len(c) in (4, 5):
                return tuple(int(n, 16) / 0xF for n in c[1:]) + ((1.0,) if len(c) == 4 else ())
            raise ValueError("invalid hex colour")
        try:
            grey = float(c)
        except ValueError:
            raise ValueError("not a colour") from None
        if not 0 <= grey <= 1:
            raise ValueError("grey level outside 0..1")
        return (grey, grey, grey, 1.0)
    if not isinstance(c, tuple) or len(c) not in (3, 4) or not all(isinstance(x, Real) for x in c):
        raise ValueError("not a colour")
    rgba = tuple(map(float, c)) + ((1.0,) if len(c) == 3 else ())
    if any(x < 0 or x > 1 for x in rgba):
        raise ValueError("RGBA values outside 0..1")
    return rgba


def to_rgb(c: Any) -> tuple[float, float, float]:
    """(r, g, b) in 0..1 of a colour (its alpha dropped), as matplotlib.colors.to_rgb."""
    return _rgba(c)[:3]


def to_hex(c: Any) -> str:
    """'#rrggbb' of a colour (its alpha dropped), as matplotlib.colors.to_hex; ValueError if
    it is none."""
    return "#" + "".join(format(round(v * 255), "02x") for v in _rgba(c)[:3])


def lookup_table(name: str) -> list[list[int]] | None:
    """The colormap ``name`` in 256 RGBA bytes where the table keeps it (the pictures' default
    colormaps, as matplotlib gives them: tests/test_colours.py), else None."""
    return table().get("tables", {}).get(name)


def colormaps() -> list[str]:
    """The names of matplotlib's registered colormaps (and their reversed ``_r``)."""
    return table()["colormaps"]
