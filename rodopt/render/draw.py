"""A rod as pyvista meshes: the tube, the stripe along d1, the end marks and the end loads.

Geometry is built here without a camera or window; ``views`` puts it in a plotter. Sizes of
everything drawn derive from one length, the tube radius, so that a rod of any size or shape
looks the same; arrow lengths derive from the size of the drawing, magnitudes go in labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..equilibrium import Equilibrium
from .fields import ColourField, Limits, colour_field, limits
from .scenery import EndMark, Load, end_marks, loads_of, mean_stiffness

STRIPE = "#f4f4f4"  # the stripe along d1 and the d1 tick on a clamp: light on any colour map
BACK_STRIPE = "#1e1e1e"  # the stripe along -d1, so that one of the two faces every camera
MARK = {"clamped": "#505050", "pinned": "#303030", "guided": "#303030", "free": "#f2f2f2", "unknown": "#9a9a9a"}
RAIL = "#8c8c8c"
ARROW = {"force": "#d62728", "moment": "#7b3fb5", "distributed": "#e07b00"}
PLAIN = "#4a7fb5"  # the tube when it is not coloured by a field

# shares of the drawing's size (bounding-box diagonal of the centreline)
RADIUS = 0.016
FORCE_ARROW = 0.22  # the largest force arrow
MOMENT_ARROW = 0.16  # the largest moment arrow
SHORTEST = 0.25  # a smaller load still gets this share of the largest arrow, so it shows
DISTRIBUTED_ARROW = 0.12  # the largest force-per-length arrow along the rod
ARROW_SHARE = {"force": FORCE_ARROW, "moment": MOMENT_ARROW, "distributed": DISTRIBUTED_ARROW}


def pyvista():
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


@dataclass
class Item:
    mesh: object
    colour: str | None = None
    scalars: str | None = None
    opacity: float = 1.0


@dataclass
class Picture:
    """What one image holds before a camera looks at it."""

    items: list[Item] = field(default_factory=list)
    labels: list[tuple[np.ndarray, str, str]] = field(default_factory=list)  # point, text, colour
    colours: ColourField | None = None
    limits: Limits | None = None
    colormap: str | None = None
    notes: list[str] = field(default_factory=list)  # lines under the title
    unit: float = 1.0  # scene length units per drawing unit (see drawing_unit)

    def points(self) -> np.ndarray:
        """Every point drawn, for framing; labels count with their anchor."""
        pts = [np.asarray(it.mesh.points) for it in self.items]
        pts += [np.atleast_2d(p) for p, _, _ in self.labels]
        return np.vstack(pts)


def extent(r: np.ndarray) -> float:
    """The size of a drawing: the centreline's bounding-box diagonal (never below a tenth of its length)."""
    length = float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))
    size = max(float(np.linalg.norm(np.ptp(r, axis=0))), 0.1 * length)
    return size if size > 0 else 1.0  # relative to the rod: the same drawing in any units


def drawing_unit(size: float) -> float:
    """A power of ten that brings a drawing of this size near 1: OpenGL draws in single
    precision, and VTK's filters have absolute tolerances, so a rod of 1e-10 or 1e20 in the
    scene's units is drawn divided by it (the scale bar says the scene's lengths). 1 for the
    sizes most scenes have, so their pictures are unchanged."""
    if 1e-3 <= size <= 1e3 or not np.isfinite(size) or size <= 0:
        return 1.0
    return float(10.0 ** np.floor(np.log10(size)))


def in_drawing_units(eq: Equilibrium, unit: float) -> Equilibrium:
    """The equilibrium with its positions and arc length divided by ``unit`` (geometry only:
    strains and moments are kept, colours come from the original)."""
    if unit == 1.0:
        return eq
    return replace(eq, r=np.asarray(eq.r) / unit, s=np.asarray(eq.s) / unit)


def polyline(points: np.ndarray):
    pv = pyvista()
    n = len(points)
    return pv.PolyData(np.asarray(points, float), lines=np.r_[n, np.arange(n)])


def tube(eq: Equilibrium, radius: float, colours: ColourField | None):
    line = polyline(eq.r)
    if colours is not None:
        line.point_data[colours.name] = colours.values
    return line.tube(radius=radius, n_sides=24, capping=True)


def stripe(eq: Equilibrium, radius: float, *, side: float = 0.0, half_width: float = 0.4):
    """A band painted on the tube at the angle ``side`` from d1 towards d2 (half_width in
    radians): it winds round the rod as the material frame twists."""
    pv = pyvista()
    D = eq.directors
    angles = side + np.linspace(-half_width, half_width, 5)
    k = len(angles)
    ring = np.cos(angles)[None, :, None] * D[:, None, :, 0] + np.sin(angles)[None, :, None] * D[:, None, :, 1]
    points = (eq.r[:, None, :] + 1.04 * radius * ring).reshape(-1, 3)  # just outside the tube's facets
    i, j = np.meshgrid(np.arange(len(eq.r) - 1), np.arange(k - 1), indexing="ij")
    a = (i * k + j).ravel()
    quads = np.column_stack([np.full(a.size, 4), a, a + 1, a + k + 1, a + k]).ravel()
    return pv.PolyData(points, faces=quads)


def _oriented_box(centre, frame, lengths):
    pv = pyvista()
    box = pv.Box(bounds=(-lengths[0] / 2, lengths[0] / 2, -lengths[1] / 2, lengths[1] / 2, -lengths[2] / 2, lengths[2] / 2))
    T = np.eye(4)
    T[:3, :3] = frame
    T[:3, 3] = centre
    return box.transform(T, inplace=False)


