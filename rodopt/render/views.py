"""Pictures of a rod from the isometric and the three axis views, and a panel of them."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

# colours by the scene's own table (matplotlib's rules and names, held to it by
# tests/test_colours.py): importing matplotlib for them cost a run 0.13 s
from ..scene.colours import lookup_table, to_rgb
from .draw import Picture
from .framing import REGION, VIEWS, Camera, frame, nice_length
from .labels import place, wrap

if TYPE_CHECKING:
    from collections.abc import Sequence

log = logging.getLogger("rodopt.render")


LINE = 2.0  # a text line's height in pixels per point of font size (measured: 1.9)
BANNER = "#c0392b"


def text_colour(background: str) -> str:
    """Black on a light background, white on a dark one (by its luminance)."""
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


def colormap_bytes(name: str) -> np.ndarray:
    """The matplotlib colormap ``name`` as 256 RGBA bytes ((256, 4) uint8): vtk's lookup table,
    and what scripts/make_colour_table.py keeps of the default colormaps."""
    from matplotlib import colormaps

    return (colormaps[name](np.linspace(0, 1, 256)) * 255).round().astype(np.uint8)


def _lookup_table(name: str, low: float, high: float):
    """The matplotlib colormap ``name`` in 256 colours over [low, high], as vtk's lookup table
    (the default colormaps from the scene's colour table: matplotlib's import cost a run 0.08 s)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import VTK_UNSIGNED_CHAR, vtkLookupTable

    kept = lookup_table(name)
    table = np.array(kept, np.uint8) if kept is not None else colormap_bytes(name)
    lut = vtkLookupTable()
    lut.SetNumberOfTableValues(256)
    lut.SetTable(numpy_to_vtk(table, deep=True, array_type=VTK_UNSIGNED_CHAR))
    lut.SetRange(low, high)
    return lut


