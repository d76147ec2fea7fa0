"""What happens at the ends: how far the tip moved and turned from the unstressed shape, and
what the supports exert on the rod."""

from __future__ import annotations

import math

import numpy as np

from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Scene
from ..scene.supports import AXES
from .errors import DoesNotApply


def unstressed_tip(scene: Scene, r0: np.ndarray, q0: np.ndarray, *, backwards: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Position and frame at the far end of the unstressed rod, r' = d3(q), q' = ½ Σ û_i B_i q
    (7.134 with u = û), placed at s = 0 with (r0, q0), or at s = L and integrated back to
    s = 0 with ``backwards``: in closed form for constant û, by DOP853 between the breakpoints
    of a table."""
    rod = scene.rod
    L = rod.length
    uh = rod.intrinsic_strains
    if uh.constant is not None:
        # constant û: the frame turns at the constant body rate, R(s) = R(0) exp(s [û]x) (a helix)
        from scipy.linalg import expm

        from ..references import helix_frames

        W = np.array([[0, -uh.constant[2], uh.constant[1]], [uh.constant[2], 0, -uh.constant[0]],
                      [-uh.constant[1], uh.constant[0], 0]])
        R_clamp = quat.directors(np.asarray(q0, float))
        R_start = R_clamp @ expm(-L * W) if backwards else R_clamp
        tip = helix_frames(np.array([L]), np.asarray(uh.constant, float), R_start)
        if backwards:
            return r0 - tip["r"][0], quat.from_matrix(R_start)
        return r0 + tip["r"][0], quat.from_matrix(tip["R"][0])

    def rhs(s, y):
        q = y[3:]
        u = uh.sample(np.array([s]))[0]
        return np.r_[quat.d3(q), 0.5 * np.einsum("i,ijk,k->j", u, quat.B, q)]

    from scipy.integrate import solve_ivp  # here, not at import: it costs `import rodopt` 0.1-0.3 s

    # integrate piece by piece between the table's breakpoints, where û is smooth
    pts = np.unique(np.r_[0.0, uh.breakpoints(), L])
    pts = pts[(pts >= 0) & (pts <= L)]
    if backwards:
        pts = pts[::-1]
    y = np.r_[r0, q0]
    for a, b in zip(pts[:-1], pts[1:]):
        if a == b:
            continue
        inner = a + 1e-14 * (b - a), b - 1e-14 * (b - a)  # stay inside the piece at a jump
        sol = solve_ivp(rhs, inner, y, method="DOP853", rtol=1e-12, atol=1e-14 * max(1.0, L))
        y = sol.y[:, -1]
    return y[:3], y[3:] / np.linalg.norm(y[3:])


def _imposed(tip) -> str:
    """Where the tip's support holds it, the values are what the support imposes: say so."""
    if tip.clamped:
        return " (the tip is clamped too: the values are what its clamp imposes)"
    held = "".join(a for a, h in zip(AXES, tip.held) if h)
    return f" (the tip's position {held} is held: those components are what its support imposes)" if held else ""


def _placed(scene: Scene, eq: Equilibrium) -> tuple[str, int, np.ndarray, np.ndarray, str]:
    """(tip name, tip node, reference tip position, reference tip frame, wording)."""
    start, end = scene.ends.start, scene.ends.end
    if start.clamped:
        r, q = unstressed_tip(scene, eq.r[0], np.asarray(start.rotation.quaternion))
        return "end", -1, r, q, ("the unstressed shape clamped at s = 0 (position r(0), frame of ends.start.rotation)"
                                 + _imposed(end))
    if end.clamped:
        r, q = unstressed_tip(scene, eq.r[-1], np.asarray(end.rotation.quaternion), backwards=True)
        return "start", 0, r, q, ("the unstressed shape clamped at s = L (position r(L), frame of ends.end.rotation)"
                                  + _imposed(start))
    raise DoesNotApply("no end is clamped, so the unstressed shape has no place and direction to start from")


def tip_displacement(scene: Scene, eq: Equilibrium) -> dict:
    """r(tip) - r_unstressed(tip), the unstressed shape placed at the clamped end."""
    tip, k, r_ref, _, wording = _placed(scene, eq)
    d = eq.r[k] - r_ref
    return {"value": d, "magnitude": float(np.linalg.norm(d)), "tip": tip, "reference": wording}


def tip_rotation(scene: Scene, eq: Equilibrium) -> dict:
    """The rotation taking the unstressed tip frame to the deformed one (fixed-frame axis,
    angle in [0, π]: a frame, not a literal angle; the twist angle counts turns)."""
    tip, k, _, q_ref, wording = _placed(scene, eq)
    q = eq.q[k] / np.linalg.norm(eq.q[k])
    p = quat.multiply(q, quat.conjugate(q_ref))  # R(q) R(q_ref)^T, fixed frame
    if p[3] < 0:
        p = -p
    v = np.linalg.norm(p[:3])
    angle = 2 * math.atan2(v, p[3])
    axis = p[:3] / v if v > 1e-15 else None
    return {"angle": angle, "angle_deg": math.degrees(angle), "axis": axis, "tip": tip, "reference": wording}


def end_forces(eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
    """n(0) and n(L)."""
    n = eq.n_along
    return n[0], n[-1]


def reactions(scene: Scene, eq: Equilibrium) -> dict:
    """What each held end's support exerts on the rod: the force in the held position
    components (the dead load on the free ones is not a reaction) and the clamp's couple
    about the end point. On the rod at s = 0 act -n(0) and -m(0), at s = L n(L) and m(L)."""
    n0, nL = end_forces(eq)
    m = eq.moment_fixed
    out = {}
    for name, end, force, moment in (("start", scene.ends.start, -n0, -m[0]), ("end", scene.ends.end, nL, m[-1])):
        held = np.asarray(end.held, bool)
        if not held.any() and not end.clamped:
            continue
        holds = ([f"position {''.join(a for a, h in zip(AXES, held) if h)}"] if held.any() else []) + \
                (["rotation (clamped)"] if end.clamped else [])
        out[name] = {"force": np.where(held, force, 0.0) + 0.0, "moment": (moment if end.clamped else np.zeros(3)) + 0.0,
                     "holds": ", ".join(holds)}
    if not out:
        raise DoesNotApply("no end is held")
    return out
