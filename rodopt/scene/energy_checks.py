"""``rod.energy`` checked before any solve: the text, its names, (7.148), strict convexity.

W must be a function of the strain deviation w = u - u^ with its minimum at w = 0, dW/dw(0) = 0
(7.148: an unstressed rod; prestrain belongs in ``rod.intrinsic_strains``), and strictly convex,
or the conjugate moments v = dW/dw (7.149) do not determine the strains (7.150) and neither
formulation is well posed. Convexity is checked where the scene can take the rod: on a box
|w_i| <= rho of strains, rho from the scene's own scales (a full turn over the length, the end
rotations, the end loads), at w = 0 and on a 13^3 grid, at the table points and piece
midpoints in s, with the exact Hessian (rodopt.scene.energy.jets). Nothing here builds a solver.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from . import energy as expr
from .errors import SceneError
from .schema import Scene

GRID = 13  # points per axis of the strain box
FLAT = 1e-8  # an eigenvalue below FLAT * K_max is no longer strictly convex in double precision
PRESTRESS = 1e-9  # |dW/dw(0)| above PRESTRESS * K_max * rho is a prestress


def strain_radius(scene: Scene) -> float:
    """rho: the half-width of the box of strain deviations the scene can reach. A full turn
    over the length, the literal end rotations, and what the end loads bend: F L/K across the
    rod, sqrt(F/K) in the boundary layer of a strong tension (the smaller); doubled, plus twice
    the unstressed strains (straightening them)."""
    rod, L = scene.rod, scene.rod.length
    angles = [np.linalg.norm(e.rotation.rotation_vector) for e in (scene.ends.start, scene.ends.end) if e.clamped]
    K = rod.stiffness
    Kmin = float(np.min(np.asarray([K.constant] if K.constant is not None else K.values, float)))
    F = max(float(np.linalg.norm(e.dead_force)) for e in (scene.ends.start, scene.ends.end))
    load = min(F * L / Kmin, 2 * math.sqrt(F / Kmin)) * L
    u = rod.intrinsic_strains
    uhat = float(np.max(np.abs(np.asarray([u.constant] if u.constant is not None else u.values, float))))
    return 2 * max(2 * math.pi, max(angles, default=0.0), load) / L + 2 * uhat


def _samples(scene: Scene) -> np.ndarray:
    """The s where W is checked: one point where nothing depends on s, else both sides of every
    table point and each piece's midpoint."""
    rod = scene.rod
    if rod.uniform:
        return np.array([0.0])
    L = rod.length
    pts = np.unique(np.r_[0.0, L, rod.stiffness.breakpoints(), rod.intrinsic_strains.breakpoints()])
    eps = 1e-9 * L
    out = [pts[0], pts[-1]]
    for a, b in zip(pts[:-1], pts[1:]):
        if b > a:
            out += [a + eps, 0.5 * (a + b), b - eps]
    return np.unique(np.clip(out, 0.0, L))


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in np.ravel(v)) + ")"


@lru_cache(maxsize=64)
def _verdict(text: str, names: tuple, values: tuple, s: tuple, K: tuple, rho: float) -> tuple[str, str] | None:
    """(key, message) of the first failure, or None."""
    tree = expr.parse(text, names)
    s = np.asarray(s)
    K = np.asarray(K).reshape(-1, 3)
    params = dict(zip(names, values))
    Kmax = float(np.max(K))

    def env(idx):
        return {"K1": K[idx, 0], "K2": K[idx, 1], "K3": K[idx, 2], "s": s[idx], **params}

    at = np.arange(len(s))
    W0, g0, H0 = expr.jets(tree, np.zeros((len(s), 3)), env(at))
    where = "rod.energy.expression"
    bad = ~(np.isfinite(W0) & np.all(np.isfinite(g0), -1) & np.all(np.isfinite(H0), (-1, -2)))
    if np.any(bad):
        i = int(np.argmax(bad))
        return where, f"W or its derivatives are not finite at w = 0, s = {s[i]:.6g} (an overflow, or a log or sqrt of zero or less)"
    big = np.max(np.abs(g0), -1)
    if np.any(big > PRESTRESS * Kmax * rho):
        i = int(np.argmax(big))
        return where, (f"dW/dw(0) = {_fmt(g0[i])} at s = {s[i]:.6g}, not 0: W must be smallest at w = u - u^ = 0, "
                       "the unstressed rod (7.148); put the unstressed curvature and twist into rod.intrinsic_strains")
    eig0 = np.linalg.eigvalsh(H0)
    if np.any(eig0[:, 0] <= FLAT * Kmax):
        i = int(np.argmin(eig0[:, 0]))
        return where, (f"not strictly convex at w = 0 (s = {s[i]:.6g}): the Hessian of W has eigenvalues {_fmt(eig0[i])}; "
                       "W must grow in every strain w1, w2, w3")
    axis = np.linspace(-rho, rho, GRID)
    box = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    for i in range(len(s)):
        W, g, H = expr.jets(tree, box, env(np.full(len(box), i)))
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(W) & np.all(np.isfinite(g), -1) & np.all(np.isfinite(H), (-1, -2))
            if not np.all(finite):
                j = int(np.argmin(finite))
                return where, (f"W or its derivatives are not finite at w = {_fmt(box[j])}, s = {s[i]:.6g} (checked on "
                               f"|w_i| <= {rho:.4g}, the strains this scene can reach): an overflow, or a log or sqrt "
                               "of a negative number")
            low = np.linalg.eigvalsh(H)[:, 0]
        if np.any(low <= FLAT * Kmax):
            j = int(np.argmin(low))
            return where, (f"not strictly convex: the Hessian of W has the eigenvalue {low[j]:.4g} at w = {_fmt(box[j])}, "
                           f"s = {s[i]:.6g} (checked on |w_i| <= {rho:.4g}, the strains this scene can reach); the "
                           "moments would not determine the strains (7.150)")
    return None


def check_energy(scene: Scene) -> None:
    """Raise SceneError (one line naming the key) if ``rod.energy`` is not an admissible W."""
    rod = scene.rod
    energy = rod.energy
    for name in energy.parameters:
        try:
            expr.check_parameter_name(name)
        except expr.ExpressionError as e:
            raise SceneError(f"rod.energy.parameters.{name}", str(e)) from None
    try:
        energy.tree
    except expr.ExpressionError as e:
        raise SceneError("rod.energy.expression", str(e)) from None
    if not expr.names_in(energy.tree) & set(expr.STRAINS):
        raise SceneError("rod.energy.expression", "W does not depend on the strains w1, w2, w3")
    if rod.stiffness.coupled:
        raise SceneError("rod.energy", "with an energy expression, rod.stiffness gives K1, K2, K3 (its diagonal) only: "
                                       "write the coupling into the expression and give the stiffness as [K1, K2, K3]")
    s = _samples(scene)
    K = rod.stiffness.sample(s)
    found = _verdict(energy.expression, tuple(energy.parameters), tuple(energy.parameters.values()), tuple(s),
                     tuple(K.ravel()), strain_radius(scene))
    if found is not None:
        raise SceneError(*found)
