"""Two shapes of one rod drawn over each other, their difference amplified on request.

Made for the variational and the Hamiltonian solutions of a scene, but any two shapes of
the same rod will do (two meshes, two solvers, a perturbed shape). The second is resampled
at the arc lengths of the first, so their meshes may differ.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from . import meshes
from .draw import Item, Picture, drawing_unit, end_items, polyline
from .shape import RADIUS, extent
from .framing import nice_length
from .scenery import end_marks

if TYPE_CHECKING:
    import os

    from ..scene.schema import Render, Scene

REFERENCE = "#7fa7d6"  # translucent envelope of the first shape
COMPARED = "#c0392b"  # the second shape, thin and opaque inside it
ENVELOPE_OPACITY = 0.35
VISIBLE = 0.05  # 'auto' amplifies the largest difference to this share of the drawing's size


@dataclass(frozen=True)
class Difference:
    """How far apart two shapes of one rod are: the largest distance over s, the rod's length,
    and the factor the drawing multiplies the difference by."""
    max_distance: float  # max over s of |r_b(s) - r_a(s)|
    length: float
    amplify: float

    def describe(self, labels: tuple[str, str]) -> str:
        """The picture's note: which shape is which colour, the largest distance, the amplification."""
        text = f"red: {labels[1]}, blue: {labels[0]}; largest distance {self.max_distance:.2e} ({self.max_distance / self.length:.1e} L)"
        return text + (f", drawn {self.amplify:g} times larger" if self.amplify != 1 else "")


def shape(x: Equilibrium | np.ndarray, s_range: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(s, r) of an Equilibrium, or of an (n, 3) array of node positions: those are taken at
    equal steps of s over ``s_range`` (the other shape's), else over their polygon's length."""
    if isinstance(x, Equilibrium):
        return np.asarray(x.s, float), np.asarray(x.r, float)
    r = np.asarray(x, float)
    if r.ndim != 2 or r.shape[1] != 3 or len(r) < 2:
        raise ValueError(f"a shape is an Equilibrium or an (n, 3) array of positions, got an array of shape {r.shape}")
    if s_range is None:
        s_range = (0.0, float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))))
    return np.linspace(*s_range, len(r)), r


def resampled(s_to: np.ndarray, s: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Positions ``r`` given at ``s``, interpolated linearly at ``s_to``, (len(s_to), 3)."""
    return np.column_stack([np.interp(s_to, s, r[:, j]) for j in range(3)])


def difference(a: Equilibrium | np.ndarray, b: Equilibrium | np.ndarray, amplify: float | str = 1.0) -> tuple[Difference, np.ndarray, np.ndarray]:
    """The difference of b from a, and (positions of a, amplified positions of b) on a's grid."""
    if isinstance(b, Equilibrium) and not isinstance(a, Equilibrium):
        sb, rb = shape(b)
        sa, ra = shape(a, (sb[0], sb[-1]))
    else:
        sa, ra = shape(a)
        sb, rb = shape(b, (sa[0], sa[-1]))
    La, Lb = sa[-1] - sa[0], sb[-1] - sb[0]
    if abs(La - Lb) > 1e-6 * La:
        raise ValueError(f"the two shapes have different lengths ({La:g} and {Lb:g}): not the same rod")
    delta = resampled(sa - sa[0], sb - sb[0], rb) - ra
    dmax = float(np.linalg.norm(delta, axis=1).max())
    if amplify == "auto":
        target = VISIBLE * extent(ra) / dmax if dmax > 0 else 1.0
        amplify = max(1.0, nice_length(target))
    return Difference(dmax, float(La), float(amplify)), ra, ra + amplify * delta


def overlay_picture(a: Equilibrium | np.ndarray, b: Equilibrium | np.ndarray, *, amplify: float | str = 1.0, labels: tuple[str, str] = ("variational", "hamiltonian"), scene: Scene | None = None, radius: float | None = None) -> tuple[Picture, Difference]:
    """The picture of shape ``b`` drawn thin and red inside a translucent tube of shape ``a``,
    their difference multiplied by ``amplify`` (a factor, or 'auto'), and the Difference."""
    diff, ra, rb = difference(a, b, amplify)
    radius = radius or RADIUS * extent(ra)
    unit = drawing_unit(extent(ra))  # drawn near unit size, the scale bar in the scene's lengths
    ra, rb, radius = ra / unit, rb / unit, radius / unit
    pic = Picture(unit=unit)
    pic.items.append(Item(meshes.tube(polyline(ra), radius, sides=24), REFERENCE, opacity=ENVELOPE_OPACITY))
    pic.items.append(Item(meshes.tube(polyline(rb), 0.45 * radius, sides=16), COMPARED))
    if isinstance(a, Equilibrium):
        for mark in end_marks(a, scene):
            pic.items += end_items(replace(mark, point=mark.point / unit), radius)
    pic.notes.append(diff.describe(labels))
    return pic, diff


def render_overlay(a: Equilibrium | np.ndarray, b: Equilibrium | np.ndarray, path: str | os.PathLike, *, amplify: float | str = 1.0, labels: tuple[str, str] | None = None, scene: Scene | None = None, options: Render | None = None, view: str = "iso", title: str = "") -> Difference:
    """One PNG at ``path`` of shape b drawn on shape a (Equilibrium objects or (n, 3) arrays)."""
    from pathlib import Path

    from ..scene.schema import Render
    from .backend import select_backend
    from .views import render_views

    options = options or (scene.render if scene is not None else Render())
    if labels is None:
        labels = tuple(x.method if isinstance(x, Equilibrium) else name for x, name in ((a, "first"), (b, "second")))
    select_backend()
    pic, diff = overlay_picture(a, b, amplify=amplify, labels=labels, scene=scene, radius=options.radius)
    path = Path(path)
    done = render_views(pic, path.parent, views=(view,), size=options.size, background=options.background, panel_too=False, prefix=".overlay-tmp", title=title)
    (path.parent / done.files[0]).replace(path)
    return diff
