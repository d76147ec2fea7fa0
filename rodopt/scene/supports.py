"""What a scene's ends hold, and which rigid motions they leave free.

Positions enter the variational model only through the chord ``r(L) - r(0) = int d3 ds``:
a component held at both ends is a constraint on it (multiplier: the force, 7.140-7.141), a
component held at one end only carries the dead force of the other end as a potential.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..geometry import quaternion as quat
from .schema import End, Rod, Scene

AXES = "xyz"


@dataclass(frozen=True)
class Supports:
    """What the ends impose, as the solvers read it: the literal clamp quaternions and rotation vectors
    (None at a moment-free end), which position components are held and their values, the dead end
    forces, and the rigid rotations (spin, counter-spin) the supports leave free."""
    length: float
    start_clamp: np.ndarray | None  # literal quaternion, or None for a moment-free end
    end_clamp: np.ndarray | None
    start_rotation_vector: np.ndarray | None
    end_rotation_vector: np.ndarray | None
    held_start: tuple[bool, bool, bool]
    held_end: tuple[bool, bool, bool]
    start_position: np.ndarray  # held values, NaN where free
    end_position: np.ndarray
    start_force: np.ndarray
    end_force: np.ndarray
    rotation_axis: np.ndarray | None = None  # a rigid rotation left free: its axis ...
    rotation_point: np.ndarray | None = None  # ... and a point on it
    spin: bool = False  # isotropic rod between moment-free ends: spin about d3
    counter_axis: np.ndarray | None = None  # rotation about this axis with the frame spun back ...
    counter_point: np.ndarray | None = None  # ... (isotropic rod, clamps along the axis)
    free_rotations: int = 0  # independent rigid rotations the supports leave free
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def chord_components(self) -> tuple[int, ...]:
        """Components held at both ends: int d3 = r(L) - r(0) is a constraint there."""
        return tuple(j for j in range(3) if self.held_start[j] and self.held_end[j])

    @property
    def chord_target(self) -> np.ndarray:
        """The held components of r(L) - r(0): what the chord constraint int d3 ds (7.137) must meet."""
        j = list(self.chord_components)
        return self.end_position[j] - self.start_position[j]

    @property
    def load_coefficients(self) -> np.ndarray:
        """w with the load potential w . r_chord (+ const): -F(L) where the end is free, +F(0) where the start is."""
        w = np.zeros(3)
        for j in range(3):
            if self.held_start[j] and not self.held_end[j]:
                w[j] = -self.end_force[j]
            elif self.held_end[j] and not self.held_start[j]:
                w[j] = self.start_force[j]
        return w

    @property
    def dead_force(self) -> np.ndarray:
        """The force n where it is set by the loads: n = F(L) at a free end, -F(0) at a free start."""
        n = np.full(3, np.nan)
        for j in range(3):
            if self.held_start[j] and not self.held_end[j]:
                n[j] = self.end_force[j]
            elif self.held_end[j] and not self.held_start[j]:
                n[j] = -self.start_force[j]
        return n

    def start_from_chord(self, chord: np.ndarray) -> np.ndarray:
        """r(0) once the chord r(L) - r(0) is known."""
        r0 = np.where(self.held_start, self.start_position, self.end_position - chord)
        return np.nan_to_num(r0)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def _invariance_rows(end: End, clamped: bool, length: float) -> list[np.ndarray]:
    """Rows of the linear conditions on an infinitesimal rigid motion (omega, v) that keep this
    end's supports and load potential invariant; lengths in units of the rod's ``length`` (so
    v is too), so that the rank tests below see the same numbers in any units."""
    rows: list[np.ndarray] = []
    if clamped:
        rows += [np.r_[np.eye(3)[i], np.zeros(3)] for i in range(3)]
    held = end.held
    c = np.array([0.0 if x is None else x for x in (end.position or (None,) * 3)]) / length
    free = [i for i in range(3) if not held[i]]
    for j in range(3):
        if not held[j]:
            continue
        rows.append(np.r_[-_skew(c)[j], np.eye(3)[j]])  # (omega x c + v)_j = 0
        for i in free:  # the held plane or line must map to itself
            rows.append(np.r_[-_skew(np.eye(3)[i])[j], np.zeros(3)])
    F = end.dead_force
    if np.any(F != 0):
        rows.append(np.r_[np.cross(c, F), F])
        for i in free:
            rows.append(np.r_[np.cross(np.eye(3)[i], F), np.zeros(3)])
    return rows


def _load_rows(scene: Scene) -> list[np.ndarray]:
    """Rows keeping the potential of the loads along the rod invariant: each load vector F acts
    on a point that can be anywhere, so omega must be parallel to F and F.v = 0."""
    from .loads import load_model

    rows: list[np.ndarray] = []
    for F in load_model(scene).directions():
        rows.append(np.r_[np.zeros(3), F])
        rows += [np.r_[np.cross(np.eye(3)[i], F), np.zeros(3)] for i in range(3)]
    return rows


def rigid_rotations(scene: Scene) -> np.ndarray:
    """Basis (k x 6) of the infinitesimal rigid rotations (omega, v) the supports and loads leave
    free (v in units of the rod's length per unit rotation)."""
    L = scene.rod.length
    rows = _invariance_rows(scene.ends.start, scene.ends.start.clamped, L)
    rows += _invariance_rows(scene.ends.end, scene.ends.end.clamped, L)
    rows += _load_rows(scene)
    A = np.array(rows) if rows else np.zeros((0, 6))
    if A.shape[0] == 0:
        return np.eye(6)
    # rows mix lengths and forces of any magnitude: normalise so the rank test sees each
    big = np.max(np.abs(A), axis=1)
    A = A[big > 0] / big[big > 0, None]
    A = A / np.linalg.norm(A, axis=1, keepdims=True)
    _, sv, vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-10 * max(1.0, sv[0])))
    return vt[rank:]


