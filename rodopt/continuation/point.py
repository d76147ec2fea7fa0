"""A converged point of a branch and its one row of branch.csv."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.self_intersection import self_intersection
from ..variational.solve import VariationalResult
from .arclength import Tangent

AXES = "xyz"
VECTORS = ("force", "start_moment", "end_moment", "end_position")


@dataclass
class Point:
    """A converged, labelled point of a branch: its index and branch, the parameter value and the
    arclength to it, the variational result (with .stability), the iterations and solver that
    found it, the step that reached it, and its tangent (arclength steps)."""
    index: int
    branch: int
    value: float
    arclength: float
    result: VariationalResult  # converged, with .stability
    iterations: int  # of the solve that found it (Ipopt in natural steps, Newton in arclength ones)
    solver: str
    step: float  # the step that reached it (parameter units)
    tangent: Tangent | None = None

    @property
    def x(self) -> np.ndarray:
        """The NLP primal solution at the point."""
        return self.result.x

    @property
    def lam(self) -> np.ndarray:
        """The multipliers of the constraints at the point."""
        return self.result.lam_g

    @property
    def negative(self) -> int:
        """The number of negative eigenvalues of the second variation (the Morse index)."""
        return self.result.stability.negative_eigenvalues

    def row(self, radius: float | None = None) -> dict:
        """The point's row of branch.csv (``radius``: the rod's, for the self-intersection test)."""
        e = self.result.equilibrium
        st = self.result.stability
        out = {
            "index": self.index,
            "branch": self.branch,
            "parameter": self.value,
            "arclength": self.arclength,
            "energy": e.energy,
            "total_energy": e.extras.get("total_energy", np.nan),
            "stable": int(st.stable),
            "negative_eigenvalues": st.negative_eigenvalues,
            "lowest_eigenvalue": st.smallest_eigenvalues[0] if st.smallest_eigenvalues else np.nan,
            "zero_modes": len(st.zero_modes),
        }
        vectors = {"force": e.force, "start_moment": e.start_moment, "end_moment": e.end_moment, "end_position": e.end_position}
        for name in VECTORS:
            for j in range(3):
                out[f"{name}_{AXES[j]}"] = float(vectors[name][j])
        out.update(iterations=self.iterations, solver=self.solver, step=self.step)
        near = self_intersection(e.s, e.r, radius)
        out.update(min_distance=_number(near.min_distance), min_distance_s1=_number(near.s1),
                   min_distance_s2=_number(near.s2), self_intersects=int(near.intersects))
        return out


def _number(x: float | None) -> float:
    return np.nan if x is None else float(x)


# how close the rod comes to itself (rodopt.geometry.self_intersection): NaN where it never
# turns back towards itself; self_intersects 1 where it passes through itself
CONTACT = ["min_distance", "min_distance_s1", "min_distance_s2", "self_intersects"]


def columns() -> list[str]:
    """The columns of branch.csv, in order."""
    head = ["index", "branch", "parameter", "arclength", "energy", "total_energy", "stable", "negative_eigenvalues",
            "lowest_eigenvalue", "zero_modes"]
    vec = [f"{name}_{a}" for name in VECTORS for a in AXES]
    return head + vec + ["iterations", "solver", "step"] + CONTACT
