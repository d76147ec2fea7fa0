"""Two solutions of one scene side by side: their differences along s and a verdict.

The variational solution carries a discretisation error C (lambda h)^2 with lambda the
rod's own wavenumber, lambda = max(sqrt(|n|/K_min), max|u|, 1/L) (the frame turns at
|u|, and a tension or thrust sets the scale sqrt(|n|/K) of boundary layers and waves); the Hamiltonian one
is exact up to the integrator's tolerance. The verdict "agree" asks that every difference
stay below factor (lambda h)^2 times its natural size (L for positions, 1 for angles,
max(|n|, K0/L^2) for the force); the thresholds are reported with it.
"""

from __future__ import annotations

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Scene

AGREE, DISAGREE, FAILED, NOT_RUN = "agree", "disagree", "cross-check failed", "not run"


def _on_common_s(a: Equilibrium, b: Equilibrium):
    if len(a.s) == len(b.s) and np.allclose(a.s, b.s, rtol=0, atol=1e-12 * max(1.0, a.s[-1])):
        return b.r, b.q, b.m, b.u
    at = a.s
    lerp = lambda v: np.stack([np.interp(at, b.s, v[:, i]) for i in range(v.shape[1])], -1)  # noqa: E731
    q = lerp(quat.make_continuous(b.q))
    return lerp(b.r), q / np.linalg.norm(q, axis=-1, keepdims=True), lerp(b.m), lerp(b.u)


def differences(a: Equilibrium, b: Equilibrium) -> dict[str, np.ndarray]:
    """Pointwise differences along a's s (b interpolated there if it is sampled elsewhere)."""
    r, q, m, u = _on_common_s(a, b)
    return {
        "s": a.s,
        "position": np.linalg.norm(a.r - r, axis=-1),
        "rotation": quat.frame_angle(a.q, q),
        "moment": np.linalg.norm(a.m - m, axis=-1),
        "strain": np.linalg.norm(a.u - u, axis=-1),
    }


def wavenumber(scene: Scene, eq: Equilibrium) -> float:
    """The rod's global wavenumber max(sqrt(|n|/K_min), max|u|, 1/L)."""
    from ..hamiltonian.material import min_bending_stiffness

    L = scene.rod.length
    largest = float(np.max(np.linalg.norm(eq.n_along, axis=-1)))  # n(s) varies under loads along the rod
    return float(max(np.sqrt(largest / min_bending_stiffness(scene.rod)),
                     np.max(np.linalg.norm(eq.u, axis=-1)), 1.0 / L))


def thresholds(scene: Scene, reference: Equilibrium, factor: float) -> dict:
    """The agreement thresholds of the cross-check: factor (lambda h)^2 times each measure's natural
    scale (lambda the wavenumber, h the coarsest element of the reference), and the basis stated in
    words."""
    from ..hamiltonian.material import scales_of

    L = scene.rod.length
    h = float(np.max(np.diff(reference.s)))  # the coarsest element of a graded mesh
    lam = wavenumber(scene, reference)
    eps = factor * (lam * h) ** 2
    sc = scales_of(scene.rod)
    return {
        "position": eps * L,
        "rotation": eps,
        "force": eps * max(float(np.linalg.norm(reference.force)), sc.force),
        "basis": f"{factor:g} (lambda h)^2 with lambda = {lam:.6g}, h = {h:.6g}",
    }


def verdict(values: dict, limits: dict) -> dict:
    """The agreement section: ``agree`` when the position, rotation and force differences are within
    their thresholds, ``disagree`` otherwise; ``exceeded`` names what failed."""
    keys = {"position": "max_position_difference", "rotation": "max_rotation_difference", "force": "force_difference"}
    exceeded = [k for k, name in keys.items() if not values[name] <= limits[k]]
    return {
        "verdict": AGREE if not exceeded else DISAGREE,
        "exceeded": exceeded,
        "thresholds": limits,
    }
