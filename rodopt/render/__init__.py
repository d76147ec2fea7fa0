"""Pictures of rods, drawn off-screen with vtk (no pyvista: ``meshes``); rod.vtp for ParaView.

    from rodopt import render
    render.render(result.equilibrium, "runs/x", scene=scene)     # rod.vtp, rod_<view>.png, rod_panel.png
    render.overlay(variational, hamiltonian, "overlay.png", amplify="auto")
    render.animate([eq1, eq2, eq3], "sweep.gif", scene=scene)   # fixed camera over the sequence
    render.write_vtp(eq, "rod.vtp")

Nothing here imports vtk until a picture is drawn; the core never imports this
package. The OpenGL backend (EGL, OSMesa, X) is probed in a subprocess first (``backend``),
so a machine where none works gets RenderUnavailable with a one-line reason, never a crash.
"""

from __future__ import annotations

from .animation import animate
from .backend import RenderUnavailable, select_backend
from .outputs import RenderReport, render_solution as render
from .overlay import render_overlay as overlay
from .vtp import write_vtp

__all__ = ["RenderReport", "RenderUnavailable", "animate", "overlay", "render", "select_backend", "write_vtp"]
