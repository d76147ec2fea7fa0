"""What runs at each point of a batch.

Levels, from the most to the least work per point:

- ``all``: what ``rodopt.solve`` does: the variational solve, the stability label with the
  lowest eigenvalues and the conjugate-point second opinion, and the Hamiltonian
  cross-check with its verdict;
- ``label``: the variational answer and the stability label by the inertia of the second
  variation alone (one sparse factorisation: no eigenvalues, no conjugate points, no
  shooting); ``cross_check`` is ``not run``;
- ``none``: the variational answer only (``stable`` empty).

``Checks(level, full)`` runs ``level`` everywhere and ``all`` at the points in ``full``: a
number k (every k-th point, counting from the first, and the last point) or a collection
of point indices. ``auto`` is ``label`` everywhere and ``all`` at five points spread evenly
over the batch (the first, the last and three between; every point of a batch of five or
fewer): every point is labelled, and the cross-check and the second opinion are sampled
across the whole range at a cost that does not grow with the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scene.errors import SceneError

LEVELS = ("all", "label", "none")
AUTO_SAMPLES = 5


@dataclass(frozen=True)
class Checks:
    """What runs at each point of a batch: ``level`` (all, label: the answer and the stability label by
    inertia, none: the answer only) and ``full``, the points where every check runs anyway (every
    k-th point, chosen indices, or auto)."""
    level: str = "label"
    full: Any = ()  # every k-th point (int) or point indices

    def __post_init__(self):
        if self.level not in LEVELS:
            raise SceneError("checks", f"expected one of {', '.join(LEVELS + ('auto',))}, got {self.level!r}")
        if isinstance(self.full, (bool, np.bool_)):
            raise SceneError("checks.cross_check", f"expected a whole number k or point indices, got {self.full!r}")
        if isinstance(self.full, (int, np.integer)) and self.full < 1:
            raise SceneError("checks.cross_check", f"every k-th point: k must be >= 1, got {self.full}")

    @classmethod
    def of(cls, spec: str | dict | Checks) -> Checks:
        """From ``"auto" | "all" | "label" | "none"``, a Checks, or ``{"level": ..., "cross_check": ...}``."""
        if isinstance(spec, Checks):
            return spec
        if isinstance(spec, str):
            if spec == "auto":
                return cls("label", "auto")
            return cls(spec)
        if isinstance(spec, dict):
            unknown = set(spec) - {"level", "cross_check"}
            if unknown:
                raise SceneError("checks", f"unknown key {sorted(unknown)[0]!r} (expected level, cross_check)")
            return cls(spec.get("level", "label"), spec.get("cross_check", ()))
        raise SceneError("checks", f"expected auto, all, label, none or {{level, cross_check}}, got {spec!r}")

    def full_points(self, n: int) -> set[int]:
        """The points (of n) where every check runs."""
        if self.level == "all":
            return set(range(n))
        f = self.full
        if isinstance(f, str):  # "auto"
            return set(np.unique(np.round(np.linspace(0, n - 1, min(n, AUTO_SAMPLES))).astype(int)).tolist()) if n else set()
        if isinstance(f, (int, np.integer)):
            return set(range(0, n, int(f))) | ({n - 1} if n else set())
        picked = set()
        for i in f:
            if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < n:
                raise SceneError("checks.cross_check", f"point index {i!r} is not one of 0..{n - 1}")
            picked.add(int(i))
        return picked

    def level_at(self, i: int, full: set[int]) -> str:
        """The level at point i: all where i is one of the full points, else the batch's level."""
        return "all" if i in full else self.level

    def describe(self) -> str:
        """One line saying what runs where (summary.json's checks, the CLI's summary)."""
        f = self.full
        if self.level == "all":
            return "all checks at every point"
        head = {"label": "the variational answer and the stability label (inertia)",
                "none": "the variational answer only"}[self.level]
        if isinstance(f, str):
            return f"{head} at every point; all checks at {AUTO_SAMPLES} points spread over the batch (auto)"
        if isinstance(f, (int, np.integer)):
            return f"{head} at every point; all checks at every {int(f)}th point and the last"
        if len(f):
            return f"{head} at every point; all checks at {len(f)} chosen points"
        return f"{head} at every point"

    def to_dict(self) -> dict:
        """batch.json's checks: the level and the cross-check points as given (k, auto, or sorted
        indices)."""
        f = self.full
        return {"level": self.level,
                "cross_check": f if isinstance(f, (str, int)) else sorted(int(i) for i in f)}
