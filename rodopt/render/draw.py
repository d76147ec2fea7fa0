"""A rod as vtk meshes (rodopt.render.meshes): the tube, the stripe along d1, the end marks and the end loads.

Geometry is built here without a camera or window; ``views`` puts it in a plotter. Sizes of
everything drawn derive from one length, the tube radius, so that a rod of any size or shape
looks the same; arrow lengths derive from the size of the drawing, magnitudes go in labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry.self_intersection import self_intersection
from ..summary.contact import contact_radius
from .fields import ColourField, Limits, colour_field, limits
from . import meshes
from .labels import Label
from .meshes import Mesh
from .shape import axis_of, exaggerated, exaggeration, extent, feature_radius, lateral
from .scenery import EndMark, Load, end_marks, loads_of, mean_stiffness

if TYPE_CHECKING:
    from ..scene.schema import Scene

STRIPE = "#f4f4f4"  # the stripe along d1 and the d1 tick on a clamp: light on any colour map
BACK_STRIPE = "#1e1e1e"  # the stripe along -d1, so that one of the two faces every camera
MARK = {"clamped": "#505050", "pinned": "#303030", "guided": "#303030", "free": "#f2f2f2", "unknown": "#9a9a9a"}
RAIL = "#8c8c8c"
ARROW = {"force": "#d62728", "moment": "#7b3fb5", "distributed": "#e07b00"}
PLAIN = "#4a7fb5"  # the tube when it is not coloured by a field

# shares of the drawing's size (bounding-box diagonal of the centreline; the tube's: rodopt.render.shape)
FORCE_ARROW = 0.22  # the largest force arrow
MOMENT_ARROW = 0.16  # the largest moment arrow
SHORTEST = 0.25  # a smaller load still gets this share of the largest arrow, so it shows
DISTRIBUTED_ARROW = 0.12  # the largest force-per-length arrow along the rod
ARROW_SHARE = {"force": FORCE_ARROW, "moment": MOMENT_ARROW, "distributed": DISTRIBUTED_ARROW}


@dataclass
class Item:
    """One mesh of a picture: a fixed colour, or the name of the point-data array that colours
    it, and its opacity."""
    mesh: object
    colour: str | None = None
    scalars: str | None = None
    opacity: float = 1.0


@dataclass
class Picture:
    """What one image holds before a camera looks at it."""

    items: list[Item] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)  # placed per view (rodopt.render.labels)
    colours: ColourField | None = None
    limits: Limits | None = None
    colormap: str | None = None
    notes: list[str] = field(default_factory=list)  # lines under the title
    unit: float = 1.0  # scene length units per drawing unit (see drawing_unit)

    def points(self) -> np.ndarray:
        """Every point drawn, for framing; labels count with their anchor."""
        pts = [np.asarray(it.mesh.points) for it in self.items]
        pts += [np.atleast_2d(label.point) for label in self.labels]
        return np.vstack(pts)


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


def polyline(points: np.ndarray) -> Mesh:
    """The points joined in order as one polyline (the centre line, before it is a tube)."""
    return meshes.polyline(np.asarray(points, float))


def tube(eq: Equilibrium, radius: float, colours: ColourField | None) -> Mesh:
    """The centre line as a tube of ``radius``, carrying the colour field's values at the nodes."""
    line = polyline(eq.r)
    if colours is not None:
        line.add_point_array(colours.name, colours.values)
    return meshes.tube(line, radius, sides=24)


