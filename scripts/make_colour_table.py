"""Write rodopt/data/colours.json: matplotlib's colour names and colormaps, so that a scene's
``render.background`` and ``render.colormap`` are validated without importing matplotlib
(tests/test_colours.py fails when the table and the installed matplotlib disagree). The
default colormaps of a picture (DEFAULT_MAPS) are kept as 256 RGBA bytes too, the lookup
table rodopt.render draws with, so that a default run's process does not import matplotlib.

    python scripts/make_colour_table.py
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.colors import get_named_colors_mapping, to_hex

OUT = Path(__file__).resolve().parents[1] / "rodopt" / "data" / "colours.json"
DEFAULT_MAPS = ("viridis", "coolwarm")  # rodopt.render's defaults: unsigned and signed fields


def lookup_table(name: str) -> list[list[int]]:
    """The colormap in 256 RGBA bytes, as rodopt.render.views builds vtk's lookup table."""
    return (matplotlib.colormaps[name](np.linspace(0, 1, 256)) * 255).round().astype(np.uint8).tolist()


def main() -> None:
    names = {name: to_hex(value) for name, value in sorted(get_named_colors_mapping().items())}
    cycle = [to_hex(c) for c in matplotlib.rcParamsDefault["axes.prop_cycle"].by_key()["color"]]
    table = {"matplotlib": matplotlib.__version__, "names": names, "cycle": cycle,
             "colormaps": sorted(matplotlib.colormaps), "tables": {n: lookup_table(n) for n in DEFAULT_MAPS}}
    # one name, colormap or RGBA row a line (indent=0 alone put each of the 2 x 256 x 4 bytes on its own)
    text = re.sub(r"\[\n([0-9,\n]+)\n\]", lambda m: "[" + m[1].replace("\n", "") + "]",
                  json.dumps(table, indent=0, sort_keys=True))
    OUT.write_text(text + "\n")
    print(f"{OUT}: {len(names)} names, {len(table['colormaps'])} colormaps (matplotlib {matplotlib.__version__})")


if __name__ == "__main__":
    main()
