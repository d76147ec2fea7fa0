"""The residuals of fit data against an equilibrium, and the smoothness rows of freed tables.

Points at a measured s are compared with r(s), the centre line interpolated linearly between
the nodes (second order, like the discretisation; past an end, the end element continued).
A point without s is compared with the closest point of the centre line: at a point of the
Gauss-Newton iteration the closest points (their elements and the fraction along them) and
the normal projector P = I - t t^T of their elements are frozen, and the residual P (r* - X)
has the derivative P dr*/dp (the change of the closest point along the rod is second order:
the envelope theorem; a point whose closest is the rod's end keeps the end, P = I). The objective is the true squared
distance, recomputed at every trial point.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat
from ..sensitivity.scalars import read
from .data import FitData

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium
    from ..scene.schema import Scene

_TABLE_VALUE = re.compile(r"^(.*)\.values\[(\d+)\]\[(\d+)\]$")


def along(s_nodes: np.ndarray, r_nodes: np.ndarray, s: np.ndarray) -> np.ndarray:
    """r at arc lengths s, linear between nodes, the end elements continued past the ends."""
    k = np.clip(np.searchsorted(s_nodes, s, side="right") - 1, 0, len(s_nodes) - 2)
    t = (s - s_nodes[k]) / (s_nodes[k + 1] - s_nodes[k])
    return (1 - t)[:, None] * r_nodes[k] + t[:, None] * r_nodes[k + 1]


@dataclass(frozen=True)
class Closest:
    """Closest arc lengths of the points without s, and the projectors that go with them."""

    s: np.ndarray  # (m,)
    projectors: np.ndarray  # (m, 3, 3)
    distance: np.ndarray  # (m,)
    element: np.ndarray  # (m,) the element of each closest point ...
    fraction: np.ndarray  # (m,) ... and where along it (0 to 1)

    def points(self, r_nodes: np.ndarray) -> np.ndarray:
        """The closest points carried by their elements to another shape r_nodes: a point at
        the rod's end stays at its end when a change moves the nodes' s (rod.length), where
        r at the frozen s would continue the end element past it."""
        k, t = self.element, self.fraction[:, None]
        return (1 - t) * r_nodes[k] + t * r_nodes[k + 1]


def closest(s_nodes: np.ndarray, r_nodes: np.ndarray, X: np.ndarray) -> Closest:
    """For each point of X the nearest point of the polyline r_nodes (all elements at once)."""
    a, b = r_nodes[:-1], r_nodes[1:]
    e = b - a
    ee = np.maximum(np.sum(e * e, 1), 1e-300)
    t = np.clip(np.einsum("mkj,kj->mk", X[:, None, :] - a[None], e) / ee, 0.0, 1.0)
    foot = a[None] + t[..., None] * e[None]
    d = np.linalg.norm(X[:, None, :] - foot, axis=2)
    k = np.argmin(d, axis=1)
    rows = np.arange(len(X))
    tk = t[rows, k]
    unit = e[k] / np.sqrt(ee[k])[:, None]
    P = np.broadcast_to(np.eye(3), (len(X), 3, 3)).copy()
    inside = (tk > 0) & (tk < 1)  # at a node (or past an end) the whole offset counts
    P[inside] -= np.einsum("mi,mj->mij", unit[inside], unit[inside])
    s = s_nodes[k] + tk * (s_nodes[k + 1] - s_nodes[k])
    return Closest(s=s, projectors=P, distance=d[rows, k], element=k, fraction=tk)


def frame_residual(q_model: np.ndarray, q_measured: np.ndarray) -> np.ndarray:
    """Rotation vector of the rotation from the measured frame to the model's (radians; the
    sign of either quaternion does not matter)."""
    p = quat.multiply(quat.conjugate(q_measured), q_model)
    if p[3] < 0:
        p = -p
    return quat.to_rotation_vector(p)


@dataclass(frozen=True)
class TableComponent:
    """One component of a material table with some of its breakpoint values free."""

    path: str  # e.g. rod.intrinsic_strains
    component: int
    s: np.ndarray
    values: np.ndarray  # the scene's values (the fixed ones stay)
    free: tuple  # per breakpoint: the index into the free numbers, or None


def tables_of(scene: Scene, paths: list[str]) -> list[TableComponent]:
    """The table components that the free paths reach at their breakpoints."""
    groups: dict = {}
    for i, p in enumerate(paths):
        m = _TABLE_VALUE.match(p)
        if not m:
            continue
        groups.setdefault((m.group(1), int(m.group(3))), {})[int(m.group(2))] = i
    out = []
    for (table, j), free in groups.items():
        node = read(scene, table)
        s = np.asarray(node["s"], float)
        values = np.asarray([row[j] for row in node["values"]], float)
        out.append(TableComponent(table, j, s, values, tuple(free.get(i) for i in range(len(s)))))
    return out


class Residuals:
    """Weighted residual rows of the data (and the smoothness rows of freed tables)."""

    def __init__(self, data: FitData, tables: list[TableComponent] = (), smooth: float = 0.0):
        self.data = data
        self.tables = list(tables)
        self.smooth = float(smooth)
        self._sw = np.sqrt(data.point_weights)
        self._ew = {k: np.sqrt(data.weights.get(k, 1.0)) for k in data.end}

    # -- data ---------------------------------------------------------------------------
    def freeze(self, eq: Equilibrium) -> Closest | None:
        """The closest points of the equilibrium to the data points measured without s (None when
        all have s): the residuals then measure the distance normal to the rod there."""
        X = self.data.points[~self.data.with_s]
        return closest(eq.s, eq.r, X) if len(X) else None

    def data_rows(self, eq: Equilibrium, frozen: Closest | None) -> np.ndarray:
        """The weighted residuals of the data: points at their s, points without s normal to the rod
        at their frozen closest points, and the end quantities."""
        d = self.data
        parts = []
        has = d.with_s
        if np.any(has):
            parts.append((self._sw[has, None] * (along(eq.s, eq.r, d.s[has]) - d.points[has])).ravel())
        if frozen is not None:
            X = d.points[~has]
            e = np.einsum("mij,mj->mi", frozen.projectors, frozen.points(eq.r) - X)
            parts.append((self._sw[~has, None] * e).ravel())
        values = {"position": eq.end_position, "force": eq.force, "start_moment": eq.start_moment,
                  "end_moment": eq.end_moment}
        for k, measured in d.end.items():
            e = frame_residual(eq.end_quaternion, measured) if k == "frame" else np.asarray(values[k]) - measured
            parts.append(self._ew[k] * e)
        return np.concatenate(parts) if parts else np.zeros(0)

    def model_points(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
        """Every point's model point (r at its s, or its closest point) and that s."""
        d = self.data
        s = np.array(d.s, float)
        has = d.with_s
        if np.any(~has):
            s[~has] = closest(eq.s, eq.r, d.points[~has]).s
        return (along(eq.s, eq.r, s) if len(s) else np.zeros((0, 3))), s

    def point_distances(self, eq: Equilibrium) -> np.ndarray:
        """The distance of every point from its model point (its closest point where s is not given)."""
        model, _ = self.model_points(eq)
        return np.linalg.norm(model - self.data.points, axis=1) if len(model) else np.zeros(0)

    # -- smoothness of freed tables -----------------------------------------------------
    def smooth_rows(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """sqrt(smooth) (v_i+1 - v_i)/sqrt(s_i+1 - s_i) over every table component with a free
        value (a discrete sqrt of int (dv/ds)^2 ds; no row across a jump), and their Jacobian."""
        rows, jac = [], []
        if self.smooth <= 0:
            return np.zeros(0), np.zeros((0, len(theta)))
        c = np.sqrt(self.smooth)
        for t in self.tables:
            v = np.array([t.values[i] if f is None else theta[f] for i, f in enumerate(t.free)])
            for i in range(len(t.s) - 1):
                ds = t.s[i + 1] - t.s[i]
                if ds <= 0 or (t.free[i] is None and t.free[i + 1] is None):
                    continue
                w = c / np.sqrt(ds)
                rows.append(w * (v[i + 1] - v[i]))
                row = np.zeros(len(theta))
                if t.free[i + 1] is not None:
                    row[t.free[i + 1]] += w
                if t.free[i] is not None:
                    row[t.free[i]] -= w
                jac.append(row)
        return np.array(rows), (np.array(jac) if jac else np.zeros((0, len(theta))))
