"""Initial guesses: a smooth curve that meets the held boundary conditions.

A base path of frames (the literal interpolation between clamps, or the unstressed shape
grown from the one clamp) is bent by a rotation field exp(omega(s)) applied in the fixed
frame, omega vanishing at clamped ends, until int d3 meets the held chord components: the
amplitude of a classical mode shape from a scalar equation, then minimum-norm Gauss-Newton
corrections. A guess that already meets the constraints lets Ipopt finish in a few steps.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre
from scipy.optimize import brentq

from ..geometry import quaternion as quat
from ..scene.supports import Supports
from .mesh import Mesh


def _exp_left(omega: np.ndarray, q: np.ndarray) -> np.ndarray:
    return quat.multiply(quat.from_rotation_vector(omega), q)


def unstressed_path(s: np.ndarray, q0: np.ndarray, uhat: np.ndarray) -> np.ndarray:
    """Frames of the unloaded rod from q(s_0) = q0: q_k+1 = q_k * exp(h u^_k) in the body frame."""
    uhat = np.asarray(uhat, float)
    if np.all(uhat == uhat[0]):
        # a constant body rate: the product of the steps is exp((s - s_0) u^) in closed form
        rot = quat.from_rotation_vector((s - s[0])[:, None] * uhat[0])
        return quat.multiply(np.broadcast_to(q0, rot.shape), rot)
    out = np.empty((len(s), 4))
    out[0] = q0
    h = np.diff(s)
    steps = quat.from_rotation_vector(h[:, None] * uhat)
    for k in range(len(h)):
        out[k + 1] = quat.multiply(out[k], steps[k])
    return out


def _aligning(direction: np.ndarray) -> np.ndarray:
    """A quaternion turning e3 onto direction (the shortest arc)."""
    d = direction / np.linalg.norm(direction)
    axis = np.cross([0.0, 0.0, 1.0], d)
    sin, cos = np.linalg.norm(axis), d[2]
    if sin < 1e-12:
        return quat.IDENTITY.copy() if cos > 0 else np.array([1.0, 0.0, 0.0, 0.0])
    return quat.from_rotation_vector(axis / sin * np.arctan2(sin, cos))


def base_path(sup: Supports, s: np.ndarray, uhat_mid: np.ndarray, along: np.ndarray | None = None) -> np.ndarray:
    """Node frames of the unbent start: the literal clamp rotation vectors interpolated where both ends
    are clamped (so the turns are kept), the unstressed shape from the one clamped end, or a
    straight rod along the loads where none is."""
    L = sup.length
    t = (s / L)[:, None]
    if sup.start_clamp is not None and sup.end_clamp is not None:
        # interpolate the literal rotation vectors so that the turns of the scene are kept
        w0, w1 = sup.start_rotation_vector, sup.end_rotation_vector
        # exp(w) reproduces the literal clamp parameters, sign included
        return quat.from_rotation_vector((1 - t) * w0 + t * w1)
    if sup.start_clamp is not None:
        return unstressed_path(s, sup.start_clamp, uhat_mid)
    if sup.end_clamp is not None:
        rev = unstressed_path(s[-1] - s[::-1], sup.end_clamp, -uhat_mid[::-1])
        return rev[::-1]
    direction = _free_direction(sup, along)
    return np.tile(_aligning(direction), (len(s), 1))


def _free_direction(sup: Supports, along: np.ndarray | None = None) -> np.ndarray:
    """Direction of a rod with no clamp: along the held chord, else along the load (the end
    loads and ``along``, everything the loads along the rod apply: a rod held at its start
    hangs along it, one held at its end against it)."""
    chord = np.zeros(3)
    for j in sup.chord_components:
        chord[j] = sup.end_position[j] - sup.start_position[j]
    if np.linalg.norm(chord) > 1e-9 * sup.length:
        return chord
    load = sup.end_force - sup.start_force
    if along is not None:
        load = load + (along if any(sup.held_start) else -along)
    if np.linalg.norm(load) > 0:
        return load
    return np.array([0.0, 0.0, 1.0])


def _mode_shape(sup: Supports, t: np.ndarray, mode: int) -> np.ndarray:
    """Tangent-angle shape of the classical buckling mode for these end conditions."""
    a, b = sup.start_clamp is not None, sup.end_clamp is not None
    if a and b:
        return np.sin((mode + 1) * np.pi * t)
    if a:
        return np.sin((mode - 0.5) * np.pi * t)
    if b:
        return np.cos((mode - 0.5) * np.pi * t)
    return np.cos(mode * np.pi * t)


def _correction_basis(sup: Supports, t: np.ndarray, count: int = 4) -> np.ndarray:
    a = float(sup.start_clamp is not None)
    b = float(sup.end_clamp is not None)
    envelope = t**a * (1 - t) ** b
    return np.stack([envelope * legendre.legval(2 * t - 1, np.eye(count)[j]) for j in range(count)])


def _perpendicular(chord: np.ndarray, preferred: np.ndarray | None) -> np.ndarray:
    c = chord / np.linalg.norm(chord)
    candidates = [preferred] if preferred is not None else []
    candidates += [np.eye(3)[i] for i in np.argsort(np.abs(c))]
    for v in candidates:
        w = np.asarray(v, float) - np.dot(v, c) * c
        if np.linalg.norm(w) > 1e-6:
            return w / np.linalg.norm(w)
    raise AssertionError("unreachable: some axis is not parallel to the chord")


def bend_to_chord(
    sup: Supports,
    s: np.ndarray,
    base: np.ndarray,
    *,
    mode: int = 1,
    bend_direction: np.ndarray | None = None,
    amplitude: float | None = None,
) -> tuple[np.ndarray, dict]:
    """Bend the base path so that its chord meets the held components; returns (q at s, info)."""
    comps = list(sup.chord_components)
    if not comps:
        return base, {"bent": False}
    L = sup.length
    target = sup.chord_target
    # Gauss-Legendre in s: the bent path is smooth, so 48 points integrate its chord to
    # rounding where midpoints needed hundreds (the guess is a cost of every solve)
    xq, wq = np.polynomial.legendre.leggauss(48)
    tq, wq = 0.5 * (xq + 1), 0.5 * wq
    sq = tq * L
    base_q = _interpolate_path(s, base, sq)
    psi = _mode_shape(sup, tq, mode)
    basis = _correction_basis(sup, tq)

    chord_full = np.zeros(3)
    chord_full[comps] = target
    preferred = None
    if bend_direction is not None:
        preferred = np.asarray(bend_direction, float)
    elif sup.start_clamp is not None:
        preferred = quat.directors(sup.start_clamp)[:, 0]
    elif sup.end_clamp is not None:
        preferred = quat.directors(sup.end_clamp)[:, 0]
    mean_dir = quat.d3(base_q).mean(0)
    if np.linalg.norm(mean_dir) < 1e-9:
        mean_dir = chord_full if np.linalg.norm(chord_full) > 0 else np.array([0.0, 0.0, 1.0])
    bend = _perpendicular(mean_dir, preferred)
    axis = np.cross(mean_dir / np.linalg.norm(mean_dir), bend)
    axis /= np.linalg.norm(axis)

    def chords(A: np.ndarray, C: np.ndarray) -> np.ndarray:
        """Chords (B, 3) of a batch of amplitudes (B,) and correction coefficients (B, 3 nb)."""
        omega = A[:, None, None] * psi[None, :, None] * axis + np.einsum("bji,jq->bqi", C.reshape(len(C), -1, 3), basis)
        return L * np.einsum("q,bqi->bi", wq, quat.d3(_exp_left(omega, base_q[None])))

    def chord_of(A, c: np.ndarray) -> np.ndarray:
        return chords(np.atleast_1d(np.asarray(A, float)), c[None])[0]

    c = np.zeros(3 * len(basis))
    if amplitude is not None:
        A = float(amplitude)
    elif np.max(np.abs(chord_of(0.0, c)[comps] - target)) < 1e-12 * L:
        A = 0.0  # the base path already meets the held components
    else:
        A = _mode_amplitude(chord_of, chords, c, mean_dir, chord_full, comps)
    # Minimum-norm Gauss-Newton on the correction coefficients
    for _ in range(30):
        r = chord_of(A, c)[comps] - target
        if np.max(np.abs(r)) < 1e-12 * L:
            break
        eps = 1e-7
        E = np.eye(len(c))
        both = chords(np.full(2 * len(c), A), np.vstack([c + eps * E, c - eps * E]))[:, comps]
        J = ((both[:len(c)] - both[len(c):]) / (2 * eps)).T
        c = c - np.linalg.lstsq(J, r, rcond=None)[0]
    residual = float(np.max(np.abs(chord_of(A, c)[comps] - target)))

    t = s / L
    omega = (A * _mode_shape(sup, t, mode))[:, None] * axis + np.einsum(
        "ji,jq->qi", c.reshape(-1, 3), _correction_basis(sup, t)
    )
    return _exp_left(omega, base), {"bent": True, "amplitude": float(A), "chord_residual": residual}


def _mode_amplitude(chord_of, chords, c, mean_dir, chord_full, comps) -> float:
    """Amplitude of the mode shape that brings the chord along the rod's mean direction to
    its held length; zero when that direction is not held (free components take up length)."""
    along = mean_dir / np.linalg.norm(mean_dir)
    held = np.zeros(3)
    held[comps] = along[comps]
    if np.linalg.norm(held) < 0.5:
        return 0.0
    direction = held / np.linalg.norm(held)
    want = float(np.dot(chord_full, direction))
    f = lambda A: float(np.dot(chord_of(A, c), direction)) - want  # noqa: E731
    grid = np.linspace(0.0, 4.0, 81)
    vals = chords(grid, np.tile(c, (len(grid), 1))) @ direction - want  # the whole scan at once
    crossing = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    if len(crossing):
        return float(brentq(f, grid[crossing[0]], grid[crossing[0] + 1]))
    return float(grid[np.argmin(np.abs(vals))])


def _interpolate_path(s: np.ndarray, q: np.ndarray, at: np.ndarray) -> np.ndarray:
    q = quat.make_continuous(q)
    out = np.stack([np.interp(at, s, q[:, i]) for i in range(4)], -1)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def default_guess(sup: Supports, mesh: Mesh, uhat_mid: np.ndarray, *, mode: int = 1,
                  bend_direction: np.ndarray | None = None, amplitude: float | None = None,
                  along: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """``along``: the total of the loads along the rod, which a rod without clamps hangs along."""
    s = mesh.nodes
    base = base_path(sup, s, uhat_mid, along)
    q, info = bend_to_chord(sup, s, base, mode=mode, bend_direction=bend_direction, amplitude=amplitude)
    return _enforce_clamps(sup, q), info


def _enforce_clamps(sup: Supports, q: np.ndarray) -> np.ndarray:
    q = np.array(q)
    if sup.start_clamp is not None:
        q[0] = sup.start_clamp
    if sup.end_clamp is not None:
        q[-1] = sup.end_clamp
    return q


def interpolated_guess(sup: Supports, s_from: np.ndarray, q_from: np.ndarray, mesh: Mesh) -> np.ndarray:
    """A solution on another mesh carried over to this one (sign continuity kept)."""
    L = sup.length
    s_scaled = s_from * (L / s_from[-1])
    q = _interpolate_path(s_scaled, q_from, mesh.nodes)
    if sup.start_clamp is not None and np.dot(q[0], sup.start_clamp) < 0:
        q = -q
    elif sup.start_clamp is None and sup.end_clamp is not None and np.dot(q[-1], sup.end_clamp) < 0:
        q = -q
    return _enforce_clamps(sup, q)
