"""Loads along the rod: the ``loads:`` section of a scene and the numbers both formulations read.

Dead loads in the fixed frame (they do not turn with the rod):
  - ``distributed``: a force per unit length f(s), constant or a piecewise-linear table in s
    (as the stiffness is), over the whole rod or over ``from <= s <= to``;
  - ``point``: forces P_j at interior points 0 < s_j < L;
  - ``gravity``: the shorthand f = w e for a weight per length w along the unit direction e.

``LoadModel`` holds their sum as numbers: f(s), its exact integrals over any interval (f is
piecewise linear, so every integral below is closed form), the point forces, and
``force_along``: n(s) from n(0) by the balance n' = -f, n(s_j+) = n(s_j-) - P_j
(THEORY.md, loads along the rod). Pure numpy; no solver here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field, field_validator

from .schema import Field3, Frozen, MaterialField, Real, Vec3

if TYPE_CHECKING:
    from .schema import Scene
    from .supports import Supports


class DistributedLoad(Frozen):
    """A dead force per unit length on [from, to] (default the whole rod)."""

    force_per_length: MaterialField
    from_: Real | None = Field(None, alias="from", description="start of the loaded range (default 0)")
    to: Real | None = Field(None, description="end of the loaded range (default the rod's length)")


class PointLoad(Frozen):
    """A dead force at an interior point 0 < s < L."""

    s: Real
    force: Vec3


class Gravity(Frozen):
    """Self-weight: f = weight_per_length * direction / |direction| along the whole rod."""

    weight_per_length: Real = Field(ge=0)
    direction: Vec3 = (0.0, 0.0, -1.0)

    @field_validator("direction")
    @classmethod
    def _direction(cls, v):
        if not np.linalg.norm(v) > 0:
            raise ValueError("must not be the zero vector")
        return v

    @property
    def force_per_length(self) -> np.ndarray:
        """The self-weight f = w e / |e| per unit length, fixed frame."""
        d = np.asarray(self.direction, float)
        return self.weight_per_length * d / np.linalg.norm(d)


class Loads(Frozen):
    distributed: tuple[DistributedLoad, ...] = ()
    point: tuple[PointLoad, ...] = ()
    gravity: Gravity | None = None

    @property
    def given(self) -> bool:
        """True where the scene has any load along the rod (distributed, point or gravity)."""
        return bool(self.distributed or self.point or self.gravity is not None)


# -- validation that needs the rod's length -------------------------------------------------


def check_loads(loads: Loads, length: float) -> list[tuple[str, str]]:
    """(key path, message) of the first thing wrong with the loads on a rod of this length."""
    L = length
    tol = 1e-12 * L
    for i, d in enumerate(loads.distributed):
        key = f"loads.distributed[{i}]"
        a = 0.0 if d.from_ is None else d.from_
        b = L if d.to is None else d.to
        if d.from_ is not None and not 0 <= d.from_ < L:
            return [(f"{key}.from", f"must lie in [0, length = {L:g}), got {d.from_:g}")]
        if d.to is not None and not 0 < d.to <= L:
            return [(f"{key}.to", f"must lie in (0, length = {L:g}], got {d.to:g}")]
        if not a < b:
            return [(f"{key}.to", f"the range needs from < to, got from {a:g}, to {b:g}")]
        f = d.force_per_length
        if f.constant is None:
            s = np.asarray(f.s)
            if abs(s[0] - a) > tol or abs(s[-1] - b) > tol:
                return [(f"{key}.force_per_length.s",
                         f"the table must run over the loaded range {a:g} to {b:g}, got {s[0]:g} to {s[-1]:g}")]
    for i, p in enumerate(loads.point):
        if not 0 < p.s < L:
            return [(f"loads.point[{i}].s", f"a point load must lie inside the rod, 0 < s < length = {L:g}, got {p.s:g}")]
    return []


# -- the numbers ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Piece:
    """f(s) = the linear interpolation of ``values`` at ``knots`` on [knots[0], knots[-1]], 0 outside."""

    knots: np.ndarray  # (k,), non-decreasing; a repeated knot is a jump
    values: np.ndarray  # (k, 3)

    def density(self, s: np.ndarray, side: str = "right") -> np.ndarray:
        """This piece's f(s), (len(s), 3); at a jump the right (or left) limit."""
        s = np.atleast_1d(np.asarray(s, float))
        t, v = self.knots, self.values
        if side == "right":
            inside = (s >= t[0]) & (s < t[-1])
            idx = np.searchsorted(t, s, side="right") - 1
        else:
            inside = (s > t[0]) & (s <= t[-1])
            idx = np.searchsorted(t, s, side="left") - 1
        idx = np.clip(idx, 0, len(t) - 2)
        t0, t1 = t[idx], t[idx + 1]
        span = np.where(t1 > t0, t1 - t0, 1.0)
        x = np.clip((s - t0) / span, 0.0, 1.0)[:, None]
        return np.where(inside[:, None], (1 - x) * v[idx] + x * v[idx + 1], 0.0)


