"""Pictures of a rod from the isometric and the three axis views, and a panel of them."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .draw import Picture, pyvista
from .framing import REGION, VIEWS, Camera, frame, nice_length
from .labels import place, wrap

if TYPE_CHECKING:
    from collections.abc import Sequence

log = logging.getLogger("rodopt.render")


LINE = 2.0  # a text line's height in pixels per point of font size (measured: 1.9)
BANNER = "#c0392b"


def text_colour(background: str) -> str:
    """Black on a light background, white on a dark one (by its luminance)."""
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(background)
    return "#000000" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5 else "#ffffff"


def font_size(height: int) -> int:
    """The title's font size for an image ``height`` pixels high (at least 7)."""
    return max(7, round(height / 40))


def label_font_size(height: int) -> int:
    """The load labels' font: smaller than the title's, as point labels were."""
    return max(5, round(0.6 * font_size(height)))


def plan_notes(picture: Picture, size: tuple[int, int]) -> tuple[list[str], str, int]:
    """The header's note lines (wrapped), and the colour bar's title and its font size."""
    W, H = size
    fs = font_size(H)
    notes = list(picture.notes)
    label, title_fs = "", fs
    if picture.colours is not None and not picture.limits.constant:
        label = picture.colours.label
        # the bar's title is centred over it, in the right margin: shrink it to fit, or name
        # the field in the header where even that would be too small to read
        title_fs = min(fs, int(0.27 * W / (0.9 * len(label))))
        if title_fs < 7:
            notes.insert(0, f"colour: {label}")
            label, title_fs = "", fs
    small = max(6, round(0.8 * fs))
    return [ln for note in notes for ln in wrap(note, 0.96 * W, small)], label, title_fs


def header_lines(size: tuple[int, int], title: str, view_title: str, banner: str, notes: list[str]) -> list[tuple[str, int, str]]:
    """Lines above the drawing: (text, font size, colour); ink is filled in by the canvas."""
    fs = font_size(size[1])
    small = max(6, round(0.8 * fs))
    width = 0.96 * size[0]
    lines = [(ln, fs, "") for ln in wrap(f"{title}{': ' if title and view_title else ''}{view_title}", width, fs)]
    if banner:
        lines += [(ln, fs, BANNER) for ln in wrap(banner, width, fs)]
    return lines + [(note, small, "") for note in notes]


LONGEST_VIEW_TITLE = max((v[2] for v in VIEWS.values()), key=len)


def header_height(size: tuple[int, int], banner: str, notes: list[str], title: str = "") -> float:
    """Pixels the header takes at the top of an image (with ``title`` and the longest view
    title, so that every view of a panel or an animation keeps its drawing below it)."""
    H = size[1]
    return 0.04 * H + sum(LINE * s for _, s, _ in header_lines(size, title or "x", LONGEST_VIEW_TITLE, banner, notes))


