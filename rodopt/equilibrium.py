"""An equilibrium of the rod, whichever formulation produced it."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .geometry import quaternion as quat


@dataclass(frozen=True)
class Equilibrium:
    """Node values along s. ``m`` are body components m_i = m.d_i, ``force`` is n(0), the force
    of the s+ side on the s- side at s = 0 in the fixed frame (the constant n where no load acts
    along the rod; ``n_along`` is n at every s)."""

    method: str
    s: np.ndarray  # (N+1,)
    r: np.ndarray  # (N+1, 3)
    q: np.ndarray  # (N+1, 4)
    u: np.ndarray  # (N+1, 3)
    m: np.ndarray  # (N+1, 3)
    force: np.ndarray  # (3,)
    energy: float  # elastic energy int W ds
    nu: np.ndarray | None = None  # (N+1, 4) conjugate of q, gauge nu.q + 2 r.n = 0
    extras: dict = field(default_factory=dict)

    # An equilibrium's arrays are not changed once it is made, so the directors and the
    # fixed-frame moments every check reads are computed once (read-only, kept on the instance).
    @cached_property
    def directors(self) -> np.ndarray:
        """The directors of every node frame from its unit quaternion, (N+1, 3, 3) whose columns
        are d1, d2, d3 (7.132-7.133)."""
        return _frozen(quat.directors(self.q))

    @cached_property
    def moment_fixed(self) -> np.ndarray:
        """Fixed-frame moment sum_i m_i d_i along s, (N+1, 3)."""
        return _frozen(np.einsum("kij,kj->ki", self.directors, self.m))

    def _moment_at(self, k: int) -> np.ndarray:
        """moment_fixed[k], without the moments of every node where they are not kept yet (the
        cross-check compares the end moments of a 10^5-sample trajectory: 25 ms for two rows); the
        same einsum (quat.body_to_fixed) on the one row, so the same numbers."""
        kept = self.__dict__.get("moment_fixed")
        if kept is not None:
            return kept[k]
        row = slice(k, k + 1) if k >= 0 else slice(k, None)
        return _frozen(quat.body_to_fixed(self.q[row], self.m[row])[0])

    @property
    def start_moment(self) -> np.ndarray:
        """m(0) in the fixed frame: the couple the s+ side exerts on the s- side at s = 0."""
        return self._moment_at(0)

    @property
    def end_moment(self) -> np.ndarray:
        """m(L) in the fixed frame: the couple the s+ side exerts on the s- side at s = L."""
        return self._moment_at(-1)

    @cached_property
    def n_along(self) -> np.ndarray:
        """n at every s, (N+1, 3): n' = -f and n(s_p+) = n(s_p-) - P_p (loads along the rod);
        n(0) at s = 0 and the left limit at a point load. Constant where nothing acts along the rod."""
        n = self.extras.get("n_along")
        return _frozen(np.array(n, float) if n is not None else np.tile(np.asarray(self.force, float), (len(self.s), 1)))

    @property
    def start_position(self) -> np.ndarray:
        """r(0), the position of the first node."""
        return self.r[0]

    @property
    def end_position(self) -> np.ndarray:
        """r(L), the position of the last node."""
        return self.r[-1]

    @property
    def end_quaternion(self) -> np.ndarray:
        """q(L), the unit quaternion of the last node frame (sign as solved)."""
        return self.q[-1]

    def __repr__(self) -> str:
        from .reprs import equilibrium

        return equilibrium(self)

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython: the same few lines
        printer.text(repr(self))

    @classmethod
    def from_arrays(cls, arrays: dict, method: str = "variational", energy: float = float("nan")) -> "Equilibrium":
        """The inverse of :meth:`rodopt.equilibrium.Equilibrium.arrays` (a saved solution.npz read back); arrays other than
        the node values go to ``extras``."""
        core = ("s", "r", "q", "u", "m", "force", "nu")
        extras = {k: np.asarray(v) for k, v in arrays.items() if k not in core}
        return cls(method=method, s=arrays["s"], r=arrays["r"], q=arrays["q"], u=arrays["u"], m=arrays["m"],
                   force=np.asarray(arrays["force"], float), energy=float(energy), nu=arrays.get("nu"), extras=extras)

    def arrays(self) -> dict[str, np.ndarray]:
        """The node arrays solution.npz holds: s, r, q, u, m, force, nu where there is one, and the
        array-valued extras."""
        out = {"s": self.s, "r": self.r, "q": self.q, "u": self.u, "m": self.m, "force": self.force}
        if self.nu is not None:
            out["nu"] = self.nu
        for k, v in self.extras.items():
            if isinstance(v, np.ndarray):
                out[k] = v
        return out


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
