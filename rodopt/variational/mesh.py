"""The mesh (the material on it comes from rodopt.constitutive)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np



@dataclass(frozen=True)
class Mesh:
    nodes: np.ndarray  # s_0 = 0 < ... < s_N = L

    @property
    def elements(self) -> int:
        return len(self.nodes) - 1

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.nodes)

    @property
    def midpoints(self) -> np.ndarray:
        return 0.5 * (self.nodes[1:] + self.nodes[:-1])

    def refined(self) -> "Mesh":
        """Every element halved (a new mesh)."""
        nodes = np.empty(2 * self.elements + 1)
        nodes[::2] = self.nodes
        nodes[1::2] = self.midpoints
        return Mesh(nodes)


def uniform_mesh(length: float, elements: int) -> Mesh:
    return Mesh(np.linspace(0.0, length, elements + 1))


def graded_mesh(length: float, elements: int, grading: float = 0.0) -> Mesh:
    """Nodes s = L (x - g sin(2 pi x)/(2 pi)) for uniform x: elements (1 - g) times the uniform
    size at both ends, (1 + g) times in the middle, for end boundary layers. The map is smooth,
    so the error still expands in even powers of the uniform spacing."""
    x = np.linspace(0.0, 1.0, elements + 1)
    nodes = length * (x - grading * np.sin(2 * np.pi * x) / (2 * np.pi))
    nodes[0], nodes[-1] = 0.0, length
    return Mesh(nodes)


def scene_mesh(scene) -> Mesh:
    d = scene.discretisation
    return graded_mesh(scene.rod.length, d.elements, d.grading)
