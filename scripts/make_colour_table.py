"""Write rodopt/data/colours.json: matplotlib's colour names and colormaps, so that a scene's
``render.background`` and ``render.colormap`` are validated without importing matplotlib
(tests/test_colours.py fails when the table and the installed matplotlib disagree).

    python scripts/make_colour_table.py
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
from matplotlib.colors import get_named_colors_mapping, to_hex

OUT = Path(__file__).resolve().parents[1] / "rodopt" / "data" / "colours.json"


def main() -> None:
    names = {name: to_hex(value) for name, value in sorted(get_named_colors_mapping().items())}
    cycle = [to_hex(c) for c in matplotlib.rcParamsDefault["axes.prop_cycle"].by_key()["color"]]
    table = {"matplotlib": matplotlib.__version__, "names": names, "cycle": cycle,
             "colormaps": sorted(matplotlib.colormaps)}
    OUT.write_text(json.dumps(table, indent=0, sort_keys=True) + "\n")
    print(f"{OUT}: {len(names)} names, {len(table['colormaps'])} colormaps (matplotlib {matplotlib.__version__})")


if __name__ == "__main__":
    main()
