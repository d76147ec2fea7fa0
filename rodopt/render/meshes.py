"""Surface meshes as vtkPolyData built with vtk alone: polylines, quads, boxes, balls, cylinders, cones.

pyvista is not imported for them: its import costs a third of a second on top of vtk's own
(issue 17, the pictures' share of ``rodopt run``); what the pictures need of it is these few
sources and filters. Each is wrapped in a ``Mesh`` that gives its points as a numpy array.
"""

from __future__ import annotations

import numpy as np


class Mesh:
    """A vtkPolyData, with its points as an (n, 3) array and named point arrays."""

    def __init__(self, polydata: object):
        self.polydata = polydata

    @property
    def points(self) -> np.ndarray:
        """The points, (n, 3), a view of vtk's array."""
        from vtkmodules.util.numpy_support import vtk_to_numpy

        return vtk_to_numpy(self.polydata.GetPoints().GetData())

    @property
    def n_points(self) -> int:
        """How many points."""
        return int(self.polydata.GetNumberOfPoints())

    def add_point_array(self, name: str, values: np.ndarray) -> None:
        """A point-data array ``name`` of one value (or one row) per point."""
        self.polydata.GetPointData().AddArray(_array(name, values))

    def add_field_array(self, name: str, values: np.ndarray) -> None:
        """A field-data array: numbers, or strings (a vtkStringArray)."""
        values = np.asarray(values)
        if values.dtype.kind in "US":
            from vtkmodules.vtkCommonCore import vtkStringArray

            arr = vtkStringArray()
            arr.SetName(name)
            for v in values.ravel():
                arr.InsertNextValue(str(v))
        else:
            arr = _array(name, values)
        self.polydata.GetFieldData().AddArray(arr)


def _array(name: str, values: np.ndarray):
    from vtkmodules.util.numpy_support import numpy_to_vtk

    arr = numpy_to_vtk(np.ascontiguousarray(values, dtype=float), deep=True)
    arr.SetName(name)
    return arr


def _points(points: np.ndarray):
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints

    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=float), deep=True))
    return pts


def _cells(offsets: np.ndarray, connectivity: np.ndarray):
    from vtkmodules.util.numpy_support import numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonDataModel import vtkCellArray

    cells = vtkCellArray()
    cells.SetData(numpy_to_vtkIdTypeArray(np.asarray(offsets, np.int64), deep=True),
                  numpy_to_vtkIdTypeArray(np.asarray(connectivity, np.int64), deep=True))  # fmt: skip
    return cells


def polyline(points: np.ndarray) -> Mesh:
    """The points joined in order by one polyline."""
    from vtkmodules.vtkCommonDataModel import vtkPolyData

    n = len(points)
    poly = vtkPolyData()
    poly.SetPoints(_points(points))
    poly.SetLines(_cells([0, n], np.arange(n)))
    return Mesh(poly)


def quads(points: np.ndarray, corners: np.ndarray) -> Mesh:
    """Quadrilaterals on ``points``, their corners (m, 4) indices."""
    from vtkmodules.vtkCommonDataModel import vtkPolyData

    corners = np.asarray(corners).reshape(-1, 4)
    poly = vtkPolyData()
    poly.SetPoints(_points(points))
    poly.SetPolys(_cells(4 * np.arange(len(corners) + 1), corners.ravel()))
    return Mesh(poly)


def tube(line: Mesh, radius: float, sides: int) -> Mesh:
    """The polyline as a capped tube of ``radius`` (its point arrays carried to the surface)."""
    from vtkmodules.vtkFiltersCore import vtkTubeFilter

    f = vtkTubeFilter()
    f.SetInputData(line.polydata)
    f.SetRadius(radius)
    f.SetNumberOfSides(sides)
    f.CappingOn()
    f.Update()
    return Mesh(f.GetOutput())


def _run(source) -> Mesh:
    source.Update()
    return Mesh(source.GetOutput())


def _placed(mesh: Mesh, matrix: np.ndarray) -> Mesh:
    """The mesh moved by a 4x4 matrix."""
    from vtkmodules.vtkCommonTransforms import vtkTransform
    from vtkmodules.vtkFiltersGeneral import vtkTransformFilter

    t = vtkTransform()
    t.SetMatrix(np.asarray(matrix, float).ravel().tolist())
    f = vtkTransformFilter()
    f.SetTransform(t)
    f.SetInputData(mesh.polydata)
    return _run(f)


def box(lengths: np.ndarray, centre: np.ndarray, frame: np.ndarray) -> Mesh:
    """A box of edge ``lengths`` along the columns of ``frame``, centred at ``centre`` (8 corners, quad faces)."""
    from vtkmodules.vtkFiltersSources import vtkTessellatedBoxSource

    src = vtkTessellatedBoxSource()
    a, b, c = (float(x) / 2 for x in lengths)
    src.SetBounds(-a, a, -b, b, -c, c)
    src.SetLevel(0)
    src.QuadsOn()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = frame, centre
    return _placed(_run(src), T)


def sphere(centre: np.ndarray, radius: float, theta: int, phi: int) -> Mesh:
    """A ball of ``radius`` with ``theta`` x ``phi`` facets."""
    from vtkmodules.vtkFiltersSources import vtkSphereSource

    src = vtkSphereSource()
    src.SetCenter(*map(float, centre))
    src.SetRadius(radius)
    src.SetThetaResolution(theta)
    src.SetPhiResolution(phi)
    return _run(src)


def _onto(axis: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """A rotation taking the unit vector ``axis`` to the unit vector ``direction``."""
    v, c = np.cross(axis, direction), float(axis @ direction)
    if c < -1 + 1e-12:  # opposite: half a turn about any perpendicular
        p = np.eye(3)[np.argmin(np.abs(axis))]
        p = p - (p @ axis) * axis
        p /= np.linalg.norm(p)
        return 2 * np.outer(p, p) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def cylinder(centre: np.ndarray, direction: np.ndarray, radius: float, height: float, resolution: int) -> Mesh:
    """A capped cylinder along ``direction`` centred at ``centre``."""
    from vtkmodules.vtkFiltersSources import vtkCylinderSource

    src = vtkCylinderSource()  # along y, centred at the origin
    src.SetRadius(radius)
    src.SetHeight(height)
    src.SetResolution(resolution)
    src.CappingOn()
    d = np.asarray(direction, float)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _onto(np.array([0.0, 1.0, 0.0]), d / np.linalg.norm(d)), centre
    return _placed(_run(src), T)


def cone(centre: np.ndarray, direction: np.ndarray, height: float, radius: float, resolution: int) -> Mesh:
    """A capped cone pointing along ``direction``, centred at ``centre`` (half its height from the tip)."""
    from vtkmodules.vtkFiltersSources import vtkConeSource

    src = vtkConeSource()
    src.SetCenter(*map(float, centre))
    src.SetDirection(*map(float, direction))
    src.SetHeight(height)
    src.SetRadius(radius)
    src.SetResolution(resolution)
    src.CappingOn()
    return _run(src)


def merge(meshes: list[Mesh]) -> Mesh:
    """The meshes as one, coincident points merged (a cylinder's rims and its caps' share
    points: shaded smooth across, and an arrow stays a small outline for placing labels,
    rodopt.render.labels.SOLID)."""
    from vtkmodules.vtkFiltersCore import vtkAppendPolyData, vtkCleanPolyData

    f = vtkAppendPolyData()
    for m in meshes:
        f.AddInputData(m.polydata)
    clean = vtkCleanPolyData()
    clean.SetInputConnection(f.GetOutputPort())
    clean.PointMergingOn()
    clean.SetTolerance(0.0)
    return _run(clean)
