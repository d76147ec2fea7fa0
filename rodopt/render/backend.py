"""Which OpenGL backend of the vtk wheel renders here, found without risking this process.

A vtk render window that gets no OpenGL context can crash its process (a segfault when
libOSMesa is missing) or hang on a broken driver. So the first picture of a process is
preceded by a probe in a subprocess with a timeout, one candidate backend after the other;
the one that drew a picture is then selected for this process through
``VTK_DEFAULT_OPENGL_WINDOW``, which vtk reads whenever it creates a render window.

``RODOPT_RENDER_BACKEND=egl|osmesa|x`` tries only that backend, ``none`` renders nothing.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Mapping

log = logging.getLogger("rodopt.render")

WINDOWS = {"egl": "vtkEGLRenderWindow", "osmesa": "vtkOSOpenGLRenderWindow", "x": "vtkXOpenGLRenderWindow"}
NAMES = {v: k for k, v in WINDOWS.items()}
LABELS = {"egl": "EGL", "osmesa": "OSMesa", "x": "X11/GLX"}
PACKAGES = "Debian/Ubuntu: libegl1 libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa)"
TIMEOUT = 30.0

# Draws a white square on black with nothing but vtk, and says which window class did it.
PROBE = r"""
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL windows)
from vtkmodules.vtkFiltersSources import vtkPlaneSource
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper, vtkRenderer, vtkRenderWindow, vtkWindowToImageFilter
from vtkmodules.util.numpy_support import vtk_to_numpy

window = vtkRenderWindow()
window.SetOffScreenRendering(1)
window.SetSize(32, 32)
renderer = vtkRenderer()
window.AddRenderer(renderer)
mapper = vtkPolyDataMapper()
plane = vtkPlaneSource()
mapper.SetInputConnection(plane.GetOutputPort())
actor = vtkActor()
actor.SetMapper(mapper)
actor.GetProperty().SetColor(1, 1, 1)
actor.GetProperty().LightingOff()
renderer.AddActor(actor)
renderer.ResetCamera()
window.Render()
grab = vtkWindowToImageFilter()
grab.SetInput(window)
grab.Update()
pixels = vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars())
print("rodopt-probe", window.GetClassName(), int((pixels > 128).any(axis=1).sum()))
"""


class RenderUnavailable(RuntimeError):
    """No backend can render here; the message is one line that says why and what to install."""


@dataclass(frozen=True)
class Backend:
    """The OpenGL backend that drew the probe picture: its short name (egl, osmesa, x), vtk's
    render window class, and the seconds the probe took."""
    name: str  # egl, osmesa, x
    window: str  # the vtk render window class
    probe_seconds: float

    @property
    def label(self) -> str:
        """The backend's name for people (EGL, OSMesa, X)."""
        return LABELS.get(self.name, self.name)


def candidates(environ: Mapping[str, str] = os.environ) -> list[str]:
    """Window classes to try, best first."""
    chosen = environ.get("RODOPT_RENDER_BACKEND", "").strip().lower()
    if chosen == "none":
        return []
    if chosen:
        if chosen not in WINDOWS:
            raise RenderUnavailable(f"RODOPT_RENDER_BACKEND={chosen!r}: expected one of {', '.join(WINDOWS)} or none")
        return [WINDOWS[chosen]]
    if environ.get("VTK_DEFAULT_OPENGL_WINDOW"):
        return [environ["VTK_DEFAULT_OPENGL_WINDOW"]]
    order = ["x", "egl", "osmesa"] if environ.get("DISPLAY") else ["egl", "osmesa"]
    return [WINDOWS[n] for n in order]


def probe(window: str, *, timeout: float = TIMEOUT, code: str = PROBE) -> tuple[str | None, str]:
    """Render once in a subprocess with ``window``: (the class that drew, '') or (None, why not)."""
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW=window)
    try:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {timeout:g} s"
    if done.returncode < 0:
        try:
            name = signal.Signals(-done.returncode).name
        except ValueError:
            name = f"signal {-done.returncode}"
        return None, f"crashed ({name}){_hint(done.stderr)}"
    if done.returncode != 0:
        last = [ln for ln in done.stderr.strip().splitlines() if ln.strip()]
        return None, f"failed ({last[-1].strip() if last else f'exit status {done.returncode}'})"
    words = next((ln.split() for ln in done.stdout.splitlines() if ln.startswith("rodopt-probe")), None)
    if not words or len(words) != 3:
        return None, "printed no result"
    if int(words[2]) == 0:
        return None, "rendered a blank image"
    return words[1], ""


def _hint(stderr: str) -> str:
    found = [hint for needle, hint in (("bad X server connection", "no X server"), ("libOSMesa not found", "libOSMesa not found")) if needle in stderr]
    return f": {', '.join(found)}" if found else ""


_selected: Backend | None = None
_failure: str | None = None


def select_backend(*, timeout: float = TIMEOUT) -> Backend:
    """The backend this process renders with (probed once), or RenderUnavailable."""
    global _selected, _failure
    if _selected is not None:
        return _selected
    if _failure is not None:
        raise RenderUnavailable(_failure)
    tried = []
    t0 = time.perf_counter()
    windows = candidates()
    for window in windows:
        drew, why = probe(window, timeout=timeout)
        if drew is not None:
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = drew
            _selected = Backend(NAMES.get(drew, drew), drew, time.perf_counter() - t0)
            log.debug("rendering with %s (probe %.2f s)", drew, _selected.probe_seconds)
            return _selected
        tried.append(f"{LABELS.get(NAMES.get(window, ''), window)}: {why}")
    if not windows:
        _failure = "rendering disabled by RODOPT_RENDER_BACKEND=none"
    else:
        _failure = f"no OpenGL backend renders off-screen here ({'; '.join(tried)}); install {PACKAGES}"
    raise RenderUnavailable(_failure)
