"""When a scene is planar, and the plane it lies in.

A scene is planar when its rod, loads, held positions and clamp frames lie in one plane with
normal e, nothing twists it, and its stiffness does not couple in- and out-of-plane bending
with twist: then the frames q_k = exp(theta_k e/2) * q_ref, one angle per node, are the
fixed points of a symmetry of the discrete energy (7.137) and its constraints (the
reflection through the plane with the director along e kept), so by the principle of
symmetric criticality a critical point of the energy restricted to them is a critical
point of the full discretisation, the same one (Palais 1979). The conditions, checked here:

  - the frame at theta = 0 (a clamp's, else the guess's first) has one bending director
    d_a = sigma e (a = 1 or 2), and every clamp is exp(theta e/2) q_ref, literally (sign kept);
  - the unstressed strains other than u^_a vanish (no out-of-plane curvature, no twist);
  - every end force, and the chord held between the ends, lie in the plane;
  - no rigid rotation about e is left free (it would need a gauge in the plane).

In the plane, with t = d3(q_ref) and b = e x t, the element strain of the 3-D discretisation
is u_a = sigma (2/h) sin(dtheta/2) (the relative rotation of neighbouring frames is dtheta
about d_a), and its share of the chord h d3(qm)/|qm|^2 = h (cos thetam t + sin thetam b) at the
mean angle thetam (the midpoint quaternion is cos(dtheta/4) exp(thetam e/2) q_ref, and d3 is
quadratic). rodopt.planar.energy writes the energy with exactly these expressions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat

if TYPE_CHECKING:
    from ..scene.schema import Scene
    from ..scene.supports import Supports

TOL = 1e-11  # relative: what counts as "in the plane" and "zero"


@dataclass(frozen=True)
class Plane:
    """The plane of a planar scene and its data in plane coordinates (along t, along b)."""

    normal: np.ndarray  # e
    q_ref: np.ndarray  # the frame at theta = 0
    axis: int  # the body bending axis a (0 or 1) with d_a(q_ref) = sign e
    sign: float
    theta_start: float | None  # the clamp angles (None: the end's rotation is free)
    theta_end: float | None
    rows: np.ndarray  # R (r x 2): the held chord rows in plane coordinates
    target: np.ndarray  # rho (r): R chi = rho, chi = int (cos theta, sin theta) ds
    load: np.ndarray  # w (N, 2) per element, or (2,): the load potential sum_k w_k . T_k
    dead_force: np.ndarray  # n where the loads set it (2; zero on the held rows)
    theta_guess: np.ndarray  # the guess's angles at the nodes

    # t and b are read-only like the fields: a scene's plane is kept with its set-up and shared
    # by every solve of it (rodopt.planar.solve.planar_setup), so a write into one result's
    # would change the next solve's chord multipliers and cross-check
    @cached_property
    def t(self) -> np.ndarray:
        """t = d3(q_ref): the first plane axis, the tangent at theta = 0 (read-only)."""
        return _read_only(quat.d3(self.q_ref))

    @cached_property
    def b(self) -> np.ndarray:
        """b = e x t: the second plane axis (read-only)."""
        return _read_only(quat.cross(self.normal, self.t))

    def frames(self, theta: np.ndarray) -> np.ndarray:
        """q = exp(theta e/2) * q_ref at the angles theta, (len, 4)."""
        return frames(theta, self.normal, self.q_ref)

    def vectors(self, plane_coordinates: np.ndarray) -> np.ndarray:
        """Fixed-frame vectors from plane coordinates (..., 2)."""
        c = np.asarray(plane_coordinates, float)
        return c[..., :1] * self.t + c[..., 1:2] * self.b

    def to_dict(self) -> dict:
        """result.json's plane: the normal e, the bending axis (d1 or d2) and q_ref."""
        return {"normal": self.normal.tolist(), "bending_axis": f"d{self.axis + 1}", "q_ref": self.q_ref.tolist()}


