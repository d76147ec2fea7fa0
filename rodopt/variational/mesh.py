"""The mesh (the material on it comes from rodopt.constitutive)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..scene.schema import Scene



@dataclass(frozen=True)
class Mesh:
    """The nodes s_0 = 0 < ... < s_N = L of a mesh."""
    nodes: np.ndarray  # s_0 = 0 < ... < s_N = L

    @property
    def elements(self) -> int:
        """N, the number of elements."""
        return len(self.nodes) - 1

    @property
    def h(self) -> np.ndarray:
        """The element lengths, (N,)."""
        return np.diff(self.nodes)

    @property
    def midpoints(self) -> np.ndarray:
        """The element midpoints, (N,)."""
        return 0.5 * (self.nodes[1:] + self.nodes[:-1])

    def refined(self) -> "Mesh":
        """Every element halved (a new mesh)."""
        nodes = np.empty(2 * self.elements + 1)
        nodes[::2] = self.nodes
        nodes[1::2] = self.midpoints
        return Mesh(nodes)


def uniform_mesh(length: float, elements: int) -> Mesh:
    """N equal elements over [0, length]."""
    return Mesh(np.linspace(0.0, length, elements + 1))


def graded_mesh(length: float, elements: int, grading: float = 0.0, through: np.ndarray | None = None) -> Mesh:
    """Nodes s = L (x - g sin(2 pi x)/(2 pi)) for uniform x: elements (1 - g) times the uniform
    size at both ends, (1 + g) times in the middle, for end boundary layers. The map is smooth,
    so the error still expands in even powers of the uniform spacing.

    ``through``: points of (0, L) that must be nodes (point loads, the ends of load ranges).
    The x between them are cut into pieces, each uniform in x with a share of the elements in
    proportion to its length (at least one), so that a mesh of N elements stays as close to
    uniform as the points allow (exactly uniform where they fall on the uniform nodes), and
    the mesh of 2N elements halves every element of the mesh of N (``_allocate``)."""
    s_of = lambda x: length * (x - grading * np.sin(2 * np.pi * x) / (2 * np.pi))  # noqa: E731
    cuts = np.r_[0.0, _inverse(s_of, np.asarray([] if through is None else through, float)), 1.0]
    counts = _allocate(np.diff(cuts), elements)
    x = np.concatenate([np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(cuts[:-1], cuts[1:], counts)] + [[1.0]])
    nodes = s_of(x)
    nodes[0], nodes[-1] = 0.0, length
    inner = np.cumsum(counts)[:-1]
    nodes[inner] = np.asarray(through, float) if through is not None and len(inner) else nodes[inner]
    return Mesh(nodes)


def _inverse(s_of, s: np.ndarray) -> np.ndarray:
    """x with s_of(x) = s for the increasing grading map (bisection: a few points, exact to rounding)."""
    if not len(s):
        return np.zeros(0)
    lo, hi = np.zeros(len(s)), np.ones(len(s))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = s_of(mid) < s
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _allocate(lengths: np.ndarray, total: int) -> np.ndarray:
    """Whole numbers >= 1 summing to total, proportional to lengths: exactly where they can be
    (the points fall on the uniform nodes), else twice the counts of total/2 where every piece
    has at least two elements (so that N and 2N elements give nested meshes, every piece's h
    halved: Richardson's (4 A_h/2 - A_h)/3 needs that), else the largest remainders."""
    ideal = total * lengths / lengths.sum()
    whole = np.round(ideal)
    if np.all(np.abs(ideal - whole) < 1e-9) and np.all(whole >= 1):
        return whole.astype(int)
    if total % 2 == 0 and np.all(ideal >= 2):
        return 2 * _allocate(lengths, total // 2)
    n = np.maximum(1, np.floor(ideal).astype(int))
    while n.sum() < total:
        n[np.argmax(ideal - n)] += 1
    while n.sum() > total:
        spare = np.where(n > 1, n - ideal, -np.inf)
        n[np.argmax(spare)] -= 1
    return n


def scene_mesh(scene: Scene) -> Mesh:
    """The scene's mesh: graded as asked, with nodes at its point loads and load-range ends."""
    from ..scene.loads import load_model

    d = scene.discretisation
    return graded_mesh(scene.rod.length, d.elements, d.grading, through=load_model(scene).mesh_points())
