"""How well a mesh resolves the frames it carries: the resolution guard of a discrete solution.

The element strain (2/h) q_k+1.B_i q_k (7.134 at the midpoint) of two unit quaternions a
literal angle theta apart is (2/h) sin(theta/2) times the axis component: it grows with
theta only up to theta = pi and then falls again. Past pi an element can carry more turning
for less energy (aliasing); at q_k.q_k+1 = -1 it absorbs a whole turn for free, because
W(-u) = W(u) and the chord term vanishes with the midpoint qm (a phase slip). Neither is a
solution of the continuous problem, however well Ipopt converged.

Below pi the midpoint rule is consistent but its error expansion C (theta)^2 is only
asymptotic: MAX_ROTATION is the largest rotation per element at which rodopt calls a mesh
resolved. A uniform twist theta per element has the element strain (2/h) sin(theta/2) for
theta/h, a relative error theta^2/24 + ... (10 % at pi/2), and the node moment of the
discrete Legendre transform K sin(theta)/h, theta^2/6 + ... (36 % at pi/2). Resolved means
"not aliased", not "accurate": the error bar is the discretisation error estimate's job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import quaternion as quat

MAX_ROTATION = 0.5 * math.pi  # rad per element; beyond it a mesh is under-resolved


@dataclass(frozen=True)
class Resolution:
    """The resolution guard's measures of one discrete solution."""

    max_rotation: float  # largest literal rotation angle between neighbouring frames, rad
    worst_element: int  # the element where it occurs (0-based, element k joins nodes k, k+1)
    min_neighbour_dot: float  # smallest q_k.q_k+1 / (|q_k| |q_k+1|); <= 0 is a phase slip
    lambda_h: float | None  # the rod's wavenumber times the coarsest element, when known
    elements: int

    @property
    def phase_slip(self) -> bool:
        """True where two neighbouring quaternions have q_k.q_k+1 <= 0: the discrete frames rotate by
        pi or more over one element."""
        return self.min_neighbour_dot <= 0.0

    @property
    def resolved(self) -> bool:
        """True where no phase slips and no element rotates by more than MAX_ROTATION (pi/2)."""
        return not self.phase_slip and self.max_rotation <= MAX_ROTATION

    @property
    def elements_needed(self) -> int:
        """The fewest elements, doubling from this mesh, that bring every element below
        MAX_ROTATION if the shape stays as it is (a lower bound where the mesh aliases)."""
        return elements_needed(self.elements, self.max_rotation)

    def problem(self) -> str | None:
        """One line naming what is wrong, or None when the mesh resolves the solution."""
        k = self.worst_element
        if self.phase_slip:
            return (f"phase slip at element {k}: neighbouring frames q_{k}.q_{k + 1} = {self.min_neighbour_dot:.3f} "
                    f"(a turn of {math.degrees(self.max_rotation):.0f} deg in one element); "
                    f"at least {self.elements_needed} elements are needed")
        if self.max_rotation > MAX_ROTATION:
            return (f"under-resolved at element {k}: the frame turns {math.degrees(self.max_rotation):.0f} deg "
                    f"in one element (at most {math.degrees(MAX_ROTATION):.0f} deg resolved); "
                    f"at least {self.elements_needed} elements are needed")
        return None

    def to_dict(self) -> dict:
        """result.json's resolution: the largest rotation per element and where, the smallest neighbour
        dot, lambda h, the limit, resolved, phase_slip and the elements needed."""
        return {
            "max_rotation_per_element": self.max_rotation,
            "worst_element": self.worst_element,
            "min_neighbour_dot": self.min_neighbour_dot,
            "lambda_h": self.lambda_h,
            "limit": MAX_ROTATION,
            "resolved": self.resolved,
            "phase_slip": self.phase_slip,
            "elements_needed": self.elements_needed,
            "problem": self.problem(),
        }


def neighbour_rotations(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(literal rotation angle in [0, 2 pi], normalised dot q_k.q_k+1) of every element.

    Literal: q and -q are the same frame but a turn apart, so the angle is 2 acos(dot),
    not the frame angle min(theta, 2 pi - theta)."""
    q = np.asarray(q, float)
    # numpy's reductions as ufunc methods, quat's written-out norms and products: the same
    # numbers without numpy's dispatch, which costs more than the arithmetic on a few hundred nodes
    norms = quat.norms(q)
    both = norms[:-1] * norms[1:]
    dot = np.add.reduce(q[:-1] * q[1:], -1) / both
    dot = dot.clip(-1.0, 1.0)
    half_sine = quat.norms(quat.relative_vector(q[:-1], q[1:])) / both  # sin(theta/2), no cancellation
    return 2.0 * np.arctan2(half_sine, dot), dot


def resolution(q: np.ndarray, s: np.ndarray, wavenumber: float | None = None) -> Resolution:
    """The resolution guard of node frames q (N+1, 4) at nodes s (N+1,); ``wavenumber`` the
    rod's lambda (see rodopt.checks.comparison.wavenumber) when the caller knows it."""
    theta, dot = neighbour_rotations(q)
    k = int(theta.argmax())
    s = np.asarray(s, float)
    h = float((s[1:] - s[:-1]).max())  # np.diff's differences
    return Resolution(
        max_rotation=float(theta[k]),
        worst_element=k,
        min_neighbour_dot=float(dot.min()),
        lambda_h=None if wavenumber is None else float(wavenumber * h),
        elements=len(theta),
    )


def wavenumber(force: np.ndarray, u: np.ndarray, min_bending_stiffness: float, length: float) -> float:
    """The rod's wavenumber lambda = max(sqrt(|n|/K_min), max |u|, 1/L): the frame turns at
    |u|, and a tension or thrust sets the scale sqrt(|n|/K) of boundary layers and waves."""
    n = float(np.linalg.norm(finite(force)))
    u_max = float(quat.norms(finite(u)).max()) if len(u) else 0.0
    return float(max(math.sqrt(n / min_bending_stiffness), u_max, 1.0 / length))


def finite(x: np.ndarray) -> np.ndarray:
    """np.nan_to_num(x)'s numbers (NaN as 0, infinities as the largest floats): x itself where it
    is finite, the common case, by one test instead of nan_to_num's copy and three."""
    x = np.asarray(x, float)
    return x if np.isfinite(x).all() else np.nan_to_num(x)


def elements_needed(elements: int, max_rotation: float, limit: float = MAX_ROTATION) -> int:
    """Doublings of ``elements`` until max_rotation / 2^k <= limit."""
    if not math.isfinite(max_rotation) or max_rotation <= limit:
        return elements
    return elements * 2 ** math.ceil(math.log2(max_rotation / limit))
