"""What a picture shows besides the rod: how each end is held, and what acts on it there.

The external force on the rod at s = L is n(L) and at s = 0 it is -n(0); the external couple
is m(L) at s = L and -m(0) at s = 0 (n, m: the force and moment of the s+ side on the s- side,
7.127-7.128). These hold whatever the supports are, so a bare solution.npz gets its arrows
right too; only the kind of each end (clamped, pinned, ...) needs the scene. Loads along the
rod come from the scene: an arrow at each point load, and a row of arrows along each loaded
range of a distributed load (force per length, on their own scale), labelled once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium

if TYPE_CHECKING:
    from ..scene.schema import Scene

# A load below this share of its natural unit (K/L^2 for forces, K/L for couples) is the
# round-off of a zero (a free end's n, a moment-free end's m) and is not drawn.
NEGLIGIBLE = 1e-7


@dataclass(frozen=True)
class EndMark:
    """How one end is held, for its mark: where it is, its kind (clamped, pinned, guided, free,
    unknown), the rod's frame there, the outward tangent and the axes a guided end slides along."""
    where: str  # "start" (s = 0) or "end" (s = L)
    point: np.ndarray
    kind: str  # clamped, pinned (position held), guided (some components held), free, unknown
    frame: np.ndarray  # 3x3, columns d1, d2, d3 of the rod at this end
    outward: np.ndarray  # unit tangent pointing out of the rod: -d3 at s = 0, d3 at s = L
    free_axes: tuple[int, ...] = ()  # position components a guided end may slide along


@dataclass(frozen=True)
class Load:
    """An arrow's load: a force or couple at an end, or a point force or force per length
    along the rod (fixed frame), whether a load or a support provides it, the outward tangent
    at an end, and whether the arrow carries its row's label."""
    where: str
    point: np.ndarray
    vector: np.ndarray  # fixed frame
    kind: str  # "force", "moment" or "distributed" (a force per length)
    source: str  # "load", "reaction", "load+reaction", or "" when the scene is unknown
    outward: np.ndarray
    labelled: bool = True  # one arrow of a row along the rod carries the row's label

    @property
    def magnitude(self) -> float:
        """The load's magnitude |vector|."""
        return float(np.linalg.norm(self.vector))

    @property
    def label(self) -> str:
        """F a load, R a reaction, F+R both (a partly held end), M a couple; F where unknown."""
        if self.kind == "moment":
            symbol = "M"
        elif self.kind == "distributed":
            return f"f = {self.magnitude:.3g} /length"
        else:
            symbol = {"reaction": "R", "load+reaction": "F+R"}.get(self.source, "F")
        return f"{symbol} = {self.magnitude:.3g}"


def mean_stiffness(eq: Equilibrium, scene: Scene | None = None) -> float:
    """The rod's mean stiffness (over s and the three K_i): the scale that tells a load from the
    round-off of a zero. From the scene, else from the saved element stiffnesses, else 1."""
    if scene is not None:
        return float(np.mean(scene.rod.stiffness.sample(np.asarray(eq.s))))
    K = eq.extras.get("K_mid")
    return float(np.mean(K)) if isinstance(K, np.ndarray) and K.size else 1.0


def _length(eq: Equilibrium) -> float:
    return float(eq.s[-1] - eq.s[0]) or 1.0


def end_marks(eq: Equilibrium, scene: Scene | None = None) -> list[EndMark]:
    """The marks of both ends (start first): their kinds from the scene's supports, 'unknown'
    without a scene."""
    D = eq.directors
    marks = []
    for where, k, sign in (("start", 0, -1.0), ("end", -1, 1.0)):
        kind, free = "unknown", ()
        if scene is not None:
            end = getattr(scene.ends, where)
            held = end.held
            free = tuple(j for j in range(3) if not held[j])
            if end.clamped:
                kind = "clamped"
            elif all(held):
                kind = "pinned"
            elif any(held):
                kind = "guided"
            else:
                kind = "free"
            if all(held) or not any(held):
                free = ()  # rails only where some components are held and others are not
        marks.append(EndMark(where, np.asarray(eq.r[k], float), kind, D[k], sign * D[k][:, 2], free))
    return marks


def _source(end, kind: str, vector: np.ndarray, negligible: float) -> str:
    """Whether the supports (held components: a reaction) or the loads (free components with a
    dead force) apply this force; a couple acts only where the frame is clamped (a reaction)."""
    if end is None:
        return ""
    if kind == "moment":
        return "reaction"
    held = np.array(end.held)
    reaction = np.linalg.norm(vector[held]) > negligible
    load = np.linalg.norm(vector[~held]) > negligible
    return "load+reaction" if reaction and load else "reaction" if reaction else "load"


def end_loads(eq: Equilibrium, scene: Scene | None = None) -> list[Load]:
    """The force and couple the supports and loads apply at each end, where they are not zero."""
    K, L = mean_stiffness(eq, scene), _length(eq)
    D = eq.directors
    M = eq.moment_fixed
    out = []
    for where, k, sign in (("start", 0, -1.0), ("end", -1, 1.0)):
        end = None if scene is None else getattr(scene.ends, where)
        for kind, vector, unit in (("force", sign * eq.n_along[k], K / L**2), ("moment", sign * M[k], K / L)):
            if np.linalg.norm(vector) > NEGLIGIBLE * unit:
                source = _source(end, kind, vector, NEGLIGIBLE * unit)
                out.append(Load(where, np.asarray(eq.r[k], float), np.asarray(vector, float), kind, source, sign * D[k][:, 2]))
    return out


ROW = 12  # arrows along a distributed load that covers the whole rod


def _at(eq: Equilibrium, s: float) -> np.ndarray:
    return np.array([np.interp(s, eq.s, eq.r[:, i]) for i in range(3)])


def along_loads(eq: Equilibrium, scene: Scene | None = None) -> list[Load]:
    """Arrows of the loads along the rod (none without a scene): the point forces, and for each
    loaded range of a distributed load a row of force-per-length arrows, the largest labelled.
    An arrow along the rod points at it (its tip at the rod)."""
    if scene is None:
        return []
    from ..scene.loads import load_model

    model = load_model(scene)
    L = _length(eq)
    out = []
    for piece in model.pieces:
        a, b = float(piece.knots[0]), float(piece.knots[-1])
        count = max(2, int(round(ROW * (b - a) / L)))
        s = a + (np.arange(count) + 0.5) * (b - a) / count
        f = piece.density(s)  # this load's own f: the sum would draw an overlap once per row
        size = np.linalg.norm(f, axis=1)
        biggest = int(np.argmax(size))
        for j in np.nonzero(size > 0)[0]:
            out.append(Load(f"s = {s[j]:.4g}", _at(eq, s[j]), f[j], "distributed", "load", -f[j] / size[j], j == biggest))
    for sp, P in zip(model.point_s, model.point_forces):
        if np.any(P):
            out.append(Load(f"s = {sp:.4g}", _at(eq, sp), P, "force", "load", -P / np.linalg.norm(P)))
    return out


def loads_of(eq: Equilibrium, scene: Scene | None = None) -> list[Load]:
    """Everything drawn as an arrow: the ends' forces and couples, then the loads along the rod."""
    return end_loads(eq, scene) + along_loads(eq, scene)
