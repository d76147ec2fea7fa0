"""The drawn shape: its axis, its displacement from the axis (exaggerated on request), and a
tube radius that does not hide its smallest feature.

A rod under tension near buckling, or a column just past it, bends by a small fraction of
its length: drawn as it is, the picture shows a straight tube. ``render.exaggerate``
multiplies the displacement from the axis (``auto``: enough to make the largest one a tenth
of the rod's length); the picture says so. The axis is the line of the start clamp (its d3
through r(0)), else of the end clamp, else the chord between the ends.

The default tube radius is a share of the drawing's size, made smaller where the rod has a
smaller feature: a quarter of its smallest radius of curvature, and of the largest
displacement from the axis (never below a quarter of the default, and never on account of a
displacement too small to show at that: exaggerate it instead).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium

if TYPE_CHECKING:
    from ..scene.schema import Scene

RADIUS = 0.016  # share of the drawing's size (bounding-box diagonal of the centre line)
FEATURE = 0.25  # the tube's radius at most this share of the smallest feature
THINNEST = 0.25  # ... and at least this share of the default
VISIBLE = 0.1  # 'auto' exaggerates the largest displacement from the axis to this share of the length
MOST = 1e6  # the largest factor 'auto' takes


def extent(r: np.ndarray) -> float:
    """The size of a drawing: the centreline's bounding-box diagonal (never below a tenth of its length)."""
    length = float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))
    return max(float(np.linalg.norm(np.ptp(r, axis=0))), 0.1 * length, 1e-12)


def axis_of(eq: Equilibrium, scene: Scene | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """(a point, the unit direction, what it is) of the rod's axis."""
    D = eq.directors
    clamped = [] if scene is None else [k for k, end in ((0, scene.ends.start), (-1, scene.ends.end)) if end.clamped]
    if clamped:
        k = clamped[0]
        return np.asarray(eq.r[k], float), D[k][:, 2], "the start clamp's d3" if k == 0 else "the end clamp's d3"
    chord = np.asarray(eq.r[-1] - eq.r[0], float)
    if np.linalg.norm(chord) > 1e-9 * max(float(eq.s[-1] - eq.s[0]), 1e-300):
        return np.asarray(eq.r[0], float), chord / np.linalg.norm(chord), "the chord between the ends"
    return np.asarray(eq.r[0], float), D[0][:, 2], "d3 at the start"


def lateral(r: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The displacement of each point of ``r`` from the axis, perpendicular to it, (n, 3)."""
    off = np.asarray(r, float) - point
    return off - np.outer(off @ direction, direction)


def exaggeration(equilibria: list[Equilibrium], factor: float | str, scene: Scene | None = None) -> float:
    """The factor on the displacement from the axis: ``factor`` itself, or for 'auto' a round
    number (1, 2 or 5 times a power of ten) that makes the largest displacement of any of
    ``equilibria`` about VISIBLE of the length (1 where it is already that large, or zero)."""
    if factor != "auto":
        return float(factor)
    from .framing import nice_length

    largest = max(float(np.linalg.norm(lateral(e.r, *axis_of(e, scene)[:2]), axis=1).max()) for e in equilibria)
    length = max(float(e.s[-1] - e.s[0]) for e in equilibria)
    if not largest > 0 or largest >= VISIBLE * length:
        return 1.0
    return float(min(MOST, max(1.0, nice_length(VISIBLE * length / largest))))


def exaggerated(eq: Equilibrium, factor: float, scene: Scene | None = None) -> Equilibrium:
    """The same equilibrium with its displacement from the axis multiplied by ``factor``
    (directors, strains and moments unchanged: only the drawing moves)."""
    if factor == 1:
        return eq
    point, direction, _ = axis_of(eq, scene)
    side = lateral(eq.r, point, direction)
    return dataclasses.replace(eq, r=np.asarray(eq.r, float) + (factor - 1.0) * side)


def smallest_curvature_radius(r: np.ndarray) -> float:
    """The smallest radius of curvature of the polyline: element length over the angle it
    turns by at a node (inf for a straight line)."""
    t = np.diff(np.asarray(r, float), axis=0)
    lengths = np.linalg.norm(t, axis=1)
    t = t / lengths[:, None]
    cos = np.clip(np.einsum("ij,ij->i", t[:-1], t[1:]), -1.0, 1.0)
    angle = np.arccos(cos)
    h = 0.5 * (lengths[:-1] + lengths[1:])
    with np.errstate(divide="ignore"):
        radii = np.where(angle > 0, h / np.where(angle > 0, angle, 1.0), np.inf)
    return float(radii.min()) if radii.size else math.inf


def feature_radius(r: np.ndarray, size: float, point: np.ndarray | None = None, direction: np.ndarray | None = None) -> float:
    """The default tube radius of a drawn centre line ``r`` in a drawing of ``size``."""
    base = RADIUS * size
    radius = min(base, FEATURE * smallest_curvature_radius(r))
    if point is not None:
        amplitude = float(np.linalg.norm(lateral(r, point, direction), axis=1).max())
        if FEATURE * amplitude >= THINNEST * base:  # thinning can show it
            radius = min(radius, FEATURE * amplitude)
    return max(radius, THINNEST * base)