# -- the tolerance policy of the symmetries ---------------------------------------------------
#
# One policy for every place that asks (the supports below, the laws' isotropy that the
# stability and the KKT system read from the NLP's parameters, the Hamiltonian gauges):
# bending is isotropic when K1 and K2 agree, and the couplings K23, K13, K12 vanish, to
# ISOTROPY_RTOL relative (an energy expression: W unchanged by turning (w1, w2), to the same
# relative tolerance); u^1 = u^2 = 0 exactly. A rod within the tolerance of isotropic is
# treated as isotropic everywhere, with a note: its spin is a symmetry, gauged, never a
# counted mode. Below it the spin's eigenvalue (about the anisotropy times K/L^2) sits at
# the zero tolerance of the inertia count (1e-9 of the material scale), where its sign is
# not data; a stiffness given to eight digits is not told from its neighbour either.
ISOTROPY_RTOL = 1e-8
ALIGNED = 1e-9  # radians: clamp tangents on one axis, loads along it


def anisotropy(diagonal: np.ndarray | Sequence, coupling: np.ndarray | Sequence | None = None) -> float:
    """max over material rows of max(|K1 - K2|, |K23|, |K13|, |K12|) / max(|K1|, |K2|): how far
    the bending stiffness is from isotropic (0 exactly isotropic); rows (..., 3) each."""
    d = np.atleast_2d(np.asarray(diagonal, float))
    dev = np.abs(d[:, 0] - d[:, 1])
    if coupling is not None:
        dev = np.maximum(dev, np.max(np.abs(np.atleast_2d(np.asarray(coupling, float))), axis=1))
    scale = np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1]))
    return float(np.max(np.where(dev == 0, 0.0, dev / np.where(scale > 0, scale, 1.0)), initial=0.0))


def isotropic_bending(diagonal: np.ndarray | Sequence, coupling: np.ndarray | Sequence | None = None) -> bool:
    """K1 == K2 and no coupling, to ISOTROPY_RTOL relative (the policy above)."""
    return anisotropy(diagonal, coupling) <= ISOTROPY_RTOL


def aligned(t: np.ndarray, a: np.ndarray) -> bool:
    """Whether two vectors point the same way to within ALIGNED radians."""
    t = np.asarray(t, float) / np.linalg.norm(t)
    a = np.asarray(a, float) / np.linalg.norm(a)
    return bool(np.dot(t, a) > 0 and np.linalg.norm(np.cross(t, a)) <= ALIGNED)


def rod_anisotropy(rod: Rod) -> float:
    """``anisotropy`` of a rod's quadratic stiffness over its table (0 for an energy expression,
    whose isotropy is decided by turning W)."""
    if rod.energy is not None:
        return 0.0
    k = rod.stiffness
    diagonal = [k.constant] if k.constant is not None else k.values
    coupling = None
    if k.coupled:
        o = k.off_diagonal
        coupling = [o.constant] if o.constant is not None else o.values
    return anisotropy(diagonal, coupling)


