"""How close a rod comes to itself: the smallest distance between two parts of its centre line.

rodopt does not model contact, so a rod twisted into loops or pushed past its ends touching
passes through itself without resistance. This module finds where, so that the answer can
say so. Two points of the centre line at arc lengths ``s1 < s2`` count as *different parts*
of the rod when

- they are not neighbours: ``s2 - s1 > max(pi a, 3 h)`` (``a`` the rod's radius, ``h`` the
  largest element). A tube of radius ``a`` that bends no tighter than its radius brings two
  points within ``2 a`` of each other only through the material between them when they are
  closer than ``pi a`` along it (half a turn of the tightest circle it can follow);
- the rod has turned back between them: their distance is below ``2/pi`` of ``s2 - s1``.
  By Schur's comparison theorem an arc no longer than ``pi / kappa`` (``kappa`` its largest
  curvature) has a chord of at least ``2/pi`` of its length (a half circle's), so a pair
  closer than that has room between them to bend back; on a straight or gently bent stretch
  no pair qualifies, and the distance reported is that of a real approach.

The rod passes through itself where two parts are closer than ``2 a``; without a radius,
where the centre lines cross (closer than ``CROSSING`` of an element). The search is a
grid of cubes on samples of the centre line (rodopt.geometry.near_pairs: cKDTree's pairs
without importing scipy.spatial), from coarse to fine, with exact segment-segment distances
between the elements of the last candidates: O(N log N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .near_pairs import pairs_within

NEIGHBOUR_ELEMENTS = 3  # points closer than this many elements along the rod are neighbours
CROSSING = 0.05  # without a radius, centre lines closer than this share of an element cross
TURNED_BACK = 2 / math.pi  # chord / arc below which a pair has bent back towards itself
# An arc whose tangent stays within this angle of its middle tangent has every chord longer
# than cos(STRAIGHT) > TURNED_BACK of its arc: no pair on it has turned back.
STRAIGHT = 0.85


@dataclass(frozen=True)
class SelfIntersection:
    """The closest approach of two parts of a rod, and whether it passes through itself there."""

    min_distance: float | None  # None: the rod never turns back towards itself
    s1: float | None  # arc lengths of the two closest points, s1 < s2
    s2: float | None
    intersects: bool
    radius: float | None  # the rod's radius used (rod.radius), None when not given
    threshold: float  # closer than this, the rod passes through itself: 2 a, or CROSSING h
    neighbours: float  # points closer than this along the rod are neighbours, not parts

    @property
    def warning(self) -> str | None:
        """One line where the rod passes through itself, else None."""
        if not self.intersects:
            return None
        if self.radius is not None:
            what = f"its surface ({self.min_distance:.3g} apart, less than twice the radius {self.radius:.3g})"
        else:
            what = f"its centre line (the centre lines cross, {self.min_distance:.3g} apart)"
        return (f"the rod passes through itself between s = {self.s1:.4g} and s = {self.s2:.4g}: {what}; "
                "rodopt does not model contact")

    def to_dict(self) -> dict:
        """The result.json form (``summary.self_intersection``)."""
        return {
            "min_distance": self.min_distance,
            "s1": self.s1,
            "s2": self.s2,
            "intersects": self.intersects,
            "radius": self.radius,
            "threshold": self.threshold,
            "neighbours": self.neighbours,
            "warning": self.warning,
        }


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances between segments ``p0 p1`` and ``q0 q1`` (arrays of shape (n, 3)) and the
    parameters ``t, u`` in [0, 1] of their closest points (Ericson, Real-Time Collision
    Detection, 5.1.9). Segments must have positive length."""
    d1, d2, w = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, w)
    f = np.einsum("ij,ij->i", d2, w)
    denom = a * e - b * b
    parallel = denom <= 1e-14 * a * e
    t = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    u = (b * t + f) / e
    below, above = u < 0, u > 1
    t = np.where(below, np.clip(-c / a, 0.0, 1.0), np.where(above, np.clip((b - c) / a, 0.0, 1.0), t))
    u = np.clip(u, 0.0, 1.0)
    gap = w + t[:, None] * d1 - u[:, None] * d2
    return np.linalg.norm(gap, axis=1), t, u


