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
    """Direction of a rod with no clamp: along the held chord; upright along the free axis
    where the end is held on the axis through the start and no load acts along the rod (a
    column: +axis, as the identity clamp points along +z, so that a dead end load along -axis
    compresses it rather than hanging it in tension); else along the load (the end loads and ``along``, everything the loads
    along the rod apply: a rod held at its start hangs along it, one held at its end against it)."""
    chord = np.zeros(3)
    for j in sup.chord_components:
        chord[j] = sup.end_position[j] - sup.start_position[j]
    if np.linalg.norm(chord) > 1e-9 * sup.length:
        return chord
    axis = column_axis(sup) if along is None or not np.any(along) else None
    if axis is not None:
        return axis
    load = sup.end_force - sup.start_force
    if along is not None:
        load = load + (along if any(sup.held_start) else -along)
    if np.linalg.norm(load) > 0:
        return load
    return np.array([0.0, 0.0, 1.0])


def column_axis(sup: Supports) -> np.ndarray | None:
    """+e_j where the start is held and the end is held on the axis e_j through it (two chord
    components, both zero) and free along it: a pinned or clamped column on that axis."""
    if not all(sup.held_start) or len(sup.chord_components) != 2:
        return None
    if np.max(np.abs(sup.chord_target)) > 1e-12 * sup.length:
        return None
    (j,) = [i for i in range(3) if i not in sup.chord_components]
    return np.eye(3)[j]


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

    def miss(A, c) -> float:
        return float(np.linalg.norm(chord_of(A, c)[comps] - target))

    found = [_corrected(chord_of, chords, comps, target, L, A, c, safeguarded=False)]
    if miss(*found[0]) > 1e-9 * L:
        # full minimum-norm steps can diverge from far away (one clamp holding the chord off
        # its axis: 0.87 L off after 30 steps); then safeguarded steps, from the mode's
        # amplitude and, where it was not given, from the unbent path; the best kept
        found.append(_corrected(chord_of, chords, comps, target, L, A, c, safeguarded=True))
        if amplitude is None and A != 0.0:
            found.append(_corrected(chord_of, chords, comps, target, L, 0.0, np.zeros_like(c), safeguarded=True))
    A, c = min(found, key=lambda Ac: miss(*Ac))
    residual = float(np.max(np.abs(chord_of(A, c)[comps] - target)))

    t = s / L
    omega = (A * _mode_shape(sup, t, mode))[:, None] * axis + np.einsum(
        "ji,jq->qi", c.reshape(-1, 3), _correction_basis(sup, t)
    )
    return _exp_left(omega, base), {"bent": True, "amplitude": float(A), "chord_residual": residual}


def _corrected(chord_of, chords, comps, target, L, A, c, *, safeguarded: bool):
    """Minimum-norm Gauss-Newton on the correction coefficients c at the amplitude A; returns
    (A, c). ``safeguarded``: directions the chord does not feel (a rotation of a straight base
    path about its own tangent) have singular values of rounding size and are cut (rcond),
    not inverted into steps of 1e8, and each step is halved until the residual falls."""
    r = chord_of(A, c)[comps] - target
    for _ in range(60 if safeguarded else 30):
        if np.max(np.abs(r)) < 1e-12 * L:
            break
        eps = 1e-7
        E = np.eye(len(c))
        both = chords(np.full(2 * len(c), A), np.vstack([c + eps * E, c - eps * E]))[:, comps]
        J = ((both[:len(c)] - both[len(c):]) / (2 * eps)).T
        step = np.linalg.lstsq(J, r, rcond=1e-6 if safeguarded else None)[0]
        trial = chord_of(A, c - step)[comps] - target
        for _ in range(12 if safeguarded else 0):
            if np.linalg.norm(trial) < np.linalg.norm(r):
                break
            step = 0.5 * step
            trial = chord_of(A, c - step)[comps] - target
        else:
            if safeguarded:
                break  # no descent along the Gauss-Newton direction: the best found is kept
        c, r = c - step, trial
    return A, c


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
        i = crossing[0]
        return _root_between(f, grid[i], grid[i + 1], vals[i], vals[i + 1])
    return float(grid[np.argmin(np.abs(vals))])