def isotropy_note(rod: Rod) -> str | None:
    """The note for a rod treated as isotropic that is not exactly so."""
    a = rod_anisotropy(rod)
    if a == 0 or not rod.isotropic:
        return None
    return (f"rod.stiffness: K1 and K2 (and the couplings) differ by {a:.1e} relative, within the isotropy "
            f"tolerance {ISOTROPY_RTOL:g}: treated as isotropic (the spin about d3 is a symmetry, not a mode); "
            "the answers are the isotropic rod's to that relative order")


def counter_spin(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """Axis and point of the rotation-with-counter-spin symmetry, if the scene has it.

    A constant spin of the material frame about d3 costs an isotropic rod nothing. Turning
    the whole rod about an axis a and spinning its frame back leaves a clamp whose d3 lies
    along a unchanged; when every clamp points along a and the held positions and dead loads
    are invariant under the rotation, equilibria come in one-parameter families (the plane of
    a buckled clamped-clamped elastica between ends on its axis, a column under an axial
    load). Its Noether integral is (mbar + (r - p) x n).a - m3.
    """
    ends = scene.ends
    clamps = [np.asarray(e.rotation.quaternion, float) for e in (ends.start, ends.end) if e.clamped]
    if not scene.rod.isotropic or not clamps:
        return None
    axis = quat.d3(clamps[0])
    axis = axis / np.linalg.norm(axis)
    if not all(aligned(quat.d3(Q), axis) for Q in clamps[1:]):
        return None
    L = scene.rod.length
    rows = _invariance_rows(ends.start, False, L) + _invariance_rows(ends.end, False, L) + _load_rows(scene)
    if not rows:
        return axis, np.zeros(3)
    A = np.array(rows)
    big = np.max(np.abs(A), axis=1)
    A = A[big > 0] / big[big > 0, None]  # a load row carries force units: each row relative
    Aw, Av = A[:, :3], A[:, 3:]
    # the translation v that makes omega = axis a free motion, if there is one
    v, *_ = np.linalg.lstsq(Av, -Aw @ axis, rcond=None)
    if np.max(np.abs(Aw @ axis + Av @ v)) > ALIGNED:
        return None
    return axis, np.cross(axis, v) * L


def supports_of(scene: Scene) -> Supports:
    """The scene's supports, worked out once per (frozen) scene: validation, the variational
    and the Hamiltonian set-up, stability and the CLI all ask for them."""
    cached = scene.__pydantic_private__.get("_supports") if scene.__pydantic_private__ else None
    if cached is None:
        cached = _supports(scene)
        scene._supports = cached
    return cached


def _supports(scene: Scene) -> Supports:
    s, e = scene.ends.start, scene.ends.end

    def position(end: End) -> np.ndarray:
        return np.array([np.nan if x is None else x for x in (end.position or (None,) * 3)], float)

    def clamp(end: End):
        return None if end.rotation is None else np.asarray(end.rotation.quaternion, float)

    def rotvec(end: End):
        return None if end.rotation is None else np.asarray(end.rotation.rotation_vector, float)

    axis = point = None
    notes = []
    basis = rigid_rotations(scene)
    if len(basis) == 1:
        omega, v = basis[0][:3], basis[0][3:]
        axis = omega / np.linalg.norm(omega)
        point = np.cross(omega, v) / np.dot(omega, omega) * scene.rod.length
        notes.append(
            f"rigid rotation about the axis {np.round(axis, 12).tolist()} through {np.round(point, 12).tolist()} "
            "is free: removed by a gauge"
        )
    near = isotropy_note(scene.rod)
    if near is not None:
        notes.append(near)
    spin = scene.rod.isotropic and not s.clamped and not e.clamped
    if spin:
        notes.append("isotropic rod between moment-free ends: spin about its own axis removed by a gauge")
    counter = counter_spin(scene)
    if counter is not None:
        notes.append(
            f"isotropic rod clamped along {np.round(counter[0], 12).tolist()}: rotation about that axis with the "
            "frame spun back is free; removed by a gauge where the shape leaves the axis"
        )
    return Supports(
        length=scene.rod.length,
        start_clamp=clamp(s),
        end_clamp=clamp(e),
        start_rotation_vector=rotvec(s),
        end_rotation_vector=rotvec(e),
        held_start=s.held,
        held_end=e.held,
        start_position=position(s),
        end_position=position(e),
        start_force=s.dead_force,
        end_force=e.dead_force,
        rotation_axis=axis,
        rotation_point=point,
        spin=spin,
        counter_axis=None if counter is None else counter[0],
        counter_point=None if counter is None else counter[1],
        free_rotations=len(basis),
        notes=tuple(notes),
    )
