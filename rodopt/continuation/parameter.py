"""A scalar of the scene as the continuation parameter: its key path, its value, p(value).

Any number of the scene can be followed by its key path ('ends.end.position[2]',
'ends.end.rotation.angle', 'ends.end.rotation.angle_deg', 'rod.stiffness[2]',
'rod.section.thickness', 'ends.end.force[0]'), in the unit the scene gives it. A value is applied by
revalidating the scene (scene.replace), so a sweep can never leave what the schema accepts;
the NLP keeps its layout (built once), only its parameter vector p changes, with the gauges
chosen once on a reference shape so that p is a smooth function of the value.

The corrector asks for p(v) at every Newton iteration. Where the scene layer knows which of
its numbers a key changes (a clamp twisted about its own axis: the clamp's quaternion alone,
rodopt.scene.paths.twist_quaternion), p(v) is the revalidated p at one value of the current
gauge choice with those entries replaced, not a revalidated scene per iteration. The shortcut
is checked once per path against the revalidated scene at both ends of the sweep (bit for bit,
and the same layout), and used between them only; anything else is revalidated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ..cache import Built
from ..scene.errors import SceneError
from ..scene.paths import get_path, twist_quaternion
from ..scene.scales import Scales, scales_of
from ..scene.schema import Scene
from ..variational.solve import DiscreteProblem, discrete_problem

if TYPE_CHECKING:
    from ..variational.nlp import Layout


class LayoutChanged(RuntimeError):
    """At this value the supports model a different problem (another gauge or symmetry)."""


def parameter_value(scene: Scene, path: str, *, key: str = "sweep.param") -> float:
    """The current value of the scalar at ``path``; SceneError if it is not a number there."""
    try:
        value = get_path(scene.raw, path)
    except SceneError:
        raise SceneError(key, f"{path!r} is not a key of the scene ({_given_as(scene, path)})") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(key, f"{path!r} holds {value!r}, not a number")
    return float(value)


def _given_as(scene: Scene, path: str) -> str:
    """Where a rotation's angle was given in another unit, say which key to sweep instead."""
    from ..scene.schema import ANGLE_KEYS

    head, _, last = path.rpartition(".")
    if last in ANGLE_KEYS and head:
        try:
            rotation = get_path(scene.raw, head)
        except SceneError:
            rotation = None
        given = [k for k in ANGLE_KEYS if isinstance(rotation, dict) and k in rotation]
        if given:
            return f"the scene gives this rotation as {given[0]}: sweep {head}.{given[0]}"
    return "write it in the scene explicitly to sweep it"


@dataclass
class ParameterPath:
    """One scalar of a scene as a path of NLP parameters p(v): the scene at each value, its
    discrete problem (gauges chosen on ``reference_q``, a few cached), p and dp/dv.
    ``interval``: the values the sweep runs between (its start and end), where p(v) may be
    taken by the scene's shortcut (module docstring) once it has matched both ends."""
    scene: Scene
    path: str
    reference_q: np.ndarray  # (N+1, 4): the shape the gauges are chosen on
    interval: tuple[float, float] | None = None
    _cache: dict = field(default_factory=dict, repr=False)
    _scenes: Built = field(default_factory=lambda: Built(9), repr=False)
    _base: object = field(default=None, repr=False)  # the revalidated problem the shortcut starts from
    _shortcut: object = field(default=None, repr=False)  # value -> (end, quaternion), None: revalidate
    _checked: bool = field(default=False, repr=False)

    def __post_init__(self):
        if self.interval is not None:
            self._shortcut = twist_quaternion(self.scene, self.path)

    def scene_at(self, value: float) -> Scene:
        """The scene with the scalar at ``value`` (validated again; the last few kept: a point's
        result, its gauges chosen again and its label all ask for the same value)."""
        key = float(value)
        return self._scenes.get(key, lambda: self.scene.replace(self.path, key))[0]

    @property
    def scales(self) -> Scales:
        """One unit system for the whole path (the scene's): p is then smooth in the value even
        where the value is the smallest stiffness (K0 = min K), and x, lam carry over."""
        return scales_of(self.scene.rod)

    def setup(self, value: float) -> DiscreteProblem:
        """The discrete problem at ``value`` (layout, p, gauges), cached for the last few values."""
        key = float(value)
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = discrete_problem(self.scene_at(value), self.reference_q, scales=self.scales)
        return self._cache[key]

    def nlp(self, value: float) -> DiscreteProblem:
        """What Newton and the inertia count read at ``value`` (layout, problem, p, gauges): by
        the shortcut inside the interval where there is one (its sup, mesh... those of the
        value it started from: a result is built from ``setup``), else ``setup(value)``."""
        p = self._fast_p(value)
        if p is None:
            return self.setup(value)
        return replace(self._base, p=p)

    def _fast_p(self, value: float) -> np.ndarray | None:
        if self._shortcut is None or not self._inside(value):
            return None
        if self._base is None:  # any problem of the current gauge choice will do: they differ in q_end alone
            self._base = next(iter(self._cache.values())) if self._cache else self.setup(value)
            if not self._checked:
                self._checked = True
                if not self._matches_ends():
                    self._shortcut = None
                    return None
        return self._by_shortcut(value)

    def _by_shortcut(self, value: float) -> np.ndarray:
        end, q = self._shortcut(value)
        p = self._base.p.copy()
        p[self._base.problem.params.offsets["q_" + end]] = q
        return p

    def _inside(self, value: float) -> bool:
        lo, hi = min(self.interval), max(self.interval)
        return lo <= value <= hi

    def _matches_ends(self) -> bool:
        """Whether the shortcut gives, bit for bit, the p and layout of the revalidated scene at
        both ends of the interval (the check made once per path)."""
        key = f"q_{self._shortcut(self.interval[0])[0]}"
        if key not in self._base.problem.params.offsets:
            return False
        for v in self.interval:
            try:
                full = discrete_problem(self.scene_at(v), self.reference_q, scales=self.scales)
            except SceneError:
                return False
            if full.layout != self._base.layout or not np.array_equal(full.p, self._by_shortcut(v)):
                return False
        return True

    def p(self, value: float, layout: Layout | None = None) -> np.ndarray:
        """The NLP parameters at ``value``; LayoutChanged where the supports there change what is
        modelled (another layout than ``layout``)."""
        s = self.nlp(value)
        if layout is not None and s.layout != layout:
            raise LayoutChanged(f"at {self.path} = {value:.12g} the supports change what is modelled "
                                f"(gauges {[g['symmetry'] for g in s.gauges]})")
        return s.p

    def dp(self, value: float, layout: Layout | None = None, scale: float = 1.0) -> np.ndarray:
        """dp/dvalue by central differences (p is affine in most scalars, smooth in angles)."""
        eps = 1e-6 * max(abs(value), scale, 1e-3)
        try:
            return (self.p(value + eps, layout) - self.p(value - eps, layout)) / (2 * eps)
        except SceneError:  # one side leaves the valid scenes (e.g. the ends too far apart)
            try:
                return (self.p(value, layout) - self.p(value - eps, layout)) / eps
            except SceneError:
                return (self.p(value + eps, layout) - self.p(value, layout)) / eps

    def rechoose_gauges(self, q: np.ndarray) -> None:
        """Choose the gauges again on the shape ``q`` (the cache of problems is cleared)."""
        self.reference_q = np.array(q)
        self._cache.clear()
        self._base = None
