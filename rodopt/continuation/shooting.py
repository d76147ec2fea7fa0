"""A parameter sweep by Hamiltonian shooting: one shooting problem, Newton warm-started step
by step with a secant predictor.

For load sweeps this is the fast route: the shooting unknowns are a handful of numbers at
s = 0 (three for a cantilever), each step is one or two Newton iterations on the flow of
(7.159), and with the fixed-step order-8 integrator (``rk8``, compiled) a step costs well
under a millisecond. The scene's numbers that the sweep changes are packed directly when
they are affine in the swept scalar (forces, positions: checked at three values), so no
scene is validated again per step; otherwise each step re-packs them from its scene.
Points are not labelled stable or unstable (``rodopt sweep`` does that, variationally).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from ..hamiltonian import newton as nt
from ..hamiltonian.parameters import shooting_parameters
from ..hamiltonian.solve import set_up, start_states
from ..scene.loads import load_model
from ..scene.schema import Scene
from ..scene.supports import supports_of
from ..variational.solve import solve_variational

if TYPE_CHECKING:
    from collections.abc import Sequence


@dataclass
class ShootingPoint:
    """One value of a shooting sweep: whether it converged, its status, iterations, residual and the
    state (r, q, n, nu) at s = L."""
    value: float
    converged: bool
    status: str
    iterations: int
    residual: float
    end_state: np.ndarray  # (r, q, n, nu) at s = L, physical units


@dataclass
class ShootingSweep:
    """A scene shot along one swept scalar (rodopt.continuation.shooting.follow): the points in order,
    timings, whether the swept numbers were packed directly, notes."""
    param: str
    points: list[ShootingPoint]
    seconds: float
    setup_seconds: float
    affine: bool  # the swept numbers were packed directly
    notes: list[str] = field(default_factory=list)

    @property
    def completed(self) -> bool:
        """True where every point converged."""
        return all(p.converged for p in self.points)

    def end_positions(self) -> np.ndarray:
        """r(L) at every point, (points, 3)."""
        return np.array([p.end_state[0:3] for p in self.points])

    def forces(self) -> np.ndarray:
        """n at s = L at every point, (points, 3)."""
        return np.array([p.end_state[7:10] for p in self.points])


def follow(scene: Scene, param: str, values: Sequence[float] | np.ndarray, *, start: Equilibrium | None = None, integrator: str = "rk8",
           compiled: bool = True, **options) -> ShootingSweep:
    """Shoot the scene at each value of the scalar at key path ``param`` (e.g.
    'ends.end.force[0]'), each step from the last two converged ones. ``start`` is an
    equilibrium near the first value (default: the variational solution there)."""
    t0 = time.perf_counter()
    values = np.asarray(values, float)
    first = scene.replace(param, float(values[0]))
    if start is None:
        v = solve_variational(first)
        if not v.converged:
            raise RuntimeError(f"the variational start at {param} = {values[0]:g} did not converge: {v.message}")
        start = v.equilibrium
    sh = set_up(first, start, integrator=integrator, compiled=compiled, **options)
    model = load_model(first)
    x0_ref = start_states(start, np.array([0.0]), sh.scales, supports_of(first).start_clamp, model)[0]
    xL_ref = start_states(start, np.array([first.rod.length]), sh.scales, supports_of(first).start_clamp, model)[0]

    probe = values[[0, len(values) // 2, -1]] if len(values) >= 3 else values
    slope = None
    packed = [shooting_parameters(sh, scene.replace(param, float(v)), x0_ref, xL_ref) for v in probe]
    affine = False
    if len(probe) == 3 and probe[2] != probe[0]:
        slope = (packed[2] - packed[0]) / (probe[2] - probe[0])
        middle = packed[0] + slope * (probe[1] - probe[0])
        affine = bool(np.allclose(middle, packed[1], rtol=1e-13, atol=1e-13))
    setup_seconds = time.perf_counter() - t0

    tol, max_it = float(sh.settings["tol"]), int(sh.settings["max_newton_iterations"])
    points: list[ShootingPoint] = []
    history: list[tuple[float, np.ndarray]] = []
    w = sh.w0
    for v in values:
        p = packed[0] + slope * (v - probe[0]) if affine else shooting_parameters(sh, scene.replace(param, float(v)), x0_ref, xL_ref)
        if len(history) >= 2:  # secant predictor through the last two converged points
            (va, wa), (vb, wb) = history[-2], history[-1]
            w = wb + (wb - wa) * (v - vb) / (vb - va) if vb != va else wb
        sh.p = p
        out = nt.newton(sh.residual, sh.residual_jacobian, w, tol=tol, max_iterations=max_it, columns=sh.columns)
        try:
            _, X = sh.problem.states(out.w, p)
            end = np.asarray(X).ravel() * sh.scales.state()
        except RuntimeError:  # the last iterate of a failed Newton cannot be integrated
            end = np.full(14, np.nan)
        points.append(ShootingPoint(float(v), out.converged, out.status, out.iterations, out.residual, end))
        if not out.converged:
            break
        w = out.w
        history.append((float(v), out.w))
    notes = [] if affine else ["the swept numbers are not affine in the parameter: each step re-packed from its scene"]
    return ShootingSweep(param=param, points=points, seconds=time.perf_counter() - t0, setup_seconds=setup_seconds,
                         affine=affine, notes=notes)
