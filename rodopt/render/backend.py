"""Which OpenGL backend of the vtk wheel renders here, found without risking this process.

A vtk render window that gets no OpenGL context can crash its process (a segfault when
libOSMesa is missing) or hang on a broken driver. So the first picture of a process is
preceded by a probe in a subprocess with a timeout, one candidate backend after the other;
the one that drew a picture is then selected for this process through
``VTK_DEFAULT_OPENGL_WINDOW``, which vtk reads whenever it creates a render window.

``RODOPT_RENDER_BACKEND=egl|osmesa|x`` tries only that backend, ``none`` renders nothing.

The probe costs a process and an OpenGL context (0.5 s on an idle machine, a fifth of a run's
pictures), and its answer only changes with the machine's libraries, so a backend that drew
is remembered in ``$RODOPT_CACHE/render-backend.json`` under a key of what could change it:
the vtk wheel (its files' size and time), the system's library cache (``/etc/ld.so.cache``,
rewritten when a library is installed or removed), the interpreter, the candidates tried and
the variables the OpenGL loaders read. A failure is never remembered;
``RODOPT_RENDER_PROBE=always`` probes every time.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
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
    remembered: bool = False  # from $RODOPT_CACHE/render-backend.json, not probed in this process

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


VERDICTS = "render-backend.json"
# what the OpenGL loaders and Mesa read from the environment besides the display
LOADER_VARIABLES = ("LD_LIBRARY_PATH", "LIBGL_", "MESA_", "GALLIUM_", "EGL_", "__EGL", "__GLX", "LP_", "XDG_RUNTIME_DIR")


def _stamp(path: str | os.PathLike | None) -> str:
    try:
        st = os.stat(path) if path else None
    except OSError:
        return "-"
    return f"{st.st_size}:{st.st_mtime_ns}" if st else "-"


def verdict_key(windows: list[str], environ: Mapping[str, str] = os.environ) -> str:
    """A short hash of everything that could change which backend draws here (see the module's
    docstring); cheap: a few stat calls, no import of vtk."""
    from importlib.util import find_spec

    spec = find_spec("vtkmodules")
    vtk = spec.origin if spec is not None else None
    gl = next(iter(sorted(Path(vtk).parent.glob("vtkRenderingOpenGL2*.so"))), None) if vtk else None
    parts = [sys.executable, sys.version, os.uname().nodename, os.uname().release, _stamp(vtk), _stamp(gl),
             _stamp("/etc/ld.so.cache"), ",".join(windows), environ.get("DISPLAY", ""),
             *sorted(f"{k}={v}" for k, v in environ.items() if k.startswith(LOADER_VARIABLES))]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


def _verdicts_path() -> Path:
    from ..codegen import cache_dir

    return cache_dir() / VERDICTS


def remembered(key: str) -> tuple[str, float] | None:
    """The window class and probe seconds remembered under ``key``, if any."""
    try:
        entry = json.loads(_verdicts_path().read_text()).get(key)
    except (OSError, ValueError, AttributeError):
        return None
    if not isinstance(entry, dict) or entry.get("window") not in NAMES:
        return None
    return entry["window"], float(entry.get("probe_seconds", 0.0))


def remember(key: str, window: str, seconds: float) -> None:
    """Keep a backend that drew under ``key`` (best effort: an unwritable cache only costs the
    next run its probe). Written to a temporary file and renamed, so that runs in parallel
    never read half a file."""
    from ..io.rundir import atomic_bytes

    path = _verdicts_path()
    try:
        try:
            data = json.loads(path.read_text())
            data = data if isinstance(data, dict) else {}
        except (OSError, ValueError):
            data = {}
        data = {k: v for k, v in data.items() if k != key}
        data = dict(list(data.items())[-15:])  # a few machines or environments, not a growing file
        data[key] = {"window": window, "probe_seconds": round(seconds, 4)}
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_bytes(path, json.dumps(data, indent=1).encode())
    except OSError as e:
        log.debug("could not remember the render backend in %s: %s", path, e)


def forget() -> None:
    """Drop the remembered verdicts (a backend that was remembered failed to draw after all)."""
    global _selected
    _selected = None
    try:
        _verdicts_path().unlink(missing_ok=True)
    except OSError as e:
        log.debug("could not forget the render backends: %s", e)


_selected: Backend | None = None
_failure: str | None = None


def select_backend(*, timeout: float = TIMEOUT) -> Backend:
    """The backend this process renders with (probed once, or remembered from an earlier probe
    on this machine: ``Backend.remembered``), or RenderUnavailable."""
    global _selected, _failure
    if _selected is not None:
        return _selected
    if _failure is not None:
        raise RenderUnavailable(_failure)
    tried = []
    t0 = time.perf_counter()
    windows = candidates()
    key = verdict_key(windows) if windows and os.environ.get("RODOPT_RENDER_PROBE", "").lower() != "always" else None
    known = remembered(key) if key else None
    if known is not None:
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = known[0]
        _selected = Backend(NAMES[known[0]], known[0], time.perf_counter() - t0, remembered=True)
        log.debug("rendering with %s (remembered from a probe of %.2f s)", known[0], known[1])
        return _selected
    for window in windows:
        drew, why = probe(window, timeout=timeout)
        if drew is not None:
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = drew
            _selected = Backend(NAMES.get(drew, drew), drew, time.perf_counter() - t0)
            log.debug("rendering with %s (probe %.2f s)", drew, _selected.probe_seconds)
            if key is not None and drew in NAMES:
                remember(key, drew, _selected.probe_seconds)
            return _selected
        tried.append(f"{LABELS.get(NAMES.get(window, ''), window)}: {why}")
    if not windows:
        _failure = "rendering disabled by RODOPT_RENDER_BACKEND=none"
    else:
        _failure = f"no OpenGL backend renders off-screen here ({'; '.join(tried)}); install {PACKAGES}"
    raise RenderUnavailable(_failure)
