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
from matplotlib.colors import get_named_colors_mapping, to_hex

from rodopt.render.fields import SIGNED_COLORMAP, UNSIGNED_COLORMAP
from rodopt.render.views import colormap_bytes

OUT = Path(__file__).resolve().parents[1] / "rodopt" / "data" / "colours.json"
DEFAULT_MAPS = (UNSIGNED_COLORMAP, SIGNED_COLORMAP)  # rodopt.render's defaults: unsigned and signed fields


def main() -> None:
    names = {name: to_hex(value) for name, value in sorted(get_named_colors_mapping().items())}
    cycle = [to_hex(c) for c in matplotlib.rcParamsDefault["axes.prop_cycle"].by_key()["color"]]
    table = {"matplotlib": matplotlib.__version__, "names": names, "cycle": cycle,
             "colormaps": sorted(matplotlib.colormaps), "tables": {n: colormap_bytes(n).tolist() for n in DEFAULT_MAPS}}
    # one name, colormap or RGBA row a line (indent=0 alone put each of the 2 x 256 x 4 bytes on its own)
    text = re.sub(r"\[\n([0-9,\n]+)\n\]", lambda m: "[" + m[1].replace("\n", "") + "]",
                  json.dumps(table, indent=0, sort_keys=True))
    OUT.write_text(text + "\n")
    print(f"{OUT}: {len(names)} names, {len(table['colormaps'])} colormaps (matplotlib {matplotlib.__version__})")


if __name__ == "__main__":
    main()