def end_items(mark: EndMark, radius: float) -> list[Item]:
    pv = pyvista()
    p, out = mark.point, mark.outward
    items = []
    if mark.kind == "clamped":
        # a plate across the clamped frame; its edges and the tick show where d1 points
        t = 1.5 * radius
        items.append(Item(_oriented_box(p + out * t / 2, mark.frame, (8 * radius, 8 * radius, t)), MARK["clamped"]))
        d1 = mark.frame[:, 0]
        tick = _oriented_box(p + out * t / 2 + d1 * 3.5 * radius, mark.frame, (3.2 * radius, 0.8 * radius, 1.2 * t))
        items.append(Item(tick, STRIPE))
    else:
        size = {"pinned": 2.2, "guided": 2.0, "free": 1.6, "unknown": 1.6}[mark.kind]
        items.append(Item(pv.Sphere(radius=size * radius, center=p, theta_resolution=24, phi_resolution=16), MARK[mark.kind]))
    for j in mark.free_axes:
        axis = np.eye(3)[j]
        items.append(Item(pv.Cylinder(center=p, direction=axis, radius=0.35 * radius, height=16 * radius, resolution=12), RAIL))
    return items


def arrow(start: np.ndarray, vector: np.ndarray, radius: float, heads: int = 1):
    """A straight arrow from start along vector, its thickness set by the rod's radius."""
    pv = pyvista()
    length = float(np.linalg.norm(vector))
    direction = vector / length
    head = min(6.0 * radius, 0.45 * length / heads)
    shaft = length - heads * head
    parts = [pv.Cylinder(center=start + direction * shaft / 2, direction=direction, radius=0.55 * radius, height=shaft, resolution=16)]
    for k in range(heads):
        base = start + direction * (shaft + k * head)
        parts.append(pv.Cone(center=base + direction * head / 2, direction=direction, height=head, radius=1.7 * radius, resolution=20))
    return pv.merge(parts)


def load_scales(loads_per_picture: list[list[Load]], size: float) -> dict[str, float]:
    """Arrow length per unit force and per unit couple, shared by the pictures of a sequence."""
    out = {}
    for kind, share in ARROW_SHARE.items():
        biggest = max((ld.magnitude for loads in loads_per_picture for ld in loads if ld.kind == kind), default=0.0)
        out[kind] = share * size / biggest if biggest > 0 else 0.0
    return out


def load_items(load: Load, radius: float, per_unit: float, size: float) -> tuple[Item, np.ndarray]:
    """The arrow of one load and the point for its label. A load pushing into the rod ends at
    the rod; one pulling away starts there (a couple is drawn as a double-headed arrow)."""
    length = max(load.magnitude * per_unit, SHORTEST * ARROW_SHARE[load.kind] * size)
    direction = load.vector / load.magnitude
    gap = 2.4 * radius  # clear of the end's mark
    clear = 5 * radius  # the label sits beyond the arrow's far end
    if direction @ load.outward < 0:
        start = load.point - direction * (gap + length)
        anchor = start - direction * clear
    else:
        start = load.point + direction * gap
        anchor = start + direction * (length + clear)
    mesh = arrow(start, direction * length, radius, heads=2 if load.kind == "moment" else 1)
    return Item(mesh, ARROW[load.kind]), anchor


def rod_picture(
    eq: Equilibrium,
    *,
    scene=None,
    field_name: str = "bending_moment",
    colormap: str | None = None,
    radius: float | None = None,
    size: float | None = None,
    shared_limits: Limits | None = None,
    scales: dict[str, float] | None = None,
) -> Picture:
    """Tube, stripe, end marks and loads of one equilibrium. ``size``, ``shared_limits`` and
    ``scales`` fix the look across the frames of a sequence; by default they are its own."""
    from .fields import colormap as pick_colormap

    size = size or extent(eq.r)
    radius = radius or RADIUS * size
    colours = colour_field(field_name, eq.s, eq.u, eq.m, stiffness=mean_stiffness(eq, scene))
    unit = drawing_unit(size)
    marks = [replace(mk, point=mk.point / unit) for mk in end_marks(eq, scene)]
    loads = [replace(ld, point=ld.point / unit) for ld in loads_of(eq, scene)]  # judged in the scene's units
    if scales is not None:
        scales = {kind: v / unit for kind, v in scales.items()}
    eq, size, radius = in_drawing_units(eq, unit), size / unit, radius / unit
    pic = Picture(colours=colours, unit=unit)
    if colours is not None:
        pic.limits = shared_limits or limits([colours])
        pic.colormap = pick_colormap(colours, colormap)
    painted = colours is not None and not pic.limits.constant
    tube_item = Item(tube(eq, radius, colours), None if painted else PLAIN, scalars=colours.name if painted else None)
    pic.items += [tube_item, Item(stripe(eq, radius), STRIPE), Item(stripe(eq, radius, side=np.pi), BACK_STRIPE)]
    if colours is not None and pic.limits.constant:
        pic.notes.append(f"{colours.label} = {pic.limits.low:.4g} along the rod")
    for mark in marks:
        pic.items += end_items(mark, radius)
    scales = scales or load_scales([loads], size)
    for ld in loads:
        item, anchor = load_items(ld, radius, scales[ld.kind], size)
        pic.items.append(item)
        if ld.labelled:
            pic.labels.append((anchor, ld.label, ARROW[ld.kind]))
    return pic