def _across(eq: Equilibrium) -> np.ndarray:
    """d1 and d2 made perpendicular to the drawn centre line (they are to O(h) on a solution;
    an exaggerated shape's tangent is not d3): (N+1, 3, 2)."""
    D = eq.directors
    t = np.gradient(np.asarray(eq.r, float), axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    d1 = D[:, :, 0] - np.einsum("ij,ij->i", D[:, :, 0], t)[:, None] * t
    d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
    return np.stack([d1, np.cross(t, d1)], axis=2)


def stripe(eq: Equilibrium, radius: float, *, side: float = 0.0, half_width: float = 0.4) -> Mesh:
    """A band painted on the tube at the angle ``side`` from d1 towards d2 (half_width in
    radians): it winds round the rod as the material frame twists."""
    D = _across(eq)
    angles = side + np.linspace(-half_width, half_width, 5)
    k = len(angles)
    ring = np.cos(angles)[None, :, None] * D[:, None, :, 0] + np.sin(angles)[None, :, None] * D[:, None, :, 1]
    points = (eq.r[:, None, :] + 1.04 * radius * ring).reshape(-1, 3)  # just outside the tube's facets
    i, j = np.meshgrid(np.arange(len(eq.r) - 1), np.arange(k - 1), indexing="ij")
    a = (i * k + j).ravel()
    return meshes.quads(points, np.column_stack([a, a + 1, a + k + 1, a + k]))


def end_items(mark: EndMark, radius: float) -> list[Item]:
    """The mark of one end, sized by ``radius``: a plate across a clamped frame with a tick along
    its d1, a ball at a pinned, guided or free end, rails along the directions a guided end
    may slide."""
    p, out = mark.point, mark.outward
    items = []
    if mark.kind == "clamped":
        # a plate across the clamped frame; its edges and the tick show where d1 points
        t = 1.5 * radius
        items.append(Item(meshes.box((8 * radius, 8 * radius, t), p + out * t / 2, mark.frame), MARK["clamped"]))
        d1 = mark.frame[:, 0]
        tick = meshes.box((3.2 * radius, 0.8 * radius, 1.2 * t), p + out * t / 2 + d1 * 3.5 * radius, mark.frame)
        items.append(Item(tick, STRIPE))
    else:
        size = {"pinned": 2.2, "guided": 2.0, "free": 1.6, "unknown": 1.6}[mark.kind]
        items.append(Item(meshes.sphere(p, size * radius, theta=24, phi=16), MARK[mark.kind]))
    for j in mark.free_axes:
        axis = np.eye(3)[j]
        items.append(Item(meshes.cylinder(p, axis, 0.35 * radius, 16 * radius, resolution=12), RAIL))
    return items


def arrow(start: np.ndarray, vector: np.ndarray, radius: float, heads: int = 1) -> Mesh:
    """A straight arrow from start along vector, its thickness set by the rod's radius."""
    length = float(np.linalg.norm(vector))
    direction = vector / length
    head = min(6.0 * radius, 0.45 * length / heads)
    shaft = length - heads * head
    parts = [meshes.cylinder(start + direction * shaft / 2, direction, 0.55 * radius, shaft, resolution=16)]
    for k in range(heads):
        base = start + direction * (shaft + k * head)
        parts.append(meshes.cone(base + direction * head / 2, direction, head, 1.7 * radius, resolution=20))
    return meshes.merge(parts)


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


def tube_radius(eq: Equilibrium, scene: Scene | None, size: float) -> float:
    """The tube radius of an equilibrium drawn in a drawing of ``size``: the scene's
    rod.radius, else from its features."""
    if scene is not None and scene.rod.radius is not None:
        return float(scene.rod.radius)
    return mark_size(eq, scene, size)


def mark_size(eq: Equilibrium, scene: Scene | None, size: float, radius: float | None = None) -> float:
    """The length end marks and arrows are sized by: the default tube radius (from the
    drawing's size and the rod's features), or a third of a thicker tube's, so that a clamp
    still shows round a rod drawn at its own radius."""
    point, direction, _ = axis_of(eq, scene)
    default = feature_radius(eq.r, size, point, direction)
    return max(default, radius / 3) if radius else default


def rod_picture(
    eq: Equilibrium,
    *,
    scene: Scene | None = None,
    field_name: str = "bending_moment",
    colormap: str | None = None,
    radius: float | None = None,
    size: float | None = None,
    shared_limits: Limits | None = None,
    scales: dict[str, float] | None = None,
    exaggerate: float | str = 1.0,
    marks: float | None = None,
) -> Picture:
    """Tube, stripe, end marks and loads of one equilibrium. ``size``, ``shared_limits`` and
    ``scales`` fix the look across the frames of a sequence; by default they are its own.
    ``radius``: the tube's (default: the scene's rod.radius, else from the drawing's size and
    the rod's smallest feature, rodopt.render.shape); ``marks``: the size of the end marks
    and arrows (default: rodopt.render.draw.mark_size); ``exaggerate``: a factor on the
    displacement from the axis, or 'auto'."""
    from .fields import colormap as pick_colormap

    factor = exaggeration([eq], exaggerate, scene)
    true, eq = eq, exaggerated(eq, factor, scene)
    point, direction, axis = axis_of(eq, scene)
    size = size or extent(eq.r)
    radius = radius or tube_radius(true, scene, size)  # the rod's features, not those exaggeration makes
    marks = marks or mark_size(true, scene, size, radius)
    colours = colour_field(field_name, eq.s, eq.u, eq.m, stiffness=mean_stiffness(eq, scene))
    amplitude = float(np.linalg.norm(lateral(eq.r, point, direction), axis=1).max())  # in the scene's units
    unit = drawing_unit(size)
    ends = [replace(mk, point=mk.point / unit) for mk in end_marks(eq, scene)]
    loads = [replace(ld, point=ld.point / unit) for ld in loads_of(eq, scene)]  # judged in the scene's units
    if scales is not None:
        scales = {kind: v / unit for kind, v in scales.items()}
    eq, size, radius, marks = in_drawing_units(eq, unit), size / unit, radius / unit, marks / unit
    pic = Picture(colours=colours, unit=unit)
    if colours is not None:
        pic.limits = shared_limits or limits([colours])
        pic.colormap = pick_colormap(colours, colormap)
    painted = colours is not None and not pic.limits.constant
    tube_item = Item(tube(eq, radius, colours), None if painted else PLAIN, scalars=colours.name if painted else None)
    pic.items += [tube_item, Item(stripe(eq, radius), STRIPE), Item(stripe(eq, radius, side=np.pi), BACK_STRIPE)]
    if colours is not None and pic.limits.constant:
        pic.notes.append(f"{colours.label} = {pic.limits.low:.4g} along the rod")
    if factor != 1:
        pic.notes.append(f"EXAGGERATED: the displacement from the axis ({axis}) is drawn {factor:g} times larger")
    elif 1e-8 * (true.s[-1] - true.s[0]) < amplitude < radius * unit:
        pic.notes.append(f"the largest displacement from the axis, {amplitude:.2g}, is thinner than the tube: "
                         "render.exaggerate: auto shows it")
    through = self_intersection(true.s, true.r, None if scene is None else contact_radius(scene.rod)[0])
    if through.intersects:
        pic.notes.append(f"the rod passes through itself (s = {through.s1:.3g} and {through.s2:.3g}): "
                         "rodopt does not model contact")
    for mark in ends:
        pic.items += end_items(mark, marks)
    scales = scales or load_scales([loads], size)
    for ld in loads:
        item, anchor = load_items(ld, marks, scales[ld.kind], size)
        pic.items.append(item)
        if ld.labelled:
            pic.labels.append(Label(anchor, ld.label, ARROW[ld.kind], ld.point))
    return pic