def _root_between(f, a: float, b: float, fa: float, fb: float, xtol: float = 2e-12) -> float:
    """The root of f in [a, b] (f(a), f(b) of opposite signs) by the Illinois variant of regula
    falsi (superlinear, never leaves the bracket). The guess needs nothing more, and
    scipy.optimize's brentq would cost the first solve of a clamped rod its import (0.3-1.5 s)."""
    c, side = a, 0
    for _ in range(200):
        c_old, c = c, (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if fc == 0.0 or abs(c - c_old) <= xtol + 4e-16 * abs(c) or abs(b - a) <= xtol:
            break
        if np.sign(fc) == np.sign(fb):  # the root lies in [a, c]
            b, fb = c, fc
            if side == -1:
                fa *= 0.5  # the same end kept twice: halve its value so that it moves too
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return float(c)


def _interpolate_path(s: np.ndarray, q: np.ndarray, at: np.ndarray, *, cubic: bool = False) -> np.ndarray:
    q = quat.make_continuous(q)
    out = cubic_spline(s, q, at) if cubic else np.stack([np.interp(at, s, q[:, i]) for i in range(4)], -1)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def cubic_spline(s: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The C^2 cubic spline through (s_i, y_i) (y (n, m)) with not-a-knot ends (scipy's
    CubicSpline default; one tridiagonal solve for the slopes), at the points ``at``; piecewise
    linear below four points. Where a fine mesh starts from a coarse solution, a kink of the
    piecewise linear interpolant at every coarse node is a jump H q'' of the slope that the fine
    equilibrium equations see whole (a residual of O(K H q'') at every coarse node); the
    spline's error is O(H^4) and smooth, with no jump up to q''. Not scipy.interpolate's
    CubicSpline (the same numbers, tested): importing scipy.interpolate takes 0.14 s in a fresh
    process and nothing else in a solve imports it; this is one banded solve of scipy.linalg,
    loaded already."""
    from scipy.linalg import solve_banded

    s = np.asarray(s, float)
    y = np.asarray(y, float)
    at = np.asarray(at, float)
    n = len(s)
    if n < 4:
        return np.stack([np.interp(at, s, y[:, i]) for i in range(y.shape[1])], -1)
    dx = np.diff(s)
    slope = np.diff(y, axis=0) / dx[:, None]
    A = np.zeros((3, n))  # rows of the slopes' equations in solve_banded's storage (1, 1)
    rhs = np.empty_like(y)
    A[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    A[0, 2:] = dx[:-1]
    A[2, :-2] = dx[1:]
    rhs[1:-1] = 3 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    d = s[2] - s[0]
    A[1, 0], A[0, 1] = dx[1], d
    rhs[0] = ((dx[0] + 2 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    d = s[-1] - s[-3]
    A[1, -1], A[2, -2] = dx[-2], d
    rhs[-1] = (dx[-1] ** 2 * slope[-2] + (2 * d + dx[-1]) * dx[-2] * slope[-1]) / d
    m = solve_banded((1, 1), A, rhs, check_finite=False)
    i = np.clip(np.searchsorted(s, at, side="right") - 1, 0, n - 2)
    h = dx[i, None]
    t = (at[:, None] - s[i, None]) / h
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y[i] + (t3 - 2 * t2 + t) * h * m[i] + (-2 * t3 + 3 * t2) * y[i + 1]
            + (t3 - t2) * h * m[i + 1])


def default_guess(sup: Supports, mesh: Mesh, uhat_mid: np.ndarray, K_mid: np.ndarray | None = None, *,
                  mode: int = 1, bend_direction: np.ndarray | None = None, amplitude: float | None = None,
                  along: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """The default start on the mesh: the base path bent to the held chord, or, for a column
    under a dead compression above its critical load, its buckled first mode (the elastica).
    ``along``: the total of the loads along the rod, which a rod without clamps hangs along."""
    s = mesh.nodes
    base = base_path(sup, s, uhat_mid, along)
    buckled = None
    no_loads_along = along is None or not np.any(along)
    if K_mid is not None and mode == 1 and amplitude is None and no_loads_along:
        buckled = buckled_column(sup, s, base, uhat_mid, K_mid, bend_direction)
    if buckled is not None:
        q, info = buckled
    else:
        q, info = bend_to_chord(sup, s, base, mode=mode, bend_direction=bend_direction, amplitude=amplitude)
    return _enforce_clamps(sup, q), info


# -- columns above their critical load ---------------------------------------------------------


def column_load(sup: Supports, base: np.ndarray, uhat_mid: np.ndarray) -> tuple[str, float, np.ndarray] | None:
    """(kind, P, axis) of a straight column under an axial dead compression P at its end:
    "clamped-free" (clamped, held start; nothing held at the end; critical P L^2/K = pi^2/4),
    "pinned-pinned" (held, moment-free start; end held on the axis, free along it;
    critical pi^2) or "clamped-clamped" (both clamped in the same frame, the end held on the
    axis and free along it; critical 4 pi^2). None for any other scene, or a rod that is not
    straight when unloaded."""
    if np.any(uhat_mid[:, :2]) or np.any(sup.start_force) or not all(sup.held_start):
        return None
    F = sup.end_force
    if sup.end_clamp is not None:
        # the same literal frame at both ends (no twist between them: a twisted column is
        # another problem), the end sliding along the clamps' axis
        if sup.start_clamp is None or not np.allclose(sup.end_clamp, sup.start_clamp, rtol=0, atol=1e-12):
            return None
        axis = column_axis(sup)
        if axis is None or np.max(np.abs(quat.d3(sup.start_clamp) - axis)) > 1e-9:
            return None
        kind = "clamped-clamped"
    elif sup.start_clamp is not None:
        if any(sup.held_end):
            return None
        kind, axis = "clamped-free", quat.d3(sup.start_clamp) / np.dot(sup.start_clamp, sup.start_clamp)
    else:
        axis = column_axis(sup)
        if axis is None:
            return None
        kind = "pinned-pinned"
    P = -float(np.dot(F, axis))
    if not P > 0 or np.linalg.norm(F + P * axis) > 1e-9 * P or np.max(np.abs(quat.d3(base) - axis)) > 1e-9:
        return None
    return kind, P, axis


CRITICAL = {"clamped-free": np.pi**2 / 4, "pinned-pinned": np.pi**2, "clamped-clamped": 4 * np.pi**2}
# sin(theta/2) = k sn(lambda s + c, m): lambda L in quarter periods K(m), and c
_PERIODS = {"clamped-free": (1, 0), "pinned-pinned": (2, 1), "clamped-clamped": (4, 0)}


def buckled_column(sup: Supports, s: np.ndarray, base: np.ndarray, uhat_mid: np.ndarray, K_mid: np.ndarray,
                   bend_direction: np.ndarray | None = None) -> tuple[np.ndarray, dict] | None:
    """The first buckled mode of a column above its critical load, or None: the tangent angle
    of the inflectional elastica, sin(theta/2) = k sn(lambda s + c, m) (THEORY.md references):
    clamped-free lambda L = K(m), c = 0, alpha = P L^2/K = K(m)^2; pinned-pinned lambda L =
    2 K(m), c = K(m), alpha = 4 K(m)^2; clamped-clamped lambda L = 4 K(m), c = 0, alpha =
    16 K(m)^2 (a whole period: theta = 0 at both clamps and no sideways offset). It bends
    in the plane of the weaker bending stiffness
    (or toward ``bend_direction``): from the straight column, which is a critical point with a
    zero gradient, Ipopt would stay on the unstable straight state, and from a rod hanging
    along the load it finds the tension state: neither is the column that was meant."""
    found = column_load(sup, base, uhat_mid)
    if found is None:
        return None
    kind, P, axis = found
    L = sup.length
    # bending about d1 (the tangent turns toward d2) or about d2 (toward d1, also when isotropic)
    weak = 0 if np.mean(K_mid[:, 0]) < np.mean(K_mid[:, 1]) else 1
    Kb = float(np.mean(K_mid[:, weak]))
    alpha = P / Kb * L * L
    if not alpha > CRITICAL[kind] * (1 + 1e-6):
        return None
    from scipy.optimize import brentq  # only for a column above its critical load (the import costs 0.1-0.5 s)
    from scipy.special import ellipj, ellipk

    quarters, shift = _PERIODS[kind]
    target = np.sqrt(alpha) / quarters  # K(m)
    if target >= ellipk(1 - 1e-15):
        return None  # beyond the elastica's reach in double precision: the straight guess
    m = brentq(lambda m: ellipk(m) - target, 0.0, 1 - 1e-15, xtol=1e-15)
    Km = ellipk(m)
    t = s / L
    sn = ellipj(quarters * Km * t + shift * Km, m)[0]
    theta = 2 * np.arcsin(np.clip(np.sqrt(m) * sn, -1.0, 1.0))
    d = quat.directors(base[0])
    bend = _perpendicular(axis, bend_direction if bend_direction is not None else d[:, 1 - weak])
    rot_axis = np.cross(axis, bend)
    q = _exp_left(theta[:, None] * rot_axis, base)
    info = {"bent": True, "buckled": kind, "load_parameter": alpha, "critical": CRITICAL[kind],
            "amplitude": float(2 * np.arcsin(np.sqrt(m)))}
    return q, info


def _enforce_clamps(sup: Supports, q: np.ndarray) -> np.ndarray:
    q = np.array(q)
    if sup.start_clamp is not None:
        q[0] = sup.start_clamp
    if sup.end_clamp is not None:
        q[-1] = sup.end_clamp
    return q


def interpolated_guess(sup: Supports, s_from: np.ndarray, q_from: np.ndarray, mesh: Mesh, *,
                       cubic: bool = False) -> tuple[np.ndarray, list[str]]:
    """A solution on another mesh carried over to this one (sign continuity kept), onto the
    clamps (see :func:`rodopt.variational.guess.onto_clamps`); returns (q at the nodes, notes).
    ``cubic``: interpolated by the cubic spline (``cubic_spline``) in place of piecewise linearly
    (mesh sequencing's prolongation from a converged coarse solution)."""
    L = sup.length
    s_scaled = s_from * (L / s_from[-1])
    q = _interpolate_path(s_scaled, q_from, mesh.nodes, cubic=cubic)
    return onto_clamps(sup, mesh.nodes, q)


def onto_clamps(sup: Supports, s: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """A guess (not the default one) made to meet the literal clamps without a phase slip;
    returns (q at the nodes s, notes saying what was changed).

    The literal clamp is the boundary condition (a and a + 2 pi are different problems), so
    the guess is continued to it, never the clamp to the guess. Neighbouring nodes more than
    a half turn apart on S^3 (q_k.q_k+1 < 0: an element that would absorb a turn, as an
    earlier phase-slipped solution has) are unwound by making the signs continuous; a guess
    whose sign at the start is the other one is negated (the same frames). Where both ends
    are clamped and the guess then ends on the other sheet, q(L).Q < 0 (a warm start for a
    + 2 pi from the solution for a, or a guess file for the other sign), overwriting the last
    node would put a whole turn into the last element; instead a full turn of twist about d3,
    q(s) exp(+-pi s/L e3) (the centre line unchanged), is spread along the rod, with the sign
    that keeps the guess nearer the literal interpolation of the clamps' rotation vectors."""
    q = np.array(q, dtype=float)
    notes: list[str] = []
    slips = np.flatnonzero(np.sum(q[1:] * q[:-1], -1) < 0)
    if len(slips):
        q = quat.make_continuous(q)
        where = ", ".join(str(int(k)) for k in slips[:5]) + (", ..." if len(slips) > 5 else "")
        notes.append(f"the guess turns more than half a turn on S^3 (q_k.q_k+1 < 0, a phase slip) in element(s) "
                     f"{where}: its signs were made continuous")
    if sup.start_clamp is not None and np.dot(q[0], sup.start_clamp) < 0:
        q = -q
    elif sup.start_clamp is None and sup.end_clamp is not None and np.dot(q[-1], sup.end_clamp) < 0:
        q = -q
    if sup.start_clamp is not None and sup.end_clamp is not None and np.dot(q[-1], sup.end_clamp) < 0:
        t = (s - s[0]) / (s[-1] - s[0])
        literal = base_path(sup, s, np.zeros((len(s) - 1, 3)))  # both clamped: the rotation vectors interpolated
        best = None
        for sign in (1.0, -1.0):
            spin = np.stack([np.zeros_like(t), np.zeros_like(t), sign * np.sin(np.pi * t), np.cos(np.pi * t)], -1)
            cand = quat.multiply(q, spin)
            closeness = float(np.sum(cand * literal))
            if best is None or closeness > best[0]:
                best = (closeness, sign, cand)
        q = best[2]
        notes.append("the guess ends on the other sheet from the end clamp (q(L).Q < 0: the same frame, a turn "
                     f"apart); the clamp is the boundary condition, so the guess was continued by a full turn of "
                     f"twist ({'+' if best[1] > 0 else '-'}2 pi about d3, spread along the rod) instead of its "
                     "last node being overwritten")
    return _enforce_clamps(sup, q), notes
