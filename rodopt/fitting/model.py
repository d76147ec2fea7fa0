"""The equilibrium as a function of the free numbers of a scene, followed by Newton.

Every iterate of a fit is an equilibrium: from the current one, the change of the free
numbers is predicted to first order by the sensitivities (x + sum_j dx_j dtheta_j) and
corrected by Newton on the first-order conditions in the current problem's layout (the
gauges chosen on the current solution), so the fit stays on the branch it started on and
never pays for a cold solve. The Jacobian of the residuals at an iterate is one
factorisation of its KKT matrix and one back-substitution per free number.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..variational.kkt import NEWTON_CONVERGED, newton, solver_tol
from ..scene.errors import SceneError
from ..scene.schema import Scene
from ..scene.supports import supports_of
from ..sensitivity.scalars import scene_with
from ..sensitivity.variational import Direction, Linearisation, Unavailable, held_supports
from ..variational.solve import VariationalResult, discrete_problem, result_at

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium


@dataclass
class State:
    """One iterate: the free numbers, their scene and its equilibrium."""

    theta: np.ndarray
    scene: Scene
    result: VariationalResult
    newton_iterations: int = 0


class Model:
    """The equilibrium of ``scene`` as a function of the numbers at ``paths`` (see the module)."""
    def __init__(self, scene: Scene, paths: list[str]):
        self.scene = scene
        self.paths = list(paths)
        self.tol = solver_tol(scene)

    def scene_at(self, theta: np.ndarray) -> Scene:
        """The scene with the free numbers set to theta (revalidated; SceneError where invalid)."""
        return scene_with(self.scene, dict(zip(self.paths, map(float, theta))))

    def linearise(self, state: State) -> tuple[Linearisation, list[Direction]]:
        """The KKT linearisation at an iterate and the direction of each free number (second-order stencil)."""
        lin = Linearisation(state.scene, state.result, check=False)
        return lin, [lin.direction(p, key="--free", order=2) for p in self.paths]

    def jacobian(self, lin: Linearisation, directions: list[Direction], fn: Callable[[Equilibrium], np.ndarray]) -> np.ndarray:
        """Columns d fn(equilibrium) / d theta_j."""
        cols = [lin.derivative(d, lambda r: fn(r.equilibrium)) for d in directions]
        return np.column_stack(cols) if cols else np.zeros((0, 0))

    def solve(self, theta: np.ndarray, state: State, lin: Linearisation, directions: list[Direction]) -> State | str:
        """The equilibrium at theta near ``state`` (a State), or why there is none (a str)."""
        try:
            scene = self.scene_at(theta)
        except SceneError as e:
            return f"the scene is invalid there ({e})"
        sup, _ = held_supports(supports_of(scene), lin.setup.sup)
        setup = discrete_problem(scene, lin.q_ref, sup=sup, scales=lin.setup.scales)  # lin's units: lam carries over
        if setup.layout != lin.setup.layout:
            return "the free numbers change what the discrete problem models"
        step = np.asarray(theta, float) - state.theta
        x0 = lin.x + sum(d.dx * s for d, s in zip(directions, step))
        lam0 = lin.lam + sum(d.dlam * s for d, s in zip(directions, step))
        for start in ((x0, lam0), (lin.x, lin.lam)):
            nr = newton(lin.kkt, start[0], start[1], setup.p, tol=self.tol, gauges=setup.gauges)
            if nr.converged:
                res = result_at(scene, setup, nr.x, nr.lam, status=NEWTON_CONVERGED, converged=True,
                                iterations=nr.iterations, seconds=0.0,
                                message="converged by Newton on the first-order conditions (fit iterate)")
                return State(np.array(theta, float), scene, res, nr.iterations)
        return f"Newton on the first-order conditions did not converge there ({nr.message})"


__all__ = ["Model", "State", "Unavailable"]
