"""Many solves of one scene: ``solve_many`` and the machinery under ``rodopt batch``.

    points   grids, zips and samples of key paths; lines and chunks (warm starts follow them)
    checks   what runs per point (all, label, none, auto)
    chunk    one chunk solved in order, each point from the one before (in-process or on a worker)
    engine   in-process, a LocalCluster, or an existing Dask cluster (imported only then)
    table    the columns and the row of a point
    store    the batch directory: journal, tables, saved points, resume
    saved    Results rebuilt from saved points, loaded lazily
"""

from __future__ import annotations

from .checks import Checks
from .many import Batch, Progress, solve_many

__all__ = ["Batch", "Checks", "Progress", "solve_many"]