def _piece(field3: Field3, a: float, b: float) -> Piece:
    if field3.constant is not None:
        c = np.asarray(field3.constant, float)
        return Piece(np.array([a, b]), np.vstack([c, c]))
    return Piece(np.asarray(field3.s, float), np.asarray(field3.values, float))


@dataclass(frozen=True)
class LoadModel:
    """The scene's loads as numbers on [0, L]."""

    length: float
    pieces: tuple[Piece, ...] = ()
    point_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (P,), sorted
    point_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (P, 3)

    # -- what there is ------------------------------------------------------------------
    @property
    def active(self) -> bool:
        """Some load along the rod is not zero."""
        return bool(np.any(self.point_forces) or any(np.any(p.values) for p in self.pieces))

    @property
    def uniform(self) -> bool:
        """f is one constant over the whole rod (zero included) and there are no point forces:
        then H is an integral for a uniform rod (THEORY.md)."""
        if np.any(self.point_forces):
            return False
        pts = np.unique(np.r_[0.0, self.breakpoints(), self.length])
        f = np.vstack([self.density(pts[:-1], side="right"), self.density(pts[1:], side="left")])
        return bool(np.all(f == f[0]))

    def directions(self) -> np.ndarray:
        """Every nonzero load vector that acts somewhere (k, 3): the rigid motions that leave the
        load potential invariant are the rotations about axes parallel to all of them."""
        vs = [v for p in self.pieces for v in p.values] + list(self.point_forces)
        vs = [np.asarray(v, float) for v in vs if np.any(v)]
        return np.array(vs) if vs else np.zeros((0, 3))

    def breakpoints(self) -> np.ndarray:
        """The s in (0, L) where f changes slope or jumps, and the point-load positions."""
        pts = np.concatenate([p.knots for p in self.pieces] + [self.point_s])
        L = self.length
        return np.unique(pts[(pts > 1e-12 * L) & (pts < L * (1 - 1e-12))])

    def mesh_points(self) -> np.ndarray:
        """The s in (0, L) that must be nodes of a mesh: point loads and the ends of ranges."""
        ends = [p.knots[[0, -1]] for p in self.pieces]
        pts = np.concatenate(ends + [self.point_s])
        L = self.length
        return np.unique(pts[(pts > 1e-12 * L) & (pts < L * (1 - 1e-12))])

    # -- f and its integrals ------------------------------------------------------------
    def density(self, s: np.ndarray, side: str = "right") -> np.ndarray:
        """f(s), (len(s), 3); at a jump the right (or left) limit."""
        s = np.atleast_1d(np.asarray(s, float))
        return sum((p.density(s, side) for p in self.pieces), np.zeros((len(s), 3)))

    def _moments(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C, D) with C(s) = int_0^s f and D(s) = int_0^s sigma f(sigma), exactly, (len(s), 3) each."""
        s = np.atleast_1d(np.asarray(s, float))
        C = np.zeros((len(s), 3))
        D = np.zeros((len(s), 3))
        for p in self.pieces:
            for a, b, va, vb in zip(p.knots[:-1], p.knots[1:], p.values[:-1], p.values[1:]):
                if b <= a:
                    continue
                x = (np.clip(s, a, b) - a)[:, None]
                k = (vb - va) / (b - a)
                C += va * x + k * x**2 / 2
                D += a * va * x + (a * k + va) * x**2 / 2 + k * x**3 / 3
        return C, D

    def cumulative(self, s: np.ndarray) -> np.ndarray:
        """int_0^s f, (len(s), 3)."""
        return self._moments(s)[0]

    def element_integrals(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per element [s_j, s_j+1]: F_j = int f ds and G_j = int f t ds with t = (s - s_j)/h_j,
        the share of F_j that acts at s_j+1 when r is linear on the element. (N, 3) each, exact."""
        if not self.pieces:  # no f: zeros, as the differences below make them (+0.0 on any mesh)
            return np.zeros((len(nodes) - 1, 3)), np.zeros((len(nodes) - 1, 3))
        C, D = self._moments(nodes)
        a, h = nodes[:-1, None], np.diff(nodes)[:, None]
        F = np.diff(C, axis=0)
        G = (np.diff(D, axis=0) - a * F) / h
        return F, G

    def total(self) -> np.ndarray:
        """int_0^L f + sum_j P_j: everything the loads along the rod apply."""
        return self.cumulative(np.array([self.length]))[0] + self.point_forces.sum(0)

    def points_before(self, s: np.ndarray, *, inclusive: bool) -> np.ndarray:
        """sum of P_j with s_j < s (s_j <= s when inclusive), (len(s), 3)."""
        s = np.atleast_1d(np.asarray(s, float))
        if not len(self.point_s):
            return np.zeros((len(s), 3))
        count = np.searchsorted(self.point_s, s, side="right" if inclusive else "left")
        cum = np.vstack([np.zeros(3), np.cumsum(self.point_forces, 0)])
        return cum[count]

    def _along(self, s: np.ndarray, r: np.ndarray, tangent: np.ndarray, product) -> np.ndarray:
        """int_0^s_k product(f, r) ds + sum_{s_p < s_k} product(P_p, r(s_p)) at each sample s_k:
        Simpson on every sample interval with r at its midpoint from the cubic Hermite
        interpolant (r' = tangent), O(h^4) in the spacing where f is smooth between samples."""
        s = np.asarray(s, float)
        a, b = s[:-1], s[1:]
        h = (b - a)[:, None]
        r_mid = 0.5 * (r[:-1] + r[1:]) + h / 8 * (tangent[:-1] - tangent[1:])
        fa, fm, fb = self.density(a, "right"), self.density(0.5 * (a + b)), self.density(b, "left")
        pieces = h / 6 * (product(fa, r[:-1]) + 4 * product(fm, r_mid) + product(fb, r[1:]))
        out = np.concatenate([np.zeros((1,) + pieces.shape[1:]), np.cumsum(pieces, 0)])
        for sp, P in zip(self.point_s, self.point_forces):
            at = np.array([np.interp(sp, s, r[:, i]) for i in range(3)])
            out[s > sp] += product(P[None, :], at[None, :])[0]
        return out

    def work_along(self, s: np.ndarray, r: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """int_0^s f.r + sum_{s_p < s} P.r(s_p) along a sampled solution (len(s),): the load
        potential is -work_along(...)[-1], and (nu.q + 2 r.n)' = -2 r.f (rodopt.hamiltonian.loads)."""
        return self._along(s, r, tangent, lambda f, x: np.sum(f * x, -1, keepdims=True))[:, 0]

    def torque_along(self, s: np.ndarray, r: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """int_0^s r x f + sum_{s_p < s} r(s_p) x P along a sampled solution (len(s), 3):
        (mbar + r x n)' = -r x f."""
        return self._along(s, r, tangent, lambda f, x: np.cross(x, f))

    def force_along(self, n0: np.ndarray, s: np.ndarray, side: str = "left") -> np.ndarray:
        """n(s) from n(0) by n' = -f and the jumps n(s_j+) = n(s_j-) - P_j; at a point load the
        left limit (``side="left"``, the state at the end of the interval before it) or the right."""
        return np.asarray(n0, float) - self.cumulative(s) - self.points_before(s, inclusive=side == "right")


def gauge_along(model: LoadModel, s: np.ndarray, r: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """nu.q + 2 r.n along a solution whose gauge is 0 at s = 0: -2 (int_0^s r.f + sum_{s_p < s}
    r(s_p).P), the balance of the gauge integral (7.162) under loads (rodopt.hamiltonian.loads);
    0 without them. Both formulations give their nu in this gauge."""
    return -2 * model.work_along(s, r, tangent) if model.active else np.zeros(len(s))


def start_force(sup: Supports, model: LoadModel) -> np.ndarray:
    """n(0) where the loads set it, NaN at the chord components (held at both ends, where it is a
    reaction): n(0) = F(L) + everything along the rod where the end is free (n = F(L) at s = L),
    -F(0) where the start is free. With no loads along the rod this is ``Supports.dead_force``."""
    n = sup.dead_force.copy()
    along = model.total()
    for j in range(3):
        if sup.held_start[j] and not sup.held_end[j]:
            n[j] += along[j]
    return n


def load_model(scene: Scene) -> LoadModel:
    """The loads of a (validated, frozen) scene as numbers, worked out once per scene."""
    private = scene.__pydantic_private__ or {}
    cached = private.get("_loads")
    if cached is None:
        cached = _model(scene.loads, scene.rod.length)
        scene._loads = cached
    return cached


def _model(loads: Loads, L: float) -> LoadModel:
    pieces = []
    for d in loads.distributed:
        a = 0.0 if d.from_ is None else d.from_
        b = L if d.to is None else d.to
        pieces.append(_piece(d.force_per_length, a, b))
    if loads.gravity is not None:
        g = loads.gravity.force_per_length
        pieces.append(Piece(np.array([0.0, L]), np.vstack([g, g])))
    order = np.argsort([p.s for p in loads.point], kind="stable")
    s = np.array([loads.point[i].s for i in order], float)
    P = np.array([loads.point[i].force for i in order], float).reshape(-1, 3)
    return LoadModel(length=float(L), pieces=tuple(pieces), point_s=s, point_forces=P)