class Canvas:
    """One off-screen vtk render window that draws a picture from several cameras (vtk alone,
    without pyvista: rodopt.render.meshes says why)."""

    def __init__(self, size: tuple[int, int], background: str = "#ffffff"):
        import vtkmodules.vtkRenderingFreeType  # noqa: F401  (text)
        import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the OpenGL windows; the backend is chosen by rodopt.render.backend)
        from vtkmodules.vtkRenderingAnnotation import vtkAxesActor
        from vtkmodules.vtkRenderingCore import vtkLightKit, vtkRenderer, vtkRenderWindow

        self.size = tuple(int(x) for x in size)
        self.background = background
        self.ink = text_colour(background)
        self.window = vtkRenderWindow()
        self.window.SetOffScreenRendering(1)
        self.window.SetSize(*self.size)
        self.window.SetMultiSamples(4)  # anti-aliased edges (4x MSAA)
        self.window.SetNumberOfLayers(2)
        self.renderer = vtkRenderer()
        self.renderer.SetBackground(*to_rgb(background))
        vtkLightKit().AddLightsToRenderer(self.renderer)
        self.renderer.GetActiveCamera().ParallelProjectionOn()
        self.window.AddRenderer(self.renderer)
        # the axes marker: a second layer in the corner under the colour bar, looking the same way
        self.corner = vtkRenderer()
        self.corner.SetLayer(1)
        self.corner.SetViewport(0.84, 0.0, 0.98, 0.14)
        self.corner.InteractiveOff()
        axes = vtkAxesActor()
        for shaft, tip, colour in ((axes.GetXAxisShaftProperty(), axes.GetXAxisTipProperty(), "tomato"),
                                   (axes.GetYAxisShaftProperty(), axes.GetYAxisTipProperty(), "seagreen"),
                                   (axes.GetZAxisShaftProperty(), axes.GetZAxisTipProperty(), "mediumblue")):  # fmt: skip
            shaft.SetColor(*to_rgb(colour))
            tip.SetColor(*to_rgb(colour))
            shaft.SetLineWidth(2)
        for caption in (axes.GetXAxisCaptionActor2D(), axes.GetYAxisCaptionActor2D(), axes.GetZAxisCaptionActor2D()):
            prop = caption.GetCaptionTextProperty()
            prop.SetColor(*to_rgb(self.ink))
            prop.ShadowOff()
            prop.ItalicOff()
        self.corner.AddActor(axes)
        self.window.AddRenderer(self.corner)
        self._texts: dict[str, object] = {}
        self._bar = None
        self.labels, self.drawn = [], []

    def show(self, picture: Picture, *, title: str = "", banner: str = "") -> None:
        """Replace what is drawn by ``picture`` (the camera is set by ``shoot``)."""
        from vtkmodules.vtkFiltersCore import vtkPolyDataNormals
        from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor
        from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

        r, fs = self.renderer, font_size(self.size[1])
        r.RemoveAllViewProps()  # meshes, labels, texts and the colour bar of the last picture
        self._texts, self._bar = {}, None
        self.notes, bar_title, bar_fs = plan_notes(picture, self.size)
        self.unit = picture.unit
        for item in picture.items:
            # smooth shading: point normals without splitting the edges, Phong interpolation
            normals = vtkPolyDataNormals()
            normals.SetInputData(item.mesh.polydata)
            normals.ComputeCellNormalsOff()
            normals.SplittingOff()
            normals.Update()
            mapper = vtkPolyDataMapper()
            mapper.SetInputData(normals.GetOutput())
            actor = vtkActor()
            actor.SetMapper(mapper)
            prop = actor.GetProperty()
            prop.SetInterpolationToPhong()
            prop.SetOpacity(item.opacity)
            prop.SetSpecular(0.2)
            prop.SetSpecularPower(100.0)
            if item.scalars is not None:
                lim = picture.limits
                lut = _lookup_table(picture.colormap, lim.low, lim.high)
                mapper.SetLookupTable(lut)
                mapper.SetScalarModeToUsePointFieldData()
                mapper.SelectColorArray(item.scalars)
                mapper.SetScalarRange(lim.low, lim.high)
                mapper.SetUseLookupTableScalarRange(True)
                mapper.InterpolateScalarsBeforeMappingOn()
                mapper.ScalarVisibilityOn()
                self._colour_bar(vtkScalarBarActor(), lut, bar_title, bar_fs, round(0.85 * fs))
            else:
                mapper.ScalarVisibilityOff()
                prop.SetColor(*to_rgb(item.colour))
            r.AddActor(actor)
        self.labels = picture.labels
        # every mesh's points, thinned to enough to see what a label would cover
        self.drawn = [np.asarray(it.mesh.points)[:: max(1, it.mesh.n_points // 5000)] for it in picture.items]
        self.title, self.banner = title, banner

    def _colour_bar(self, bar, lut, title: str, title_fs: int, label_fs: int) -> None:
        bar.SetLookupTable(lut)
        bar.SetMaximumNumberOfColors(256)
        bar.SetNumberOfLabels(5)
        bar.SetOrientationToVertical()
        bar.SetPosition(0.84, 0.14)
        bar.SetWidth(0.05)
        bar.SetHeight(0.64)
        bar.SetLabelFormat("%.3g")
        bar.SetTitle(title)
        bar.SetUnconstrainedFontSize(True)
        bar.SetAnnotationTextScaling(False)
        for prop, size in ((bar.GetLabelTextProperty(), label_fs), (bar.GetAnnotationTextProperty(), label_fs), (bar.GetTitleTextProperty(), title_fs)):
            prop.SetColor(*to_rgb(self.ink))
            prop.ShadowOff()
            prop.ItalicOff()
            prop.BoldOff()
            prop.SetFontFamilyToArial()
            prop.SetFontSize(size)
        bar.GetTitleTextProperty().SetJustificationToCentered()
        self.renderer.AddViewProp(bar)

    def _text(self, key: str, text: str, position: tuple[int, int], size: int, colour: str) -> None:
        """The 2-D text ``key`` (made once, then changed), ``size`` in points as pyvista's
        add_text took it (vtk's font size is twice that)."""
        from vtkmodules.vtkRenderingCore import vtkTextActor

        actor = self._texts.get(key)
        if actor is None:
            actor = self._texts[key] = vtkTextActor()
            self.renderer.AddViewProp(actor)
        actor.SetInput(text)
        actor.SetPosition(*position)
        prop = actor.GetTextProperty()
        prop.SetFontSize(int(2 * size))
        prop.SetColor(*to_rgb(colour))
        prop.SetFontFamilyToArial()
        prop.ShadowOff()
        actor.VisibilityOn()

    def _hide_from(self, prefix: str, count: int) -> None:
        for key, actor in self._texts.items():
            if key.startswith(prefix) and int(key[len(prefix):]) >= count:
                actor.VisibilityOff()

    def header(self, view_title: str = "") -> list[tuple[str, int, str]]:
        """The header's lines above the drawing for ``view_title``, with the canvas's ink filled in."""
        return [(text, s, colour or self.ink) for text, s, colour in header_lines(self.size, self.title, view_title, self.banner, self.notes)]

    def shoot(self, camera: Camera, title: str) -> np.ndarray:
        """The image seen by ``camera``, with ``title`` and a scale bar, as (height, width, 3) uint8."""
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

        (W, H) = self.size
        fs = font_size(H)
        cam = self.renderer.GetActiveCamera()
        position, focal, up = camera.position, camera.focal_point, camera.up
        cam.SetPosition(*position)
        cam.SetFocalPoint(*focal)
        cam.SetViewUp(*up)
        cam.SetParallelScale(camera.parallel_scale)
        self.renderer.ResetCameraClippingRange()
        # the axes marker looks along the same direction, from a fixed distance
        corner = self.corner.GetActiveCamera()
        direction = np.asarray(focal, float) - np.asarray(position, float)
        corner.SetFocalPoint(0, 0, 0)
        corner.SetPosition(*(-4.5 * direction / np.linalg.norm(direction)))
        corner.SetViewUp(*up)
        self.corner.ResetCamera()
        y = H - 0.02 * H
        lines = self.header(title)
        for k, (text, size, colour) in enumerate(lines):
            y -= LINE * size
            self._text(f"header-{k}", text, (int(0.02 * W), int(y)), size, colour)
        self._hide_from("header-", len(lines))
        region = (0.01 * W, 0.1 * H, REGION[2] * W + 0.02 * W, y - 0.01 * H)  # below the header, left of the colour bar
        lfs = label_font_size(H)
        corners = place(self.labels, camera, self.size, lfs, obstacles=self.drawn, region=region)
        for k, (label, corner_at) in enumerate(zip(self.labels, corners)):
            self._text(f"label-{k}", label.text, (int(corner_at[0]), int(corner_at[1])), lfs, label.colour)
        self._hide_from("label-", len(self.labels))
        self._scale_bar(2 * camera.parallel_scale / H, fs)
        self.window.Render()
        grab = vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()
        grab.Update()
        image = grab.GetOutput()
        w, h, _ = image.GetDimensions()
        pixels = vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)
        return np.ascontiguousarray(pixels[::-1, :, :3])

    def _scale_bar(self, per_pixel: float, fs: int) -> None:
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
        from vtkmodules.vtkRenderingCore import vtkActor2D, vtkPolyDataMapper2D

        (W, H) = self.size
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
        if self._bar is not None:
            self.renderer.RemoveActor(self._bar)
        self._bar = vtkActor2D()
        self._bar.SetMapper(mapper)
        self._bar.GetProperty().SetColor(*to_rgb(self.ink))
        self._bar.GetProperty().SetLineWidth(max(1, round(H / 300)))
        self.renderer.AddActor(self._bar)
        self._text("scale", f"{length * getattr(self, 'unit', 1.0):g}", (int(x0 + px + 0.01 * W), int(y0 - 0.3 * fs)), fs, self.ink)

    def close(self) -> None:
        """Release the off-screen window (and its OpenGL context)."""
        self.window.Finalize()


def panel(images: list[np.ndarray], background: str) -> np.ndarray:
    """The images side by side: one row for two, two rows of two for three or four."""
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
