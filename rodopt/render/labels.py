"""Where the load labels go in each view: beside their arrows, clear of each other.

A label is anchored beyond the far end of its arrow in 3-D, but two ends seen along the rod
(the top view of a rod clamped on the z axis) project onto one pixel, and an arrow seen end
on puts its label on the rod. So labels are placed per view, in pixels: each at its anchor
if that is free, else at the nearest free place around it, searched along the arrow's
direction on screen first; a place is free when it is inside the drawing's region and does
not overlap a label already placed; among free places, one that covers fewer drawn points is
better.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .framing import Camera

HEIGHT = 1.5  # a line's height in pixels per point of font size (VTK's Arial, measured)
# character widths likewise, by kind (measured to within 8 % on sentences, capitals, digits)
NARROW, WIDE = set("il.,:;|!'j()[]"), set("mwMW")


def text_width(text: str, font_size: float) -> float:
    """The width in pixels of ``text`` drawn at ``font_size``, a little generously."""
    total = 0.0
    for c in text:
        total += (0.45 if c in NARROW else 1.8 if c in WIDE else 0.6 if c == " " else 1.25 if c.isupper()
                  else 0.7 if c in "ft" else 1.05)
    return 1.08 * font_size * total


def wrap(text: str, width: float, font_size: float) -> list[str]:
    """``text`` broken at spaces into lines no wider than ``width`` pixels (a word longer than
    that keeps a line of its own)."""
    lines: list[str] = []
    for word in text.split():
        if lines and text_width(f"{lines[-1]} {word}", font_size) <= width:
            lines[-1] += f" {word}"
        else:
            lines.append(word)
    return lines or [""]


@dataclass(frozen=True)
class Label:
    """A label of a load: its 3-D anchor, text, colour, and the point its arrow starts from."""

    point: np.ndarray
    text: str
    colour: str
    base: np.ndarray


def project(points: np.ndarray, camera: Camera, size: tuple[int, int]) -> np.ndarray:
    """Pixel coordinates (x right, y up, from the lower left corner) of 3-D points seen by ``camera``."""
    W, H = size
    per_pixel = 2 * camera.parallel_scale / H
    d = np.atleast_2d(points) - camera.focal_point
    return np.column_stack([W / 2 + d @ camera.right / per_pixel, H / 2 + d @ camera.up / per_pixel])


def _box(centre, w, h):
    return np.array([centre[0] - w / 2, centre[1] - h / 2, centre[0] + w / 2, centre[1] + h / 2])


def _padded(box, pad):
    return box + np.array([-pad, -pad, pad, pad])


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


SOLID = 64  # a mesh with fewer points (a clamp's plate) covers its whole outline on screen


def place(labels: list[Label], camera: Camera, size: tuple[int, int], font_size: int, *, obstacles: list[np.ndarray], region: tuple[float, float, float, float]) -> list[np.ndarray]:
    """The lower-left pixel of each label's text. ``obstacles``: the 3-D points of each mesh
    drawn; ``region``: (left, bottom, right, top) in pixels that labels must stay inside."""
    if not labels:
        return []
    meshes = [project(pts, camera, size) for pts in obstacles if len(pts)]
    drawn = np.vstack([m for m in meshes if len(m) >= SOLID] or [np.empty((0, 2))])
    solids = [np.array([*m.min(axis=0), *m.max(axis=0)]) for m in meshes if len(m) < SOLID]
    everything = np.vstack(meshes) if meshes else np.empty((0, 2))
    centre = everything.mean(axis=0) if len(everything) else np.array(size, float) / 2
    h = HEIGHT * font_size
    placed: list[np.ndarray] = []
    out = []
    for label in labels:
        w = text_width(label.text, font_size)
        anchor, base = project(np.vstack([label.point, label.base]), camera, size)
        away = anchor - base
        if np.linalg.norm(away) < 0.5 * h:  # the arrow is seen end on: move away from the drawing
            away = base - centre if np.linalg.norm(base - centre) > 0 else np.array([0.0, 1.0])
        away = away / np.linalg.norm(away)
        best, best_cost = anchor, np.inf
        for distance in np.arange(0, 30) * 0.7 * h:
            for turn in (0, 45, -45, 90, -90, 135, -135, 180) if distance else (0,):
                c, s = np.cos(np.radians(turn)), np.sin(np.radians(turn))
                at = anchor + distance * np.array([c * away[0] - s * away[1], s * away[0] + c * away[1]])
                box = _box(at, w, h)
                if any(_overlap(_padded(box, 0.25 * h), other) for other in placed):
                    continue
                inside = box[0] >= region[0] and box[1] >= region[1] and box[2] <= region[2] and box[3] <= region[3]
                clear = _padded(box, 0.4 * h)  # a margin round the text, so that it does not touch the drawing
                covered = np.count_nonzero((drawn[:, 0] > clear[0]) & (drawn[:, 0] < clear[2])
                                           & (drawn[:, 1] > clear[1]) & (drawn[:, 1] < clear[3]))
                covered += 10 * sum(_overlap(clear, solid) for solid in solids)
                cost = (0 if inside else 1e6) + 10 * covered + distance
                if cost < best_cost:
                    best, best_cost = at, cost
            if best_cost <= distance:  # free, inside, covering nothing: the nearest such place
                break
        box = _box(best, w, h)
        placed.append(box)
        out.append(np.array([box[0], box[1]]))
    return out
