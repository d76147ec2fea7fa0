"""rod.vtp: the centreline as VTK PolyData for ParaView (no OpenGL needed to write it).

Points: r at the nodes, joined by one polyline. Point data: ``s``; the strains ``u`` (3
components) and ``u1, u2, u3``; the body moments ``m`` and ``m1, m2, m3``; the directors
``d1, d2, d3`` (fixed frame); the Euler parameters ``q`` (4, scalar last); ``moment`` (the
moment in the fixed frame). Field data: ``force`` (n, fixed frame), ``energy``, ``method``.
In ParaView: Tube (radius ~L/60) coloured by any array; Glyph with d1 shows the frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..equilibrium import Equilibrium
from .meshes import Mesh

NAME = "rod.vtp"


def polydata(eq: Equilibrium) -> Mesh:
    """The equilibrium as a VTK polyline: point data s, u, m, q, the directors, the fixed-frame
    moment and each component; field data force, energy, method."""
    from .draw import polyline

    mesh = polyline(np.asarray(eq.r, float))
    D = eq.directors
    arrays = {"s": eq.s, "u": eq.u, "m": eq.m, "q": eq.q, "moment": eq.moment_fixed, "n": eq.n_along}
    for i in range(3):
        arrays[f"u{i + 1}"] = eq.u[:, i]
        arrays[f"m{i + 1}"] = eq.m[:, i]
        arrays[f"d{i + 1}"] = D[:, :, i]
    for name, values in arrays.items():
        mesh.add_point_array(name, values)
    mesh.add_field_array("force", np.asarray(eq.force, float))
    mesh.add_field_array("energy", np.array([eq.energy], float))
    mesh.add_field_array("method", np.array([eq.method]))
    return mesh


def write_vtp(eq: Equilibrium, path: str | Path) -> Path:
    """Write rod.vtp (``path`` a file, or a directory to write rod.vtp into); needs no OpenGL.
    Returns the file's path."""
    path = Path(path)
    if path.is_dir():
        path = path / NAME
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(polydata(eq).polydata)
    writer.SetDataModeToBinary()
    if not writer.Write():
        raise OSError(f"could not write {path}")
    return path
