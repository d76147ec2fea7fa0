"""The scales of a scene: the units every solver works in, and the magnitudes it can solve.

A rod of length L and stiffness K0 = min K_i has natural units: lengths L, energies and
moments K0/L, forces K0/L^2 (7.130: W = K u^2 / 2 with u ~ 1/L). K0 is the softest stiffness
(over i and along s), because the softest mode is where a load shows: scaled by the largest
one (K0 = max K), a 2 uN tip load on a steel strip bending about its weak axis (K2/K1 = 1600,
16000 at a tapered tip) had a scaled gradient of 2e-11 per node, below Ipopt's tol, and the
solve "converged" in 0 iterations with the tip undeflected. Every tolerance relative to
K0/L is then a tolerance on the rotation of the softest mode. Written in them, the same
physical scene in any consistent units is the same problem to rounding: the variational NLP
(rodopt.variational) and the Hamiltonian shooting (rodopt.hamiltonian) take their numbers
in these units, so they take the same iterations, reach the same status and give the same
dimensionless answer whatever the scene's units, and every tolerance is relative to them.

Magnitudes: the scales themselves (and hence every product of two quantities the checks
form, |n|^2, r x n, m^2/K) must stay inside double precision. A scene whose length,
stiffness, moment or force scale lies outside [MIN_SCALE, MAX_SCALE], or whose dimensionless
numbers (loads F L^2/K0, strains u^ L, stiffness ratios K_i/K0) lie beyond DIMENSIONLESS, is
refused before any solve with one line naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SceneError
from .schema import Rod, Scene

# Any two scales multiplied stay finite and normal: 1e-100 ... 1e100 squared is 1e-200 ... 1e200.
MIN_SCALE, MAX_SCALE = 1e-100, 1e100
# Dimensionless numbers beyond this are no rod problem double precision can resolve: a load
# F L^2/K0 = 1e12 has boundary layers 1e-6 L thick, strains u^ L = 1e12 need 1e12 elements.
DIMENSIONLESS = 1e12


@dataclass(frozen=True)
class Scales:
    """Units of the scaled problem: lengths by L, stiffness by K0 (the smallest K_i)."""

    length: float
    stiffness: float

    @property
    def moment(self) -> float:
        """K0/L: moments, and energies (the elastic energy sum h W is K0/L times a number)."""
        return self.stiffness / self.length

    energy = moment

    @property
    def force(self) -> float:
        """K0/L^2 (divided in two steps, so that it does not overflow before it underflows)."""
        return self.stiffness / self.length / self.length

    def state(self) -> np.ndarray:
        """Unit of each of the 14 Hamiltonian phase variables (r, q, n, nu) (7.157)."""
        return np.r_[np.full(3, self.length), np.ones(4), np.full(3, self.force), np.full(4, self.moment)]

    def to_dict(self) -> dict:
        """result.json's scales: the length, stiffness, moment and force units of the scaled problem."""
        return {"length": self.length, "stiffness": self.stiffness, "moment": self.moment, "force": self.force}


def stiffness_values(rod: Rod) -> np.ndarray:
    """Every stiffness the scene gives, (rows, 3)."""
    K = rod.stiffness
    return np.asarray([K.constant] if K.constant is not None else K.values, float)


def scales_of(rod: Rod) -> Scales:
    """The scene's units: L and K0 = min K_i over the rod."""
    return Scales(length=float(rod.length), stiffness=float(np.min(stiffness_values(rod))))


def min_bending_stiffness(rod: Rod) -> float:
    """The smallest bending stiffness (K1 or K2) anywhere along the rod."""
    return float(stiffness_values(rod)[:, :2].min())


def _in_range(value: float) -> bool:
    return math.isfinite(value) and MIN_SCALE <= abs(value) <= MAX_SCALE


def check_magnitudes(scene: Scene) -> None:
    """Refuse, before any solve, a scene whose scales or dimensionless numbers double precision
    cannot carry (SceneError naming the key): see the module docstring."""
    rod = scene.rod
    sc = scales_of(rod)
    advice = "write the scene in other units (rodopt solves any consistent units in scaled form)"
    if not _in_range(sc.length):
        raise SceneError("rod.length", f"{sc.length:g} is outside the lengths rodopt can scale "
                         f"({MIN_SCALE:g} to {MAX_SCALE:g}); {advice}")
    for name, value in (("stiffness", sc.stiffness), ("moment scale K/L", sc.moment),
                        ("force scale K/L^2", sc.force)):
        if not _in_range(value):
            raise SceneError("rod.stiffness", f"the {name} {value:g} is outside {MIN_SCALE:g} to {MAX_SCALE:g} "
                             f"(K0 = min K = {sc.stiffness:g}, L = {sc.length:g}); {advice}")
    K = stiffness_values(rod)
    ratio = sc.stiffness / float(K.max())
    if not ratio >= 1.0 / DIMENSIONLESS:
        raise SceneError("rod.stiffness", f"min K / max K = {ratio:.3g}: stiffness ratios below "
                         f"{1.0 / DIMENSIONLESS:g} are beyond double precision")
    u = rod.intrinsic_strains
    uvals = np.asarray([u.constant] if u.constant is not None else u.values, float)
    if np.max(np.abs(uvals)) * sc.length > DIMENSIONLESS:
        raise SceneError("rod.intrinsic_strains", f"u^ L = {np.max(np.abs(uvals)) * sc.length:.3g} is beyond "
                         f"{DIMENSIONLESS:g} (that many radians of turning along the rod)")
    for name in ("start", "end"):
        end = getattr(scene.ends, name)
        if end.force is None:
            continue
        # F L^2/K0 formed as (F/K0) L L, so that it does not overflow on the way
        load = max(abs(f) / sc.stiffness * sc.length * sc.length for f in end.force)
        if not load <= DIMENSIONLESS:
            raise SceneError(f"ends.{name}.force", f"the load F L^2/K = {load:.3g} is beyond {DIMENSIONLESS:g} "
                             "(boundary layers thinner than double precision resolves)")

