"""A rod's constitutive law with its numbers: the material rows k wherever the pipeline needs
them (element averages, points, the intervals of the shooting), in physical or scaled units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..scene.schema import Rod
from .law import Law


@dataclass(frozen=True)
class Constitutive:
    """The law of a rod and where its numbers come from. ``length`` and ``stiffness`` are the
    units of a scaled copy (1 and 1 for physical units): then lengths are in L, stiffnesses
    in K0, strains in 1/L, moments in K0/L and W in K0/L^2."""

    law: Law
    rod: Rod
    length: float = 1.0
    stiffness: float = 1.0

    @cached_property
    def K0(self) -> float:
        """The stiffness scale of the problem (physical): the scene's, rodopt.scene.scales."""
        from ..scene.scales import scales_of

        return scales_of(self.rod).stiffness

    def scaled(self, length: float | None = None, stiffness: float | None = None) -> "Constitutive":
        """The same rod in units of ``length`` (default L) and ``stiffness`` (default K0)."""
        length = self.rod.length if length is None else float(length)
        stiffness = self.K0 if stiffness is None else float(stiffness)
        return replace(self, law=self.law.scaled(), length=length, stiffness=stiffness)

    @property
    def parameters(self) -> dict:
        """The named parameters of rod.energy with their values (empty for the quadratic law)."""
        return dict(self.rod.energy.parameters) if self.rod.energy is not None else {}

    def _rows(self, diagonal, coupling, s) -> np.ndarray:
        return self.law.rows(diagonal, coupling, np.asarray(s, float), self.parameters, (self.length, self.stiffness))

    # -- where the numbers are needed ---------------------------------------------------------
    def element(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per element [s_k, s_k+1]: material rows (N, P) and unstressed strains (N, 3).

        The stiffness (diagonal and coupling) is the exact element average of its table, u^ its
        K-weighted average (by the diagonal), so that for the quadratic sum_k h W equals the
        exact integral of W up to a constant when u is constant on the element: a jump inside an
        element costs no more than O(h) locally. s is the midpoint (second order for a smooth W(s))."""
        nodes = np.asarray(nodes, float)
        K, uh = self.rod.stiffness, self.rod.intrinsic_strains
        n = len(nodes) - 1
        if K.constant is not None:
            diagonal = np.repeat(np.asarray(K.constant, float)[None, :], n, 0)  # np.tile's rows, one call
        else:
            diagonal = K.element_average(nodes)
        if uh.constant is not None:
            uhat = np.repeat(np.asarray(uh.constant, float)[None, :], n, 0)
        elif K.constant is not None:
            uhat = uh.element_average(nodes)
        else:
            uhat = uh.element_average(nodes, weight=K) / diagonal
        coupling = K.off_diagonal.element_average(nodes) if K.coupled else np.zeros((n, 3))  # (zero: no table to average)
        return self._rows(diagonal, coupling, 0.5 * (nodes[1:] + nodes[:-1])), uhat * self.length

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Material rows and unstressed strains at points s (right limits at a jump)."""
        s = np.asarray(s, float)
        K = self.rod.stiffness
        coupling = K.off_diagonal.sample(s) if K.coupled else np.zeros((len(s), 3))
        return self._rows(K.sample(s), coupling, s), self.rod.intrinsic_strains.sample(s) * self.length

    def interval(self, a: float, b: float) -> np.ndarray:
        """(k_a, k_b, u^_a, u^_b) on [a, b] inside one linear piece of every table: the values at
        a from the right and at b from the left, between which the material is linear."""
        K = self.rod.stiffness
        da, db = K.limits(a, b)
        ca_, cb = K.off_diagonal.limits(a, b) if K.coupled else (np.zeros(3), np.zeros(3))
        ka, kb = self._rows(np.array([da, db]), np.array([ca_, cb]), [a, b])
        ua, ub = self.rod.intrinsic_strains.limits(a, b)
        return np.r_[ka, kb, ua * self.length, ub * self.length]

    def describe(self) -> dict:
        """What result.json and the reports say about the energy used."""
        out = {"kind": self.law.kind, "law": self.law.describe()}
        if self.rod.energy is not None:
            out.update(expression=self.rod.energy.expression, parameters=dict(self.rod.energy.parameters))
        if self.rod.stiffness.coupled or self.rod.stiffness.matrix:
            out["stiffness_matrix"] = [M.tolist() for M in self.rod.stiffness.matrices()]
        return out
