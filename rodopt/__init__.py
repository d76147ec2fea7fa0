"""rodopt: equilibria of elastic Kirchhoff rods.

    import rodopt
    scene = rodopt.load_scene("configs/cantilever.yaml")
    result = rodopt.solve(scene)
    result.to_dict()["variational"]["force"]
"""

from __future__ import annotations

import os

__version__ = "0.1.0"

from . import sections
from .equilibrium import Equilibrium
from .result import Result
from .run import solve
from .scene import Scene, SceneError
from .variational import VariationalResult, solve_variational


def fit(scene, data, free, **options):
    """Fit free numbers of a scene to measured data (rodopt.fitting.fit): a FitResult."""
    from .fitting import fit as _fit

    return _fit(scene, data, free, **options)


def load_scene(source: "str | os.PathLike | dict") -> Scene:
    """A validated scene from a YAML path or a mapping (raises SceneError on bad input)."""
    from .scene.loader import load_scene as _load

    return _load(source)


def solve_many(scene, params=None, **options):
    """Solve a scene at many points, in-process or on Dask workers; a Batch with ``.table``
    (one row per point), ``.results`` and ``.failed``. See :func:`rodopt.batch.solve_many`."""
    from .batch import solve_many as _solve_many

    return _solve_many(scene, params, **options)


__all__ = ["Equilibrium", "Result", "Scene", "SceneError", "VariationalResult", "fit", "load_scene", "sections", "solve",
           "solve_many", "solve_variational", "__version__"]
