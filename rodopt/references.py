"""Built-in closed-form solutions a scene can name in its ``reference:`` section.

Numerics only. Each reference is derived in ``../shared/THEORY.md`` ("Classical
references"); the energies and tip values not written there are derived below from the
first integral of the planar elastica, K theta'^2/2 + n.d3 = const (the Hamiltonian
H of 7.158 restricted to a plane). Conventions: scipy's parameter m = k^2; the planar
solutions lie in a canonical frame (e_x, e_y, e_z) built from the scene (see each
``*_frame``), rod along +e_z, bending toward +e_x.

The incomplete elliptic integrals are computed by Gauss-Legendre quadrature, not by
scipy's ``ellipeinc``, which returns wrong values at isolated amplitudes
(scipy 1.17.1: ellipeinc(1.27714625532249, 0.6975955793907668) = 1.3873; the integral is
1.0765).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import ellipe, ellipj, ellipk

from .geometry import quaternion as quat
from .scene.errors import SceneError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .equilibrium import Equilibrium
    from .scene.schema import Scene

_GL_X, _GL_W = np.polynomial.legendre.leggauss(80)

MEASURES = ("force", "moment", "position", "frame", "energy")


# -- elliptic integrals ------------------------------------------------------------------


def _gauss(f, phi):
    """int_0^phi f(t) dt for |phi| <= pi/2 and an analytic integrand, to rounding."""
    phi = np.asarray(phi, float)
    t = 0.5 * phi[..., None] * (_GL_X + 1)
    return 0.5 * phi * np.sum(_GL_W * f(t), -1)


def incomplete_e(phi: np.ndarray | float, m: float) -> np.ndarray | float:
    """E(phi, m), any real phi (reduced by periods of pi)."""
    phi = np.asarray(phi, float)
    n = np.round(phi / np.pi)
    return 2 * n * ellipe(m) + _gauss(lambda t: np.sqrt(1 - m * np.sin(t) ** 2), phi - n * np.pi)


def incomplete_f(phi: np.ndarray | float, m: float) -> np.ndarray | float:
    """F(phi, m) for |phi| <= pi/2, by the same quadrature."""
    return _gauss(lambda t: 1 / np.sqrt(1 - m * np.sin(t) ** 2), phi)


# -- the inflectional elastica between held ends ----------------------------------------


def elastica_parameter(D_over_L: float) -> float:
    """m with D/L = 2E(m)/K(m) - 1 (inflectional elastica, first mode)."""
    from scipy.optimize import brentq  # here: importing scipy.optimize costs every run 0.1-0.5 s

    return brentq(lambda m: 2 * ellipe(m) / ellipk(m) - 1 - D_over_L, 1e-14, 1 - 1e-14, xtol=1e-15)


def elastica_clamped_clamped(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First clamped-clamped mode, sin(theta/2) = k sn(lambda s), lambda = 4K(m)/L:
    P L^2/K = 16 K(m)^2, end moment 8 k K(m) K/L, and with theta' = 2 k lambda cn(lambda s)
    the elastic energy int K theta'^2/2 = 8 K lambda (E(m) - (1 - m) K(m))."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    lam = 4 * ellipk(m) / L

    def shape(s):
        sn, cn, dn, ph = ellipj(lam * np.asarray(s), m)
        return np.stack([2 * k / lam * (1 - cn), np.zeros_like(s), -s + 2 / lam * incomplete_e(ph, m)], -1)

    return {
        "m": m,
        "P": 16 * ellipk(m) ** 2 * K / L**2,
        "end_moment": 8 * k * ellipk(m) * K / L,
        "energy": 8 * K * lam * (ellipe(m) - (1 - m) * ellipk(m)),
        "shape": shape,
    }


def elastica_pinned_pinned(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First pinned-pinned mode, sin(theta/2) = k sn(lambda s + K(m)), lambda = 2K(m)/L:
    P L^2/K = 4 K(m)^2, end tangent angle theta(L) = -2 arcsin k, energy
    4 K lambda (E(m) - (1 - m) K(m)); the shape bulges toward +x."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    Km = ellipk(m)
    lam = 2 * Km / L

    def shape(s):
        s = np.asarray(s)
        sn, cn, dn, ph = ellipj(lam * s + Km, m)
        _, _, _, ph0 = ellipj(Km, m)
        return np.stack([-2 * k / lam * cn, np.zeros_like(s), -s + 2 / lam * (incomplete_e(ph, m) - incomplete_e(ph0, m))], -1)

    return {
        "m": m,
        "P": 4 * Km**2 * K / L**2,
        "end_angle": -2 * np.arcsin(k),
        "energy": 4 * K * lam * (ellipe(m) - (1 - m) * Km),
        "shape": shape,
    }


# -- the large-deflection cantilever ------------------------------------------------------


def bisshopp_drucker(alpha: float) -> dict:
    """Cantilever with a dead tip force P perpendicular to the clamp, alpha = P L^2/K
    (Bisshopp & Drucker 1945): sqrt(alpha) = K(m) - F(phi1, m), sin(phi1) = 1/(k sqrt 2);
    tip deflection along the force delta/L = 1 - (2/sqrt(alpha)) (E(m) - E(phi1, m)).

    With 1 + sin(theta) = 2 m sin^2(phi) the tip angle has sin(theta_L) = 2m - 1; the first
    integral K theta'^2/2 = P (sin theta_L - sin theta) gives the tip position along the
    clamp z_L/L = sqrt(2 sin(theta_L)/alpha) and the elastic energy
    P (L sin theta_L - delta)."""

    def phi1(m):
        return np.arcsin(min(1.0, 1 / np.sqrt(2 * m)))

    f = lambda m: ellipk(m) - incomplete_f(phi1(m), m) - np.sqrt(alpha)  # noqa: E731
    from scipy.optimize import brentq

    m = brentq(f, 0.5 + 1e-15, 1 - 1e-15, xtol=1e-16)
    delta = 1 - 2 / np.sqrt(alpha) * (ellipe(m) - incomplete_e(phi1(m), m))
    sin_tip = 2 * m - 1
    return {
        "m": m,
        "delta_over_L": delta,
        "along_over_L": np.sqrt(2 * sin_tip / alpha),
        "tip_angle": np.arcsin(sin_tip),
        "energy_over_PL": sin_tip - delta,
    }


# -- the natural helix -------------------------------------------------------------------


def helix_frames(s: np.ndarray, uhat: np.ndarray, q0: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0, 1.0)) -> dict:
    """Unloaded rod with constant unstressed strains: the frame turns at the constant body
    rate uhat, so R(s) = R0 exp(s [uhat]x) and r(s) = R0 int_0^s exp(t [uhat]x) e3 dt."""
    from scipy.linalg import expm

    uhat = np.asarray(uhat, float)
    R0 = quat.directors(np.asarray(q0, float))
    W = np.array([[0, -uhat[2], uhat[1]], [uhat[2], 0, -uhat[0]], [-uhat[1], uhat[0], 0]])
    w = np.linalg.norm(uhat)
    e3 = np.array([0.0, 0.0, 1.0])
    out = []
    for si in np.atleast_1d(s):
        if w == 0:
            out.append(R0 @ (si * e3))
            continue
        # closed form of int exp(t W) dt e3 (Rodrigues)
        a = uhat / w
        along = np.dot(a, e3) * a * si
        perp = e3 - np.dot(a, e3) * a
        rot = (np.sin(w * si) / w) * perp + ((1 - np.cos(w * si)) / w) * np.cross(a, perp)
        out.append(R0 @ (along + rot))
    frames = [R0 @ expm(si * W) for si in np.atleast_1d(s)]
    return {"r": np.array(out), "R": np.array(frames)}


# -- a scene's reference: checked against the scene, then compared with an equilibrium ----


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
    ex = helix_frames(np.array([L]), uhat, q0)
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


# -- errors of an equilibrium ------------------------------------------------------------


def chord_symmetry(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """Axis and point of the scene's rotation-with-counter-spin family (an isotropic rod
    clamped along the axis: rodopt.scene.supports.counter_spin), or None. Its equilibria
    are turned copies of each other, so only measures in the solution's own basis about the
    axis are comparable."""
    from .scene.supports import supports_of

    sup = supports_of(scene)
    return None if sup.counter_axis is None else (sup.counter_axis, sup.counter_point)


def bending_basis(eq: Equilibrium, chord: np.ndarray, point: np.ndarray | None = None) -> np.ndarray:
    """(e_x, e_y, e_z) of a solution about an axis (through point, default r(0)): e_z the
    axis, e_x toward the node farthest from it (columns)."""
    d = eq.r - (eq.r[0] if point is None else point)
    perp = d - np.outer(d @ chord, chord)
    ex = perp[np.argmax(np.linalg.norm(perp, axis=1))]
    ex = ex / np.linalg.norm(ex)
    return np.stack([ex, np.cross(chord, ex), chord], 1)


def measured(eq: Equilibrium, ref: ReferenceSolution) -> dict[str, np.ndarray | float]:
    """The equilibrium's values of the reference's measures (in the reference's frame)."""
    basis = bending_basis(eq, ref.chord, ref.axis_point) if ref.plane_from_solution else np.eye(3)
    origin = eq.r[0] if ref.axis_point is None else ref.axis_point
    out: dict = {}
    if ref.force is not None:
        out["force"] = basis.T @ eq.force
    if ref.moment is not None:
        out["moment"] = basis.T @ eq.start_moment
    if ref.position is not None:
        out["position"] = basis.T @ (eq.end_position - origin) if ref.plane_from_solution else eq.end_position
    if ref.frame is not None:
        out["frame"] = (basis.T @ quat.d3(eq.end_quaternion)) if ref.frame_kind == "tangent" else eq.end_quaternion
    if ref.energy is not None:
        out["energy"] = eq.energy
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


def error_of(name: str, value: np.ndarray | float, ref: ReferenceSolution) -> float:
    """The error of ``value`` in measure ``name`` against the reference: a distance, or the angle
    between frames (between tangents where only the tangent is prescribed)."""
    exact = getattr(ref, name)
    if name == "frame":
        return _angle(value, exact) if ref.frame_kind == "tangent" else float(quat.frame_angle(value, exact))
    return float(np.linalg.norm(np.asarray(value, float) - np.asarray(exact, float)))


def reference_errors(eq: Equilibrium, ref: ReferenceSolution) -> dict[str, float]:
    """Absolute errors: |n - n*|, |m(0) - m*(0)|, |r(L) - r*(L)|, the end frame's angle
    (radians) and |E - E*|, for the measures the reference fixes."""
    return {k: error_of(k, v, ref) for k, v in measured(eq, ref).items()}
