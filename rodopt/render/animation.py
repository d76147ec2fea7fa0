"""A sequence of equilibria (a sweep, a continuation) as an animation with a fixed camera.

Everything that could jump between frames is fixed over the whole sequence: the camera
frames every frame's drawing, the tube radius, the colour limits and the arrow lengths per
unit load are shared, so what changes on screen is what changed in the rod.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .draw import load_scales, mark_size, rod_picture, tube_radius
from .shape import exaggerated, exaggeration, extent
from .fields import colour_field, limits
from .framing import VIEWS, frame
from .scenery import loads_of, mean_stiffness
from .views import REGION, Canvas, header_height, plan_notes

if TYPE_CHECKING:
    import os
    from collections.abc import Iterable

    from ..equilibrium import Equilibrium
    from ..scene.schema import Render, Scene

log = logging.getLogger("rodopt.render")


def _frames_writer(path: Path, fps: float):
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _write_gif
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError(f"{path}: MP4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); .gif works without it") from None
        return _write_mp4
    raise ValueError(f"{path}: expected a .gif or .mp4 file name")


def _write_gif(path: Path, images: list[np.ndarray], fps: float) -> None:
    from PIL import Image

    frames = [Image.fromarray(img) for img in images]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)


def _write_mp4(path: Path, images: list[np.ndarray], fps: float) -> None:
    import imageio_ffmpeg

    h, w, _ = images[0].shape
    even = [np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge") for img in images]  # yuv420p wants even sizes
    writer = imageio_ffmpeg.write_frames(str(path), (w + w % 2, h + h % 2), fps=fps, macro_block_size=1, quality=8)
    writer.send(None)
    for img in even:
        writer.send(np.ascontiguousarray(img))
    writer.close()


def animate(
    equilibria: Equilibrium | str | os.PathLike | Iterable[Equilibrium | str | os.PathLike],
    path: str | Path,
    *,
    scene: Scene | None = None,
    options: Render | None = None,
    view: str = "iso",
    fps: float = 8.0,
    titles: list[str] | None = None,
) -> Path:
    """Render ``equilibria`` (Equilibrium objects, or solution .npz files / run directories,
    or one directory of .npz files) frame by frame into a GIF or MP4 at ``path``."""
    from ..scene.schema import Render
    from .backend import select_backend
    from .sources import solutions

    options = options or (scene.render if scene is not None else Render())
    path = Path(path)
    write = _frames_writer(path, fps)
    eqs = [s.equilibrium for s in solutions(equilibria)]
    if not eqs:
        raise ValueError("animate: no equilibria given")
    select_backend()
    t0 = time.perf_counter()
    factor = exaggeration(eqs, options.exaggerate, scene)
    drawn = [exaggerated(e, factor, scene) for e in eqs]
    size = max(extent(d.r) for d in drawn)
    radius = options.radius or min(tube_radius(e, scene, size) for e in eqs)
    marks = min(mark_size(e, scene, size, radius) for e in eqs)
    fields = [colour_field(options.field, e.s, e.u, e.m, stiffness=mean_stiffness(e, scene)) for e in eqs]
    shared = limits(fields) if fields[0] is not None else None
    scales = load_scales([loads_of(e, scene) for e in eqs], size)
    pictures = [
        rod_picture(e, scene=scene, field_name=options.field, colormap=options.colormap, radius=radius, size=size,
                    shared_limits=shared, scales=scales, exaggerate=factor, marks=marks)
        for e in eqs
    ]  # fmt: skip
    titles = titles or [f"{k + 1} / {len(eqs)}" for k in range(len(eqs))]
    header = max(header_height(options.size, "", plan_notes(p, options.size)[0], t) for p, t in zip(pictures, titles))
    top = 1 - header / options.size[1]
    camera = frame(np.vstack([p.points() for p in pictures]), [view], options.size, region=(*REGION[:3], top))[view]
    canvas = Canvas(options.size, options.background)
    images = []
    try:
        for pic, title in zip(pictures, titles):
            canvas.show(pic, title=title)
            images.append(canvas.shoot(camera, VIEWS[view][2]))
    finally:
        canvas.close()
    write(path, images, fps)
    log.debug("animation of %d frames in %.2f s", len(images), time.perf_counter() - t0)
    return path
