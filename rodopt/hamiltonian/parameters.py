"""The shooting problem's parameter vector for a scene on a structure already built: what a
sweep or a sensitivity changes between solves of one ShootingProblem."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..scene.loads import load_model
from ..scene.schema import Scene
from ..scene.supports import supports_of
from .boundary import boundary_of
from .solve import interval_parameters, shooting_grid
from .symmetry import counter_spin

if TYPE_CHECKING:
    from ..scene.supports import Supports
    from .solve import Shooting
    from .symmetry import CounterSpin


def shooting_parameters(sh: Shooting, scene: Scene, x0_ref: np.ndarray, xL_ref: np.ndarray, *,
                        supports: tuple[Supports, CounterSpin | None] | None = None) -> np.ndarray:
    """The shooting parameters of a scene on ``sh``'s structure, gauges kept from the start.

    ``supports``: (Supports, CounterSpin or None) to use instead of the scene's, e.g. those of
    the start where another value only breaks a symmetry (rodopt.sensitivity). The intervals
    move with the rod's length and its tables' and loads' breakpoints (their count must not
    change), in the start's units, so that the length and a breakpoint's position are parameters too."""
    sup, counter = (supports_of(scene), counter_spin(scene)) if supports is None else supports
    b = boundary_of(sup, sh.scales, x0_ref, xL_ref, counter, load_model(scene))
    # which end condition the counter-spin gauge leaves out is chosen on the start and kept
    # (like the gauges' numbers below): any row the integral implies would do
    if b.key[:-1] != sh.boundary.key[:-1]:
        raise ValueError("the sweep changes what the ends hold (the shooting structure)")
    grid = shooting_grid(scene, sh.segments)
    if grid.count != sh.grid.count or grid.segment_starts != sh.grid.segment_starts:
        raise ValueError("the sweep changes the integration intervals (a breakpoint crosses a shooting node)")
    material = interval_parameters(scene, grid.nodes, sh.scales)
    values = dict(b.values)
    for name in ("slice", "axis", "perp", "w_ref", "w_basis"):  # the gauges stay those of the start
        values[name] = sh.boundary.values[name]
    packed = np.concatenate([np.ravel(values[name], order="F") for name, _ in type(b).PARAMS])
    return np.concatenate([packed, material.ravel()])