class Canvas:
    """One off-screen plotter that draws a picture from several cameras."""

    def __init__(self, size: tuple[int, int], background: str = "#ffffff"):
        pv = pyvista()
        self.size = tuple(int(x) for x in size)
        self.background = background
        self.ink = text_colour(background)
        self.plotter = pv.Plotter(off_screen=True, window_size=list(self.size))
        self.plotter.set_background(background)
        self.plotter.enable_parallel_projection()
        self.plotter.enable_anti_aliasing("msaa", multi_samples=4)
        self._header_actors = self._label_actors = 0
        self.labels, self.drawn = [], []

    def show(self, picture: Picture, *, title: str = "", banner: str = "") -> None:
        """Replace what is drawn by ``picture`` (the camera is set by ``shoot``)."""
        p, fs = self.plotter, font_size(self.size[1])
        p.clear_actors()  # meshes, labels, texts and the colour bar of the last picture
        p.scalar_bars.clear()
        self.notes, bar_title, bar_fs = plan_notes(picture, self.size)
        self.unit = picture.unit
        for item in picture.items:
            kw = dict(smooth_shading=True, opacity=item.opacity, specular=0.2, render=False)
            if item.scalars is not None:
                lim = picture.limits
                bar = dict(
                    title=bar_title, vertical=True, position_x=0.84, position_y=0.14, width=0.05, height=0.64,
                    fmt="%.3g", n_labels=5, title_font_size=bar_fs, label_font_size=round(0.85 * fs), color=self.ink, bold=False,
                )  # fmt: skip
                p.add_mesh(item.mesh, scalars=item.scalars, cmap=picture.colormap, clim=(lim.low, lim.high), scalar_bar_args=bar, **kw)
            else:
                p.add_mesh(item.mesh, color=item.colour, **kw)
        self.labels = picture.labels
        # every mesh's points, thinned to enough to see what a label would cover
        self.drawn = [np.asarray(it.mesh.points)[:: max(1, it.mesh.n_points // 5000)] for it in picture.items]
        self.title, self.banner = title, banner
        if not getattr(self, "_axes", False):
            p.add_axes(interactive=False, color=self.ink, line_width=2, viewport=(0.84, 0.0, 0.98, 0.14))  # under the colour bar
            self._axes = True

    def header(self, view_title: str = "") -> list[tuple[str, int, str]]:
        """The header's lines above the drawing for ``view_title``, with the canvas's ink filled in."""
        return [(text, s, colour or self.ink) for text, s, colour in header_lines(self.size, self.title, view_title, self.banner, self.notes)]

    def shoot(self, camera: Camera, title: str) -> np.ndarray:
        """The image seen by ``camera``, with ``title`` and a scale bar, as (height, width, 3) uint8."""
        p, (W, H) = self.plotter, self.size
        fs = font_size(H)
        p.camera_position = camera.as_pyvista()
        p.camera.parallel_scale = camera.parallel_scale
        p.renderer.ResetCameraClippingRange()
        y = H - 0.02 * H
        for k, (text, size, colour) in enumerate(self.header(title)):
            y -= LINE * size
            p.add_text(text, position=(int(0.02 * W), int(y)), font_size=size, color=colour, name=f"header-{k}", render=False)
        for k in range(len(self.header(title)), self._header_actors):
            p.remove_actor(f"header-{k}", render=False)
        self._header_actors = max(self._header_actors, len(self.header(title)))
        region = (0.01 * W, 0.1 * H, REGION[2] * W + 0.02 * W, y - 0.01 * H)  # below the header, left of the colour bar
        lfs = label_font_size(H)
        corners = place(self.labels, camera, self.size, lfs, obstacles=self.drawn, region=region)
        for k, (label, corner) in enumerate(zip(self.labels, corners)):
            p.add_text(label.text, position=(int(corner[0]), int(corner[1])), font_size=lfs, color=label.colour, name=f"label-{k}", render=False)
        for k in range(len(self.labels), self._label_actors):
            p.remove_actor(f"label-{k}", render=False)
        self._label_actors = max(self._label_actors, len(self.labels))
        self._scale_bar(2 * camera.parallel_scale / H, fs)
        p.render()  # nothing above renders by itself (each would cost a frame)
        return p.screenshot(return_img=True)

    def _scale_bar(self, per_pixel: float, fs: int) -> None:
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
        from vtkmodules.vtkRenderingCore import vtkActor2D, vtkPolyDataMapper2D

        p, (W, H) = self.plotter, self.size
        length = nice_length(0.2 * W * per_pixel)
        px = length / per_pixel
        x0, y0, tick = 0.03 * W, 0.05 * H, 0.012 * H
        pts = vtkPoints()
        for x, y in ((x0, y0 + tick), (x0, y0), (x0 + px, y0), (x0 + px, y0 + tick)):
            pts.InsertNextPoint(x, y, 0)
        cells = vtkCellArray()
        cells.InsertNextCell(4)
        for k in range(4):
            cells.InsertCellPoint(k)
        poly = vtkPolyData()
        poly.SetPoints(pts)
        poly.SetLines(cells)
        mapper = vtkPolyDataMapper2D()
        mapper.SetInputData(poly)
        if getattr(self, "_bar", None) is not None:
            p.renderer.RemoveActor(self._bar)
        self._bar = vtkActor2D()
        self._bar.SetMapper(mapper)
        self._bar.GetProperty().SetColor(*pyvista().Color(self.ink).float_rgb)
        self._bar.GetProperty().SetLineWidth(max(1, round(H / 300)))
        p.renderer.AddActor(self._bar)
        p.add_text(f"{length * getattr(self, 'unit', 1.0):g}", position=(int(x0 + px + 0.01 * W), int(y0 - 0.3 * fs)), font_size=fs, color=self.ink, name="scale", render=False)

    def close(self) -> None:
        """Release the off-screen plotter (and its OpenGL context)."""
        self.plotter.close()


def panel(images: list[np.ndarray], background: str) -> np.ndarray:
    """The images side by side: one row for two, two rows of two for three or four."""
    from matplotlib.colors import to_rgb

    h, w, _ = images[0].shape
    cols = 1 if len(images) == 1 else 2
    rows = -(-len(images) // cols)
    out = np.empty((rows * h, cols * w, 3), np.uint8)
    out[:] = (np.array(to_rgb(background)) * 255).round().astype(np.uint8)
    for k, img in enumerate(images):
        i, j = divmod(k, cols)
        out[i * h : (i + 1) * h, j * w : (j + 1) * w] = img
    return out


def save_png(image: np.ndarray, path: Path) -> None:
    """Write an (h, w, 3) uint8 image as a PNG file."""
    from PIL import Image

    # zlib level 1: a third of the encoding time of the default level, files ~25 % larger
    Image.fromarray(image).save(path, compress_level=1)


@dataclass
class Rendered:
    """The files render_views wrote (names relative to its directory) and the seconds each took."""
    files: list[str] = field(default_factory=list)  # names relative to the output directory
    seconds: dict[str, float] = field(default_factory=dict)  # per file


def render_views(
    picture: Picture, directory: Path, *, views: Sequence[str], size: tuple[int, int], background: str = "#ffffff", panel_too: bool = True, prefix: str = "rod", title: str = "", banner: str = "",
    canvas: Canvas | None = None,
) -> Rendered:
    """``prefix``_<view>.png for each view and ``prefix``_panel.png, into ``directory``.
    ``canvas``: draw on this one (of the same size and background; the caller closes it), so
    that several pictures share one off-screen window and its OpenGL context."""
    directory = Path(directory)
    out = Rendered()
    t0 = time.perf_counter()
    own = canvas is None
    if own:
        canvas = Canvas(size, background)
    elif canvas.size != tuple(int(x) for x in size) or canvas.background != background:
        raise ValueError(f"canvas of {canvas.size} on {canvas.background}: expected {tuple(size)} on {background}")
    try:
        canvas.show(picture, title=title, banner=banner)
        top = 1 - header_height(size, banner, canvas.notes, title) / size[1]  # the drawing stays below the header
        cameras = frame(picture.points(), views, size, region=(*REGION[:3], top))
        images = []
        for view in views:
            t = time.perf_counter()
            img = canvas.shoot(cameras[view], VIEWS[view][2])
            name = f"{prefix}_{view}.png"
            save_png(img, directory / name)
            images.append(img)
            out.files.append(name)
            # the first image also pays for the window and the OpenGL context
            out.seconds[name] = time.perf_counter() - (t0 if len(images) == 1 else t)
    finally:
        if own:
            canvas.close()
    if panel_too and len(images) > 1:
        t = time.perf_counter()
        name = f"{prefix}_panel.png"
        save_png(panel(images, background), directory / name)
        out.files.append(name)
        out.seconds[name] = time.perf_counter() - t
    log.debug("rendered %s in %.2f s", ", ".join(out.files), time.perf_counter() - t0)
    return out