def frames(theta: np.ndarray, e: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """q = exp(theta e/2) * q_ref at the angles theta, (len, 4)."""
    theta = np.asarray(theta, float)
    p = np.concatenate([np.sin(theta / 2)[:, None] * e, np.cos(theta / 2)[:, None]], 1)
    return quat.multiply(p, np.broadcast_to(q_ref, p.shape))


def angles(q: np.ndarray, q_ref: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, float]:
    """theta_k with q_k = exp(theta_k e/2) q_ref (continuous along s, literal: q and -q apart)
    and the largest residual of that representation."""
    theta = angles_of(q, q_ref, e)
    return theta, float(np.abs(frames(theta, e, q_ref) - q).max())


def angles_of(q: np.ndarray, q_ref: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The angles of ``angles`` alone, for frames known to be planar."""
    p = quat.multiply(q, np.broadcast_to(quat.conjugate(q_ref), q.shape))
    theta = 2 * np.arctan2(p[:, :3] @ e, p[:, 3])
    return np.unwrap(theta, period=4 * np.pi)


def _read_only(v: np.ndarray) -> np.ndarray:
    v.setflags(write=False)
    return v


def _candidates(q: np.ndarray) -> list[np.ndarray]:
    """Plane normals the frames allow: the common axis of their rotations from the first, or,
    for a straight path, the first frame's d2 then d1 (the default guess bends towards d1)."""
    p = quat.multiply(q, np.broadcast_to(quat.conjugate(q[0]), q.shape))
    v = quat.to_rotation_vector(p)
    size = quat.norms(v)
    if size.max() > 1e-9:
        return [v[int(np.argmax(size))] / size.max()]
    D = quat.directors(q[0])
    return [D[:, 1], D[:, 0]]


def quick_reason(scene: Scene, sup: Supports, uhat_table: np.ndarray) -> str:
    """Why the scene is not planar, from its data alone (before any guess is made), or ""
    where it may be: the clamps turned about an axis that is no bending axis, strains of
    more than one bending axis or of twist, loads, chord and clamp tangents not in one plane."""
    if not _uncoupled(scene):
        return "the stiffness couples bending and twist"
    u = np.asarray(uhat_table)
    if np.any(u[:, 2] != 0) or (np.any(u[:, 0] != 0) and np.any(u[:, 1] != 0)):
        return "the unstressed strains bend the rod out of one plane or twist it"
    clamps = [c for c in (sup.start_clamp, sup.end_clamp) if c is not None]
    if len(clamps) == 2:
        p = quat.multiply(clamps[1], quat.conjugate(clamps[0]))
        if np.linalg.norm(p[:3]) > 1e-12:
            axis = p[:3] / np.linalg.norm(p[:3])
            D = quat.directors(clamps[0])
            if max(abs(axis @ D[:, 0]), abs(axis @ D[:, 1])) < 1 - TOL:
                return "the clamps are turned about an axis that is not a bending axis (the rod is twisted)"
    vectors = [sup.start_force, sup.end_force] + [quat.d3(c) for c in clamps]
    chord = np.zeros(3)
    for j, target in zip(sup.chord_components, sup.chord_target):
        chord[j] = target
    vectors.append(chord)
    V = np.array([v / np.linalg.norm(v) for v in vectors if np.linalg.norm(v) > 0])
    if len(V) >= 3 and np.linalg.svd(V, compute_uv=False)[2] > 1e-9:
        return "the loads, the held chord and the clamps' tangents do not lie in one plane"
    return ""


def plane_of(scene: Scene, sup: Supports, uhat_table: np.ndarray, q_guess: np.ndarray, weights: np.ndarray | None = None
             ) -> tuple[Plane | None, str]:
    """The plane of a planar scene, or None and why the scene is not planar (one sentence).

    ``q_guess`` (N+1, 4) is the start the spatial model would use: it must be planar too, and
    it sets the plane where the scene alone does not (a straight column)."""
    if not _uncoupled(scene):
        return None, "the stiffness couples bending and twist"
    q = np.asarray(q_guess, float)
    q = q / quat.norms(q, keepdims=True)
    q_ref = sup.start_clamp if sup.start_clamp is not None else q[0]
    q_ref = np.asarray(q_ref, float) / np.linalg.norm(q_ref)
    reasons = []
    for e in _candidates(q):
        plane, why = _try(scene, sup, uhat_table, q, q_ref, e / np.linalg.norm(e), weights)
        if plane is not None:
            return plane, ""
        reasons.append(why)
    return None, reasons[0]


def _uncoupled(scene) -> bool:
    """The quadratic energy with a diagonal stiffness (rodopt.constitutive.Diagonal): no
    coupling of bending with twist, and the planar energy is exactly its restriction."""
    from ..constitutive import Diagonal, law_of

    return isinstance(law_of(scene.rod), Diagonal)


def _try(scene, sup, uhat_table, q, q_ref, e, weights=None):
    L = sup.length
    D = quat.directors(q_ref)
    along = D.T @ e
    axis = int(np.argmax(np.abs(along[:2])))
    if abs(abs(along[axis]) - 1) > TOL:
        return None, "the frames turn about an axis that is not a bending axis (the rod twists or bends out of its plane)"
    sign = float(np.sign(along[axis]))
    others = [i for i in range(3) if i != axis]
    if np.any(np.asarray(uhat_table)[:, others] != 0):
        return None, f"the unstressed strains bend the rod out of the plane or twist it (only u^{axis + 1} may be nonzero)"
    theta, off = angles(q, q_ref, e)
    if off > 1e-9:
        return None, "the start (guess) is not planar"
    theta_start = theta_end = None
    if sup.start_clamp is not None:
        theta_start = 0.0
    if sup.end_clamp is not None:
        theta_end = float(theta[-1])
        back = frames(np.array([theta_end]), e, q_ref)[0]
        if np.abs(back - sup.end_clamp).max() > 1e-12:
            return None, "the clamps are not turned about the normal of one plane"
    for name, F in (("start", sup.start_force), ("end", sup.end_force)):
        if abs(np.dot(F, e)) > TOL * max(1.0, np.linalg.norm(F)):
            return None, f"the {name} force has a component out of the plane"
    if weights is not None and np.any(np.abs(weights @ e) > TOL * max(1.0, float(np.abs(weights).max()))):
        return None, "a load along the rod has a component out of the plane"
    if sup.rotation_axis is not None and np.linalg.norm(np.cross(sup.rotation_axis, e)) < 1e-9:
        return None, "a rigid rotation in the plane is left free"
    t = quat.d3(q_ref)
    b = quat.cross(e, t)
    comps = list(sup.chord_components)
    rows, target = np.zeros((0, 2)), np.zeros(0)
    if comps:
        P = np.array([[t[j], b[j]] for j in comps])
        goal = np.asarray(sup.chord_target, float)
        U, S, Vt = np.linalg.svd(P, full_matrices=False)
        r = int(np.count_nonzero(S > 1e-12))
        chi = Vt[:r].T @ ((U[:, :r].T @ goal) / S[:r])
        if np.abs(P @ chi - goal).max() > TOL * L:
            return None, "the held chord leaves the plane"
        rows, target = Vt[:r], Vt[:r] @ chi
    w3 = sup.load_coefficients if weights is None else weights
    n3 = np.nan_to_num(sup.dead_force)
    plane = Plane(e, q_ref, axis, sign, theta_start, theta_end, rows, target,
                  np.stack([w3 @ t, w3 @ b], -1), np.array([n3 @ t, n3 @ b]), theta)
    return plane, ""
