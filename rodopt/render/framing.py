"""Cameras that frame whatever is drawn: parallel projection, one scale for all views.

A parallel projection keeps lengths measurable (so a scale bar is true) and lets the axis
views read as engineering drawings. The scale (world units per pixel) is the largest any of
the views needs, so the panel shows every view at the same scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

# view: (direction from the focal point to the camera, view-up, title)
VIEWS = {
    "iso": ((1.0, 1.0, 1.0), (0.0, 0.0, 1.0), "isometric"),
    "xy": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), "top: x-y plane"),
    "xz": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0), "front: x-z plane"),
    "yz": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), "side: y-z plane"),
}

# Share of the image the drawing may fill: (left, bottom, right, top); the margins hold the
# title (top), the scale bar and axes (bottom) and the colour bar (right).
REGION = (0.05, 0.13, 0.80, 0.90)


@dataclass(frozen=True)
class Camera:
    """A parallel-projection camera: where it stands, what it looks at, its up and right
    directions, and half the image height in world units."""
    position: np.ndarray
    focal_point: np.ndarray
    up: np.ndarray
    parallel_scale: float  # half the image height, in world units
    right: np.ndarray


def view_axes(view: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(towards the camera, right, up), orthonormal."""
    back, up, _ = VIEWS[view]
    back = np.asarray(back) / np.linalg.norm(back)
    right = np.cross(-back, up)
    right /= np.linalg.norm(right)
    return back, right, np.cross(right, -back)


def frame(points: np.ndarray, views: Sequence[str], size: tuple[int, int], region: tuple[float, float, float, float] = REGION) -> dict[str, Camera]:
    """One camera per view, with the points inside ``region`` of a ``size`` = (width, height) image."""
    points = np.asarray(points, float)
    W, H = size
    left, bottom, right_edge, top = region
    boxes = {}
    scale = 0.0  # world units per pixel
    for view in views:
        back, right, up = view_axes(view)
        x, y = points @ right, points @ up
        boxes[view] = (x.min(), x.max(), y.min(), y.max())
        scale = max(scale, (x.max() - x.min()) / ((right_edge - left) * W), (y.max() - y.min()) / ((top - bottom) * H))
    if not scale > 0:
        scale = 1.0 / H  # a single point: any scale frames it
    spread = float(np.ptp(points, axis=0).max())
    depth = 2 * spread if spread > 0 else 1.0  # the camera beyond every point, in the drawing's units
    cameras = {}
    for view in views:
        back, right, up = view_axes(view)
        x0, x1, y0, y1 = boxes[view]
        centre = points.mean(axis=0)
        centre = centre - right * (centre @ right) - up * (centre @ up)  # keep only the depth
        # the box centre appears at the region's centre: shift the focal point by the offset
        px = ((left + right_edge) / 2 - 0.5) * W * scale
        py = ((bottom + top) / 2 - 0.5) * H * scale
        focal = centre + right * ((x0 + x1) / 2 - px) + up * ((y0 + y1) / 2 - py)
        cameras[view] = Camera(focal + back * 4 * depth, focal, up, 0.5 * H * scale, right)
    return cameras


def nice_length(target: float) -> float:
    """1, 2 or 5 times a power of ten, at most ``target``."""
    if not target > 0:
        return 0.0
    power = 10.0 ** math.floor(math.log10(target))
    return max(m * power for m in (1, 2, 5) if m * power <= target)
