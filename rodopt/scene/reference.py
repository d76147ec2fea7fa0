"""A scene's ``reference:`` section: the closed form it names, checked against the scene.

``reference_solution(scene)`` works the closed form out (rodopt.references) in the scene's
frame and units, and raises SceneError where the scene is not the one it solves (the
validation calls it through ``check_reference``). The errors of a solution against it are
``rodopt.study.reference_errors``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import quaternion as quat
from ..references import bisshopp_drucker, elastica_clamped_clamped, elastica_pinned_pinned, helix_frames
from .errors import SceneError
from .schema import Scene
from .supports import supports_of

MEASURES = ("force", "moment", "position", "frame", "energy")


@dataclass(frozen=True)
class ReferenceSolution:
    """Exact values of the measures a reference fixes; None where the scene prescribes one.

    ``frame`` is a quaternion (the whole end frame) or, with ``frame_kind = "tangent"``, the
    unit tangent d3 at the end (where a gauge leaves the spin about d3 to the solver)."""

    kind: str
    description: str
    primary: str  # the measure studies rank by
    force: np.ndarray | None = None
    moment: np.ndarray | None = None  # fixed-frame m(0)
    position: np.ndarray | None = None  # r(L)
    frame: np.ndarray | None = None
    frame_kind: str = "frame"
    energy: float | None = None
    # The solution's own frame about the chord (see chord_symmetry): force, moment, position
    # and tangent are compared in the basis of bending_basis, not in the fixed frame.
    plane_from_solution: bool = False
    chord: np.ndarray | None = None
    axis_point: np.ndarray | None = None  # a point of the axis (default: the solution's r(0))
    params: dict = field(default_factory=dict)

    @property
    def measures(self) -> tuple[str, ...]:
        """The measures the closed form gives (force, moment, position, frame, energy)."""
        return tuple(k for k in MEASURES if getattr(self, k) is not None)


def _uniform_straight(scene, path: str) -> None:
    rod = scene.rod
    if not rod.uniform:
        raise SceneError(path, "this closed form needs a uniform rod (constant rod.stiffness and rod.intrinsic_strains)")
    if np.any(np.asarray(rod.intrinsic_strains.sample(np.zeros(1)))[0] != 0):
        raise SceneError(path, "this closed form needs a rod that is straight when unstressed (rod.intrinsic_strains = 0)")


def _quadratic(scene, path: str) -> None:
    """The elastica closed forms are those of the quadratic energy (7.152) with a diagonal
    stiffness (the natural helix holds for every W: it is unstressed)."""
    if scene.rod.energy is not None or scene.rod.stiffness.coupled:
        raise SceneError(path, "this closed form is for the quadratic energy (7.152) with a diagonal stiffness; "
                               "remove rod.energy (and give rod.stiffness as [K1, K2, K3])")


def _held_all(end) -> bool:
    return all(end.held)


def _free(end) -> bool:
    return not any(end.held) and not end.clamped


def _close(a: float, b: float, rel: float = 1e-9) -> bool:
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def _clamped_free(scene, kind: str):
    """The ends of a cantilever (clamped and held start, free end), or the SceneError."""
    s, e = scene.ends.start, scene.ends.end
    if not (s.clamped and _held_all(s)):
        raise SceneError("reference", f"{kind} needs a clamped start with its position held (ends.start.position, ends.start.rotation)")
    if not _free(e):
        raise SceneError("reference", f"{kind} needs a free end: no ends.end.position and no ends.end.rotation")
    return s, e


def _bisshopp_drucker(scene, spec) -> ReferenceSolution:
    path = "reference"
    s, e = _clamped_free(scene, "bisshopp-drucker")
    if np.any(s.dead_force != 0):
        raise SceneError(path, "bisshopp-drucker has no load at the start: remove ends.start.force")
    _uniform_straight(scene, path)
    _quadratic(scene, path)
    F = e.dead_force
    P = float(np.linalg.norm(F))
    if P == 0:
        raise SceneError(path, "bisshopp-drucker needs a tip force: set ends.end.force")
    D = quat.directors(np.asarray(s.rotation.quaternion))
    ez, ex = D[:, 2], F / P
    if abs(np.dot(ez, ex)) > 1e-9:
        raise SceneError(path, f"bisshopp-drucker needs the tip force perpendicular to the clamp's d3 = {np.round(ez, 12).tolist()}; "
                               f"ends.end.force has a component {np.dot(ez, F):.6g} along it")
    ey = np.cross(ez, ex)
    K = np.asarray(scene.rod.stiffness.constant)
    along = np.abs(D.T @ ey)  # the bending axis in the clamp's directors
    if K[0] == K[1]:
        Kb = K[0]
    elif np.max(along[:2]) > 1 - 1e-12:
        Kb = K[int(np.argmax(along[:2]))]
    else:
        raise SceneError(path, "bisshopp-drucker with K1 != K2 needs the tip force along d1 or d2 of the clamp (planar bending)")
    L = scene.rod.length
    alpha = P * L**2 / Kb
    if spec.alpha is not None and not _close(spec.alpha, alpha):
        raise SceneError("reference.alpha", f"the scene's load gives alpha = P L^2/K = {alpha:.12g}, not {spec.alpha:.12g}")
    bd = bisshopp_drucker(alpha)
    r0 = np.asarray(s.position, float)
    tip = r0 + L * (bd["delta_over_L"] * ex + bd["along_over_L"] * ez)
    q_tip = quat.multiply(quat.from_rotation_vector(bd["tip_angle"] * ey), np.asarray(s.rotation.quaternion))
    return ReferenceSolution(
        kind="bisshopp-drucker",
        description=f"Bisshopp-Drucker cantilever, alpha = P L^2/K = {alpha:.6g}",
        primary="position",
        moment=np.cross(tip - r0, F),
        position=tip,
        frame=q_tip,
        energy=P * L * bd["energy_over_PL"],
        params={"alpha": alpha, "m": bd["m"], "delta_over_L": bd["delta_over_L"]},
    )


def _elastica(scene, spec) -> ReferenceSolution:
    path = "reference"
    s, e = scene.ends.start, scene.ends.end
    ends = spec.ends
    if not (_held_all(s) and _held_all(e)):
        raise SceneError(path, "elastica needs both end positions held in x, y and z")
    _uniform_straight(scene, path)
    _quadratic(scene, path)
    K = np.asarray(scene.rod.stiffness.constant)
    if K[0] != K[1]:
        raise SceneError(path, "elastica needs equal bending stiffnesses K1 = K2 (rod.stiffness)")
    if scene.initial_guess.mode != 1:
        raise SceneError("initial_guess.mode", "the elastica reference is the first mode; use initial_guess.mode = 1")
    chord = np.asarray(e.position, float) - np.asarray(s.position, float)
    L = scene.rod.length
    if ends == "clamped":
        if not (s.clamped and e.clamped):
            raise SceneError("reference.ends", "ends: clamped needs ends.start.rotation and ends.end.rotation")
        qs, qe = np.asarray(s.rotation.quaternion), np.asarray(e.rotation.quaternion)
        if np.max(np.abs(qs - qe)) > 1e-12:
            raise SceneError("reference.ends", "the clamped elastica needs the same clamp frame at both ends (the same literal rotation)")
        axis = quat.d3(qs)
        if np.linalg.norm(np.cross(axis, chord)) > 1e-9 * L:
            raise SceneError(path, "the clamped elastica needs the chord r(L) - r(0) along the clamps' d3")
        D = float(np.dot(axis, chord))
    else:
        if s.clamped or e.clamped:
            raise SceneError("reference.ends", "ends: pinned needs both rotations free (no ends.*.rotation)")
        D = float(np.linalg.norm(chord))
        if D == 0:
            raise SceneError(path, "the pinned elastica needs ends at a nonzero distance")
        axis = chord / D
    if spec.distance is not None and not _close(spec.distance, D):
        raise SceneError("reference.distance", f"the scene's ends are at distance {D:.12g}, not {spec.distance:.12g}")
    exact = (elastica_clamped_clamped if ends == "clamped" else elastica_pinned_pinned)(D, L, K[0])
    common = dict(kind="elastica", primary="force", force=np.array([0.0, 0.0, -exact["P"]]), energy=exact["energy"],
                  plane_from_solution=True, chord=axis, params={"ends": ends, "distance": D, "m": exact["m"], "P": exact["P"]})
    what = f"inflectional elastica, {ends} ends at distance {D:.6g} (first mode)"
    if ends == "clamped":
        # the bending plane is the solution's: m(0) = end_moment e_y, e_y = e_z x e_x
        return ReferenceSolution(description=what, moment=np.array([0.0, exact["end_moment"], 0.0]), **common)
    th = exact["end_angle"]
    return ReferenceSolution(description=what, frame=np.array([np.sin(th), 0.0, np.cos(th)]), frame_kind="tangent", **common)


def _natural_helix(scene, spec) -> ReferenceSolution:
    path = "reference"
    s, e = _clamped_free(scene, "natural-helix")
    if np.any(s.dead_force != 0) or np.any(e.dead_force != 0):
        raise SceneError(path, "natural-helix is the unloaded rod: remove ends.*.force")
    if not scene.rod.uniform:
        raise SceneError(path, "natural-helix needs constant rod.stiffness and rod.intrinsic_strains")
    uhat = np.asarray(scene.rod.intrinsic_strains.sample(np.zeros(1)))[0]
    L = scene.rod.length
    q0 = np.asarray(s.rotation.quaternion)
    ex = helix_frames(np.array([L]), uhat, quat.directors(q0))
    return ReferenceSolution(
        kind="natural-helix",
        description=f"natural helix, unstressed strains {np.round(uhat, 6).tolist()}",
        primary="position",
        position=np.asarray(s.position, float) + ex["r"][0],
        frame=quat.from_matrix(ex["R"][0]),
        params={"uhat": uhat.tolist()},
    )


_KINDS = {"bisshopp-drucker": _bisshopp_drucker, "elastica": _elastica, "natural-helix": _natural_helix}


def reference_solution(scene: Scene) -> ReferenceSolution | None:
    """The closed form the scene names (None without a ``reference:`` section); raises
    SceneError when the scene is not the one the closed form solves."""
    spec = getattr(scene, "reference", None)
    if spec is None:
        return None
    return _KINDS[spec.kind](scene, spec)


def check_reference(scene: Scene) -> None:
    """Raise SceneError where the scene is not an instance of its reference (the closed form is
    worked out, and its parameters compared with the scene's)."""
    reference_solution(scene)


def chord_symmetry(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """Axis and point of the scene's rotation-with-counter-spin family (an isotropic rod
    clamped along the axis: rodopt.scene.supports.counter_spin), or None. Its equilibria
    are turned copies of each other, so only measures in the solution's own basis about the
    axis are comparable."""
    sup = supports_of(scene)
    return None if sup.counter_axis is None else (sup.counter_axis, sup.counter_point)
