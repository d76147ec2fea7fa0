"""The same derivatives from the Hamiltonian shooting: an independent second route.

At the converged shooting unknowns w of (7.159), R(w; p) = 0 (rodopt.hamiltonian.shooting:
continuity gaps and end conditions); the implicit function theorem gives
    dw/dvalue = -(dR/dw)^-1 dR/dp dp/dvalue
with dR/dw the shooting Newton matrix (from the flow's exact sensitivities) and dR/dp dp the
derivative of the residual along the scene's shooting parameters (boundary numbers and the
material of every interval, rodopt.hamiltonian.parameters.shooting_parameters), by the stencil of
rodopt.sensitivity.stencil at fixed w. The answers are the trajectory integrated from
w + t dw, by the same stencil. Nothing here is shared with the variational route but the
scene: agreement of the two is a check of both.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..hamiltonian import newton as nt
from ..hamiltonian.boundary import Boundary
from ..hamiltonian.shooting import Sampler, per_interval
from ..hamiltonian.solve import _equilibrium, _sample, set_up, shooting_grid, start_states
from ..hamiltonian.parameters import shooting_parameters
from ..hamiltonian.symmetry import CounterSpin
from ..scene.loads import load_model
from ..scene.supports import supports_of
from ..variational.mesh import scene_mesh
from .outputs import outputs_of
from .variational import Direction, Unavailable, held_supports

SINGULAR_CONDITION = 1e13  # as rodopt.hamiltonian.solve: a Newton matrix beyond it is singular


class ShootingLinearisation:
    """A converged shooting of the scene prepared for derivatives (its Newton matrix factorised)."""

    def __init__(self, scene, hamiltonian_result):
        eq = getattr(hamiltonian_result, "equilibrium", None)
        if not getattr(hamiltonian_result, "converged", False) or eq is None:
            why = (hamiltonian_result.get("message") if isinstance(hamiltonian_result, dict) else
                   getattr(hamiltonian_result, "message", None)) or "it did not run"
            raise Unavailable(f"no second route: the Hamiltonian shooting did not converge ({why})")
        self.scene = scene
        sh = set_up(scene, eq)
        settings = sh.settings
        out = nt.newton(sh.residual, sh.residual_jacobian, sh.w0, tol=float(settings["tol"]),
                        max_iterations=int(settings["max_newton_iterations"]))
        if not out.converged:
            raise Unavailable(f"the shooting could not be re-converged from its own solution ({out.status})")
        self.sh, self.w = sh, out.w
        _, J = sh.residual_jacobian(self.w)
        self.condition = nt.condition(J)
        if not self.condition < SINGULAR_CONDITION:
            raise Unavailable(f"the shooting Newton matrix is singular (condition {self.condition:.1e}): "
                              "a fold, a bifurcation or an ungauged family")
        self.lu = splu(sp.csc_matrix(J))
        self.sup = supports_of(scene)
        clamp = self.sup.start_clamp
        model = load_model(scene)
        self.x0_ref = start_states(eq, np.array([0.0]), sh.scales, clamp, model)[0]
        self.xL_ref = start_states(eq, np.array([scene.rod.length]), sh.scales, clamp, model)[0]
        if sh.problem.structure.integrator == "rk8":
            from ..hamiltonian.rk import Sampler as RKSampler

            self.sampler = RKSampler(sh.problem.structure.steps, sh.law.law)
        else:
            self.sampler = Sampler(float(settings["rtol"]), float(settings["atol"]), sh.law.law)

    def _parameters(self, scene) -> np.ndarray:
        sup, _ = held_supports(supports_of(scene), self.sup)
        counter = None if sup.counter_axis is None else CounterSpin(axis=sup.counter_axis, point=sup.counter_point)
        try:
            return shooting_parameters(self.sh, scene, self.x0_ref, self.xL_ref, supports=(sup, counter))
        except ValueError as e:
            raise Unavailable(f"no shooting derivative: {e}") from None

    def _residual(self, p: np.ndarray) -> np.ndarray:
        """The shooting's own (scaled) residual at the converged unknowns with parameters p."""
        base = self.sh.p
        try:
            self.sh.p = p
            return self.sh.residual(self.w)
        finally:
            self.sh.p = base

    def _outputs(self, scene, w, p) -> dict[str, np.ndarray]:
        sh = self.sh
        L0, L = sh.scales.length, scene.rod.length
        grid = shooting_grid(scene, sh.segments)
        material = p[Boundary.param_size():].reshape(-1, per_interval(sh.problem.structure.law))
        s = scene_mesh(scene).nodes  # where the variational solution has its nodes
        X, energy, _ = _sample(sh.problem, w, p, grid.nodes * (L / L0), material, s / L0, self.sampler)
        eq = _equilibrium(scene, supports_of(scene), sh.scales, s, X, energy * sh.scales.moment, sh.shooting_s)
        return outputs_of(eq)

    def derivatives(self, direction: Direction) -> dict[str, np.ndarray]:
        """The outputs' derivatives along a variational Direction's scalar (same stencil points)."""
        st = direction.stencil
        ps = [self._parameters(sc) for sc in direction.scenes]
        dR = st.apply([self._residual(p) for p in ps])
        dw = -self.lu.solve(dR)
        values = [self._outputs(sc, self.w + t * dw, p) for sc, t, p in zip(direction.scenes, st.offsets, ps)]
        return {k: st.apply([v[k] for v in values]) for k in values[0]}
