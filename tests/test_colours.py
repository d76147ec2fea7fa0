"""The scene's colour validation (rodopt.scene.colours, no matplotlib) against matplotlib."""

from __future__ import annotations

import matplotlib
import pytest
from matplotlib.colors import to_hex as mpl_to_hex

from rodopt.scene import colours

SAMPLES = [
    "red", "Red", "RED", "b", "B", "w", "tab:blue", "TAB:Orange", "xkcd:sky blue", "XKCD:Sky Blue", "rebeccapurple",
    "none", "None", "#ff8000", "#FF8000", "#f80", "#f80a", "#ff800080", "#ff80", "#ff8000a", "#", "#gg0000", "ff8000",
    "0", "0.25", "1", "1.0", " 0.5 ", "1e-1", "1.5", "-0.1", "nan", "inf", "", "C0", "C9", "C10", "C123", "c0", "C",
    "notacolour", (1.0, 0.5, 0.0), (1, 0, 0), (0.2, 0.4, 0.6, 0.5), (1.2, 0, 0), (-0.1, 0, 0), (0.5, 0.5),
    (0.1, 0.2, 0.3, 0.4, 0.5), ("0.5", 0.5, 0.5), ("red", 0.5), ("red", 2.0), ("#00ff00", 0), (True, False, True),
    (0.5, float("nan"), 0.5), (),
]


def _both(c, ours_of=colours.to_hex, theirs_of=mpl_to_hex):
    """(ours, matplotlib's) conversion of ``c``, None where either refuses it."""
    try:
        expected = theirs_of(c)
    except (ValueError, TypeError):
        expected = None
    try:
        ours = ours_of(c)
    except ValueError:
        ours = None
    return ours, expected


@pytest.mark.parametrize("c", SAMPLES, ids=repr)
def test_colour_forms_agree_with_matplotlib(c):
    ours, expected = _both(c)
    assert ours == expected


def test_every_name_agrees_with_matplotlib():
    """The table is matplotlib's: every name it holds, and every name matplotlib knows."""
    from matplotlib.colors import get_named_colors_mapping

    known = get_named_colors_mapping()
    assert set(colours.table()["names"]) == set(known)
    wrong = [n for n in known if colours.to_hex(n) != mpl_to_hex(n)]
    assert not wrong
    assert [colours.to_hex(f"C{i}") for i in range(12)] == [mpl_to_hex(f"C{i}") for i in range(12)]


def test_colormaps_are_matplotlibs():
    assert set(colours.colormaps()) == set(matplotlib.colormaps)


def test_the_check_can_fail(monkeypatch):
    """A table that lost a name or changed a value disagrees with matplotlib."""
    t = {**colours.table(), "names": dict(colours.table()["names"])}
    t["names"]["red"] = "#fe0000"
    del t["names"]["tab:blue"]
    monkeypatch.setattr(colours, "table", lambda: t)
    assert _both("red") == ("#fe0000", "#ff0000")
    assert _both("tab:blue") == (None, "#1f77b4")


def test_validation_does_not_import_matplotlib():
    """A scene with a colour and a colormap is validated without matplotlib."""
    import subprocess
    import sys

    code = ("import sys, rodopt\n"
            "s = rodopt.load_scene({'name': 'c', 'rod': {'length': 1.0, 'stiffness': [1, 1, 1]},\n"
            "    'ends': {'start': {'position': [0, 0, 0], 'rotation': {'axis': [0, 0, 1], 'angle': 0}},\n"
            "             'end': {'force': [0.1, 0, 0]}},\n"
            "    'render': {'background': 'xkcd:sky blue', 'colormap': 'magma_r'}})\n"
            "assert s.render.background == '#75bbfd', s.render.background\n"
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.parametrize("c", SAMPLES, ids=repr)
def test_rgb_agrees_with_matplotlib_to_the_bit(c):
    """The pictures take their colours from colours.to_rgb (no matplotlib in a run's process)."""
    from matplotlib.colors import to_rgb as mpl_to_rgb

    ours, expected = _both(c, colours.to_rgb, mpl_to_rgb)
    assert ours == expected


def test_the_kept_lookup_tables_are_matplotlibs_colormaps():
    """The pictures' default colormaps are drawn from the table: it must be matplotlib's, byte for
    byte, as rodopt.render.views built it from matplotlib before."""
    import numpy as np

    from rodopt.render.fields import SIGNED_COLORMAP, UNSIGNED_COLORMAP

    for name in (UNSIGNED_COLORMAP, SIGNED_COLORMAP):
        kept = colours.lookup_table(name)
        assert kept is not None, name
        expected = (matplotlib.colormaps[name](np.linspace(0, 1, 256)) * 255).round().astype(np.uint8)
        assert np.array_equal(np.array(kept, np.uint8), expected), name
    assert colours.lookup_table("magma") is None  # the others from matplotlib itself