class _Curve:
    """The centre line as a polyline parametrised by s (the discrete rod's element chords have
    length h exactly: |d3(q)| = |q|^2, 7.137), sampled at any arc lengths."""

    def __init__(self, s: np.ndarray, r: np.ndarray):
        self.s, self.r = np.asarray(s, float), np.asarray(r, float)
        self._turning: np.ndarray | None = None

    def turning(self) -> np.ndarray:
        """Total turning of the tangent from the first element to each element (radians)."""
        if self._turning is None:
            t = np.diff(self.r, axis=0)
            t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
            angle = np.arctan2(np.linalg.norm(np.cross(t[:-1], t[1:]), axis=1), np.einsum("ij,ij->i", t[:-1], t[1:]))
            self._turning = np.concatenate([[0.0], np.cumsum(angle)])
        return self._turning

    def straight(self, lo: np.ndarray, hi: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Whether the tangent on each arc [lo[i], hi[j]] ((i, j) a row of ``pairs``) stays
        within STRAIGHT of the tangent of its middle element (then no pair of points on the
        arc has turned back: every chord c has c.t_mid >= cos(STRAIGHT) |arc| > TURNED_BACK |arc|)."""
        cum = self.turning()
        last = len(self.s) - 2
        k0 = np.clip(np.searchsorted(self.s, lo, side="right") - 1, 0, last)[pairs[:, 0]]
        k1 = np.clip(np.searchsorted(self.s, hi, side="left") - 1, 0, last)[pairs[:, 1]]
        mid = (k0 + k1) // 2
        return np.maximum(cum[mid] - cum[k0], cum[k1] - cum[mid]) < STRAIGHT

    def at(self, arcs: np.ndarray) -> np.ndarray:
        """The centre line at ``arcs`` (any shape, last axis added: 3), linear between the nodes:
        numpy.interp's arithmetic (slope (r_j+1 - r_j) / (s_j+1 - s_j) times arcs - s_j, plus r_j;
        the node values on and beyond the nodes), with one search for the three components."""
        arcs = np.asarray(arcs, float)
        s, r = self.s, self.r
        j = np.clip(np.searchsorted(s, arcs, side="right") - 1, 0, len(s) - 2)
        out = (r[j + 1] - r[j]) / (s[j + 1] - s[j])[..., None] * (arcs - s[j])[..., None] + r[j]
        on = arcs == s[j]
        out[on] = r[j[on]]
        out[arcs >= s[-1]] = r[-1]
        out[arcs <= s[0]] = r[0]
        bad = ~np.all(np.isfinite(out), axis=-1)
        if np.any(bad):  # an overflowing slope (coordinates near the float limit; a zero-length element only ever
            # sits where a node value is taken above): numpy.interp itself, with its retry from the other side
            out[bad] = np.stack([np.interp(arcs[bad], s, r[:, c]) for c in range(3)], axis=-1)
        return out

    def samples(self, delta: float, windows: np.ndarray | None = None) -> np.ndarray:
        """Arc lengths at spacing at most ``delta``, over the rod or over the union of
        ``windows`` ((n, 2) intervals), ends included."""
        lo, hi = self.s[0], self.s[-1]
        if windows is None:
            windows = np.array([[lo, hi]])
        windows = np.clip(windows, lo, hi)
        parts = []
        for a, b in _merged(windows):
            n = max(1, int(math.ceil((b - a) / delta)))
            parts.append(np.linspace(a, b, n + 1))
        return np.unique(np.concatenate(parts))


def _merged(windows: np.ndarray) -> list[tuple[float, float]]:
    order = np.argsort(windows[:, 0])
    out: list[list[float]] = []
    for a, b in windows[order]:
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def _candidates(curve, arcs, radius, neighbours, delta):
    """Pairs (i < j) of the samples at ``arcs`` (ascending, spacing ``delta``) within
    ``radius`` of each other that may stand for different parts: the two tests of the module
    docstring loosened by 2 delta for the sampling, after dropping the pairs whose arc, with
    delta/2 beyond each end, is straight to within STRAIGHT (every pair of points there fails
    the second test: no approach of two parts)."""
    points = curve.at(arcs)
    ij = pairs_within(points, radius)
    if not len(ij):
        return ij
    ij = ij[~curve.straight(arcs - delta / 2, arcs + delta / 2, ij)]
    apart = arcs[ij[:, 1]] - arcs[ij[:, 0]]
    d = np.linalg.norm(points[ij[:, 1]] - points[ij[:, 0]], axis=1)
    slack = 2 * delta
    return ij[(apart > neighbours - slack) & (d < TURNED_BACK * apart + slack)]


def self_intersection(s: np.ndarray, r: np.ndarray, radius: float | None = None) -> SelfIntersection:
    """The closest approach of two parts of the centre line ``r(s)`` (nodes, (N+1, 3)) and
    whether the rod passes through itself there: closer than twice ``radius``, or, without
    one, centre lines closer than ``CROSSING`` times the largest element."""
    curve = _Curve(s, r)
    h = float(np.max(np.diff(curve.s)))
    neighbours = max(NEIGHBOUR_ELEMENTS * h, math.pi * radius if radius else 0.0)
    threshold = 2.0 * radius if radius else CROSSING * h
    none = SelfIntersection(None, None, None, False, radius, threshold, neighbours)
    if curve.s[-1] - curve.s[0] <= neighbours:
        return none
    size = float(np.linalg.norm(np.ptp(curve.r, axis=0)))
    # Coarse to fine in the distance looked at ("reach"). Samples at spacing delta lie within
    # delta/2 of any point, so the samples nearest a closest pair at distance d are within
    # d + delta of each other: every approach closer than reach + 2 delta has a candidate
    # pair of samples within reach + 3 delta. Each candidate is moved downhill to the pair of
    # points it stands for; pairs that are stopped only by the two tests (the distance would
    # go on falling towards neighbouring points) are no approach of two parts.
    # (a first reach below 4 h samples at h as the second does, and finds nothing the second
    # would not: both are taken at once)
    reach = max(threshold, 4 * h)
    while True:
        delta = max(h, reach / 4)
        arcs = curve.samples(delta)
        # a candidate stands for the pairs within delta/2 of its two samples
        ij = _candidates(curve, arcs, reach + 3 * delta, neighbours, delta)
        if len(ij):
            found = _exact(curve, _descend(curve, arcs[ij], delta, h, neighbours), neighbours)
            if found is not None and found[0] <= reach + 2 * delta:
                dist, a, b = found
                return SelfIntersection(dist, a, b, dist < threshold, radius, threshold, neighbours)
        if reach > size:
            return none
        reach *= 4


def _distances(curve, pairs: np.ndarray) -> np.ndarray:
    return np.linalg.norm(curve.at(pairs[..., 0].ravel()) - curve.at(pairs[..., 1].ravel()), axis=1).reshape(pairs.shape[:-1])


def _descend(curve, pairs: np.ndarray, delta: float, h: float, neighbours: float) -> np.ndarray:
    """Each pair of arc lengths moved downhill in distance among pairs of different parts, by
    steps from delta/2 down to h/2 (a pattern search over the nine moves of a pair); the pairs
    that end against the two tests rather than at a minimum of the distance are dropped."""
    moves = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)], float)
    lo, hi = curve.s[0], curve.s[-1]
    step = delta / 2
    while True:
        for _ in range(2):
            trial = np.clip(pairs[:, None, :] + step * moves[None, :, :], lo, hi)  # (n, 9, 2)
            d = _distances(curve, trial)
            apart = np.abs(trial[..., 1] - trial[..., 0])
            allowed = (apart > neighbours) & (d < TURNED_BACK * apart)
            allowed[:, 4] = True  # staying put
            pairs = trial[np.arange(len(pairs)), np.argmin(np.where(allowed, d, np.inf), axis=1)]
        if step <= h / 2:
            break
        step = max(step / 2, h / 2)
    # the last moves: a pair whose best move is one the tests forbid is no minimum
    return pairs[np.argmin(d, axis=1) == np.argmin(np.where(allowed, d, np.inf), axis=1)]


def _exact(curve, pairs, neighbours) -> tuple[float, float, float] | None:
    """Exact distances between the elements around each pair of arc lengths (one element
    either side): (distance, s1, s2) of the closest that are different parts, or None."""
    if not len(pairs):
        return None
    N = len(curve.s) - 1
    k = np.clip(np.searchsorted(curve.s, pairs, side="right") - 1, 0, N - 1)
    shifts = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
    seg = (k[:, None, :] + shifts[None, :, :]).reshape(-1, 2)
    seg = np.unique(seg[np.all((seg >= 0) & (seg < N), axis=1)], axis=0)
    i, j = seg[:, 0], seg[:, 1]
    d, t, u = segment_distances(curve.r[i], curve.r[i + 1], curve.r[j], curve.r[j + 1])
    ds = np.diff(curve.s)
    s1, s2 = curve.s[i] + t * ds[i], curve.s[j] + u * ds[j]
    apart = np.abs(s2 - s1)
    ok = (apart > neighbours) & (d < TURNED_BACK * apart)
    if not ok.any():
        return None
    best = np.flatnonzero(ok)[np.argmin(d[ok])]
    a, b = sorted((float(s1[best]), float(s2[best])))
    return float(d[best]), a, b
