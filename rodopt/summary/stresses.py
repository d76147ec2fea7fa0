"""Stresses from the moments and the force, where the scene gives a section (linear
elasticity, plane sections; see rodopt.sections): the largest normal stress of bending
M c / I, of the axial force N / A and of both, and the largest shear stress of torsion."""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Scene
from .errors import DoesNotApply
from .moments import largest


def along(scene: Scene, eq: Equilibrium) -> dict[str, np.ndarray]:
    """Stresses at every node, (len(s),) each. Where the section jumps at a node the larger
    of its two sides counts."""
    section = scene.rod.section
    if section is None:
        raise DoesNotApply("the scene gives stiffnesses, not a section (rod.section and rod.material)")
    if scene.rod.energy is not None:
        raise DoesNotApply("rod.energy is not the linear elasticity that M c / I assumes: the section's stresses "
                           "under a general W need its material law across the section")
    tension = np.einsum("ki,ki->k", eq.n_along, quat.d3(eq.q / np.linalg.norm(eq.q, axis=1, keepdims=True)))
    eps = 1e-12 * scene.rod.length
    out = None
    for s in (eq.s, np.maximum(eq.s - eps, 0.0)):  # right and left limits
        sec = section.at(s)
        bending = sec.bending_stress(eq.m[:, 0], eq.m[:, 1])
        axial = np.abs(sec.axial_stress(tension))
        side = {"bending": bending, "axial": axial, "normal": bending + axial, "shear": sec.shear_stress(eq.m[:, 2])}
        out = side if out is None else {k: np.maximum(out[k], v) for k, v in side.items()}
    return out


def stresses(scene: Scene, eq: Equilibrium) -> dict:
    """The largest of each stress along the rod and its s."""
    fields = along(scene, eq)
    names = {"bending": "max_bending_stress", "axial": "max_axial_stress", "normal": "max_normal_stress",
             "shear": "max_shear_stress"}
    out = {}
    for key, name in names.items():
        value, s, _ = largest(fields[key], eq.s)
        out[name] = {"value": value, "s": s}
    out["basis"] = ("bending: |m1| c2/I1 and |m2| c1/I2 combined at the worst fibre; axial: |n.d3|/A; normal: "
                    "both; shear: torsion |m3|/Z_t (Saint-Venant); transverse shear from n is left out")
    return out
