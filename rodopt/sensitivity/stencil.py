"""The chain rule from a scene's scalar to the numbers the solver sees, by differences.

A scene's number reaches the NLP through the parameter vector p of its discrete problem
(rodopt.variational.solve.discrete_problem: mesh, element material, chord targets, clamp
quaternions, loads, gauges) and reaches the answer again through the post-processing
(moments from the discrete Legendre transform, positions from the cumulative tangents,
the energy). Both are explicit, smooth functions, built by code that other parts of rodopt
own and change (scaling, constitutive laws, loads); differentiating them *through that code*
keeps the derivative true to whatever they compute, with no second copy of their formulas.

The scene is validated data (pydantic), so complex steps cannot pass through it; a
difference stencil can. The fourth-order central stencil
    f'(0) ~ [f(-2h) - 8 f(-h) + 8 f(h) - f(2h)] / (12 h)
is exact, up to rounding, for every affine map (forces, positions, stiffness and strain
values, the length, all enter p affinely), and for the smooth rest (a clamp's angle or axis
through its quaternion, a breakpoint's position through element averages) its error is
h^4 f^(5)/30: with h = 1e-3 of the scalar's size, about 1e-13 relative, and rounding
contributes eps/h ~ 1e-13. A step that would leave the valid scenes (ends pulled to the
rod's length) falls back to a one-sided fourth-order stencil, then to smaller steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..scene.errors import SceneError

if TYPE_CHECKING:
    from collections.abc import Sequence

CENTRAL = ((-2, 1 / 12), (-1, -8 / 12), (1, 8 / 12), (2, -1 / 12))
FORWARD = ((0, -25 / 12), (1, 4.0), (2, -3.0), (3, 4 / 3), (4, -1 / 4))
BACKWARD = tuple((-k, -w) for k, w in FORWARD)
SHAPES = {4: (("central", CENTRAL), ("forward", FORWARD), ("backward", BACKWARD)),
          # second order, for a fit's inner iterations: half the scenes, error ~ (h/size)^2 ~ 1e-10 at h = 1e-5
          2: (("central-2", ((-1, -0.5), (1, 0.5))), ("forward-2", ((0, -1.5), (1, 2.0), (2, -0.5))),
              ("backward-2", ((0, 1.5), (-1, -2.0), (-2, 0.5))))}


@dataclass(frozen=True)
class Stencil:
    """Offsets t_i (in the scalar's units) and weights w_i with f'(0) ~ sum_i w_i f(t_i)."""

    offsets: tuple[float, ...]
    weights: tuple[float, ...]
    kind: str

    def apply(self, values: Sequence[np.ndarray | float]) -> np.ndarray:
        """The derivative from the values at the stencil's points (differences from the first, so
        that a constant gives exactly 0)."""
        # the weights sum to zero: differences from the first value keep a constant exactly 0
        """sum_i w_i f(t_i) of the values at the offsets (arrays of any one shape)."""
        values = [np.asarray(v, float) for v in values]
        return sum(w * (v - values[0]) for w, v in zip(self.weights, values))


def stencil(probe: Callable[[float], object], step: float, *, key: str = "", order: int = 4) -> tuple[Stencil, list]:
    """The first stencil whose every point ``probe`` accepts (it raises SceneError where the
    scene is invalid), with the probes' values: central, forward, backward; then smaller steps."""
    reasons = []
    for h in (step, step / 10, step / 100):
        for kind, shape in SHAPES[order]:
            values = []
            try:
                for k, _ in shape:
                    values.append(probe(k * h))
            except SceneError as e:
                reasons.append(e.message)
                continue
            return Stencil(tuple(k * h for k, _ in shape), tuple(w / h for _, w in shape), kind), values
    raise SceneError(key, f"no scene within {step:.3g} on either side is valid ({reasons[-1] if reasons else ''})")
