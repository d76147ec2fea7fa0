"""Many solves of one scene: ``solve_many`` and the machinery under ``rodopt batch``.

    points   grids, zips and samples of key paths; lines and chunks (warm starts follow them)
    checks   what runs per point (all, label, none, auto)
    chunk    one chunk solved in order, each point from the one before (in-process or on a worker)
    table    the columns and the row of a point
    store    the batch directory: journal, tables, saved points, resume
    saved    Results rebuilt from saved points, loaded lazily

Where the work runs (in-process, a LocalCluster, or an existing Dask cluster, imported only
then) is ``rodopt.cluster``, a foundation: ``map_unordered`` maps any function over items
there, for studies, several sweeps and batches alike. The names below are loaded on first use.
"""

from __future__ import annotations

_NAMES = {"Batch": ".many", "Progress": ".many", "solve_many": ".many", "Checks": ".checks"}


def __getattr__(name):
    if name in _NAMES:
        import importlib

        return getattr(importlib.import_module(_NAMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Batch", "Checks", "Progress", "solve_many"]
