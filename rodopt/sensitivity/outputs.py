"""The answers whose derivatives are reported, read off an equilibrium."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium

if TYPE_CHECKING:
    from ..scene.schema import Scene

# End quantities (result.json's variational section) and the shape along s.
END = ("force", "start_moment", "end_moment", "end_position", "end_quaternion", "energy")
ALONG = ("r", "q")
OUTPUTS = END + ALONG


def outputs_of(eq: Equilibrium) -> dict[str, np.ndarray]:
    """force n, m(0), m(L) (fixed frame), r(L), q(L), the elastic energy, r(s), q(s)."""
    return {
        "force": np.array(eq.force, float),
        "start_moment": np.array(eq.start_moment, float),
        "end_moment": np.array(eq.end_moment, float),
        "end_position": np.array(eq.end_position, float),
        "end_quaternion": np.array(eq.end_quaternion, float),
        "energy": np.array(float(eq.energy)),
        "r": np.array(eq.r, float),
        "q": np.array(eq.q, float),
    }


def output_units(scene: Scene) -> dict[str, float]:
    """The natural size of each output (lengths L, forces K0/L^2, moments and energies K0/L)."""
    from ..hamiltonian.material import scales_of

    sc = scales_of(scene.rod)
    return {"force": sc.force, "start_moment": sc.moment, "end_moment": sc.moment, "end_position": sc.length,
            "end_quaternion": 1.0, "energy": sc.moment, "r": sc.length, "q": 1.0}
