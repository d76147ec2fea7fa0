"""Derivatives of a converged variational solve by the implicit function theorem.

At a regular KKT point F(x, lam; p) = 0 of the discrete problem (rodopt.variational.kkt:
F = [grad f + J^T lam ; g], CasADi's sign), a change dp of the parameters moves the point by
    [[Hess L, J^T], [J, 0]] (dx, dlam) = -dF/dp dp,
one back-substitution with the factorised KKT matrix per scalar (THEORY.md, Sensitivities).
dF/dp dp is CasADi's forward derivative of the problem's own functions, so a different
energy or scaling of the NLP is differentiated as it is built. Symmetries the NLP leaves
ungauged (the counter-spin about a common clamp axis) border the matrix, as in Newton.

dp comes from the scene by the stencil of rodopt.sensitivity.stencil through
``discrete_problem`` itself, with the gauges chosen once on the solution (so that p is a
smooth function of the scalar); the answer's derivative by the same stencil through the
one post-processing (``result_at``) along (x + t dx, lam + t dlam, scene(t)).

The KKT matrix is singular exactly where the reduced Hessian is (LICQ holds by
construction): at a fold or a bifurcation. There the derivatives do not exist, and the
stability module's eigenvalues say so before any number is printed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.sparse.linalg import splu

from ..variational.kkt import KKTSystem, augmented, newton, pad, solver_tol, tolerance
from ..scene.schema import Scene
from ..scene.supports import Supports, supports_of
from ..variational.solve import DiscreteProblem, VariationalResult, discrete_problem, problem_for, result_at
from .scalars import Scalar, base_scene, scalar, scene_at
from .stencil import Stencil, stencil

# The reduced Hessian counts as singular when its eigenvalue nearest zero is within this many
# of the stability module's zero tolerance (where it notes "marginal: a fold is near").
SINGULAR_FACTOR = 1e3


class Unavailable(RuntimeError):
    """A derivative that cannot be computed here; the message says why."""


_SYMMETRY_FIELDS = (("spin", ("spin",), "the spin of an isotropic rod between moment-free ends"),
                    ("rigid rotation", ("rotation_axis", "rotation_point"), "a free rigid rotation"),
                    ("counter-spin", ("counter_axis", "counter_point"), "the rotation with counter-spin about the clamps' axis"))


def held_supports(sup: Supports, base: Supports) -> tuple[Supports, list[str]]:
    """``sup`` with ``base``'s symmetries wherever a changed number makes one appear or
    vanish (a stiffness that breaks isotropy, a load turned off the axis): the derivative is
    then that of the equilibrium held by the base's gauge. Returns the names broken."""
    changes, broken = {}, []
    for name, fields, _ in _SYMMETRY_FIELDS:
        a, b = getattr(sup, fields[0]), getattr(base, fields[0])
        if (a is None or a is False) != (b is None or b is False):
            changes.update({f: getattr(base, f) for f in fields})
            broken.append(name)
    if broken:
        changes["free_rotations"] = base.free_rotations
    return (replace(sup, **changes) if changes else sup), broken


def _carried(lam: np.ndarray, old, new) -> np.ndarray:
    """Multipliers of one layout in another with the same physical rows (the gauges
    re-chosen on the solution may hold another node, or add a frame row that a straight
    guess did not need): a gauge's multiplier vanishes at a critical point."""
    if old is None or old == new:
        return lam
    a, b = old.row_slices(), new.row_slices()
    out = np.zeros(new.n_g)
    for name in ("chord", "norm"):
        if a[name].stop - a[name].start == b[name].stop - b[name].start:
            out[b[name]] = lam[a[name]]
    return out


@dataclass
class Direction:
    """The first-order change of the solution along one scalar."""

    scalar: Scalar
    stencil: Stencil
    scenes: list[Scene]  # the scene at each stencil offset
    setups: list[DiscreteProblem]
    dx: np.ndarray
    dlam: np.ndarray
    broken: list[str] = field(default_factory=list)  # symmetries the change breaks (held by the gauge)


class Linearisation:
    """A converged solve prepared for derivatives: its discrete problem with the gauges chosen
    on the solution, and the bordered KKT matrix factorised once for every scalar."""

    def __init__(self, scene: Scene, result: VariationalResult, *, stability=None, check: bool = True):
        """``stability``: the result's labels where computed (else computed here); ``check``
        False skips the singularity test (a fit's inner iterations; a singular matrix still
        fails its factorisation)."""
        if not result.converged or result.x is None:
            raise Unavailable("the variational solve did not converge: there is nothing to differentiate")
        self.scene = base_scene(scene)
        self.q_ref = np.array(result.equilibrium.q)
        setup = discrete_problem(self.scene, self.q_ref, scales=result.scales)  # the units of result.x, lam_g
        if not hasattr(setup.problem, "x"):  # generated C (solver.compiled) has no graph to differentiate
            setup = replace(setup, problem=problem_for(setup.layout)[0])
        if setup.layout.n_x != len(result.x):
            raise Unavailable("the solution does not fit the problem of its own scene")
        self.setup = setup
        self.kkt = kkt = KKTSystem.of(setup.problem)
        x, p = np.array(result.x, float), setup.p
        lam = _carried(np.asarray(result.lam_g, float), result.layout, setup.layout)
        F, gscale = kkt.residual(x, lam, p)
        tol = solver_tol(scene)
        if not np.max(np.abs(F), initial=0.0) <= 10 * tolerance(tol, gscale):
            # the gauges re-chosen on the solution hold another node: Newton carries it over
            nr = newton(kkt, x, lam, p, tol=tol, gauges=setup.gauges)
            if not nr.converged:
                raise Unavailable(f"the solution could not be carried into gauges chosen on itself: {nr.message}")
            x, lam = nr.x, nr.lam
        self.x, self.lam = x, lam
        self.result = result
        self.stability = stability if stability is not None or not check else self._stability()
        self.lowest_eigenvalue, self.singular, self.message = self._conditioning()
        n = kkt.n_x + kkt.n_g
        G = kkt.generators(x, p, setup.gauges)
        self.borders = G.shape[1]
        cols = [pad(G[:, j], n) for j in range(G.shape[1])]
        self.lu = None
        if not self.singular:
            try:
                self.lu = splu(augmented(kkt.triplets(x, lam, p), n, cols, cols))
            except RuntimeError:  # SuperLU: exactly singular
                self.singular = True
                self.message = "the KKT matrix of the solution is singular (a fold or a bifurcation): no derivatives exist"

    def _stability(self):
        from ..stability import stability_at

        # the NLP is in the scene's scales (rodopt.scene.scales): eigenvalues back in K/L^2
        st = stability_at(self.setup.problem, self.x, self.setup.p, self.lam, self.setup.gauges)
        return st.in_units(self.setup.scales.force, self.setup.scales.length)

    def _conditioning(self) -> tuple[float | None, bool, str]:
        st = self.stability
        vals = [abs(v) for v in (st.smallest_eigenvalues if st is not None else [])]
        if not vals:
            return None, False, ""
        lowest = float(min(vals))
        limit = SINGULAR_FACTOR * st.zero_tolerance
        if lowest <= limit:
            return lowest, True, (f"the reduced Hessian is singular (its eigenvalue nearest zero, {lowest:.3g}, is within "
                                  f"{limit:.3g} of zero): the equilibrium is at a fold or a bifurcation, where the "
                                  "answer does not depend differentiably on the scene; no derivatives are given")
        return lowest, False, ""

    # -- one scalar ---------------------------------------------------------------------
    def _probe(self, path: str, value: float):
        base = self.setup

        def at(t: float):
            if t == 0:
                return self.scene, base, []
            scene_t = scene_at(self.scene, path, value + t, hold_table=True)
            sup_t, broken = held_supports(supports_of(scene_t), base.sup)
            setup_t = discrete_problem(scene_t, self.q_ref, sup=sup_t, scales=base.scales)  # one unit system
            if setup_t.layout != base.layout:
                raise Unavailable(f"changing {path} changes what the discrete problem models "
                                  f"(gauges {[g['symmetry'] for g in setup_t.gauges]})")
            return scene_t, setup_t, broken

        return at

    def direction(self, path: str, *, key: str = "sensitivities", order: int = 4) -> Direction:
        """The change of the solution along the scalar at ``path``; ``order`` 2 takes half the
        scenes at a step of 1e-5 (a fit's Jacobian: error ~1e-10 relative)."""
        if self.singular:
            raise Unavailable(self.message)
        sc = scalar(self.scene, path, key=key)
        step = sc.step if order == 4 else 1e-2 * sc.step
        st, probes = stencil(self._probe(path, sc.value), step, key=path, order=order)
        scenes, setups, broken = zip(*probes)
        dp = st.apply([s.p for s in setups])
        kkt = self.kkt
        rhs = -kkt.residual_dp(self.x, self.lam, self.setup.p, dp)
        d = self.lu.solve(np.concatenate([rhs, np.zeros(self.borders)]))
        if not np.all(np.isfinite(d)):
            raise Unavailable("the KKT solve gave no finite derivative (the matrix is numerically singular)")
        return Direction(scalar=sc, stencil=st, scenes=list(scenes), setups=list(setups), dx=d[: kkt.n_x],
                         dlam=d[kkt.n_x:kkt.n_x + kkt.n_g], broken=sorted({b for bs in broken for b in bs}))

    def point(self, direction: Direction, t: float) -> VariationalResult:
        """The first-order solution at offset t of the direction's stencil (one of its points)."""
        i = direction.stencil.offsets.index(t)
        return result_at(direction.scenes[i], direction.setups[i], self.x + t * direction.dx,
                         self.lam + t * direction.dlam, status="linearised", converged=True, iterations=0, seconds=0.0)

    def derivative(self, direction: Direction, fn: Callable[[VariationalResult], Any]) -> np.ndarray | dict[str, np.ndarray]:
        """d/dvalue of fn(VariationalResult) along the direction: an array, or a dict of them."""
        values = [fn(self.point(direction, t)) for t in direction.stencil.offsets]
        if isinstance(values[0], dict):
            return {k: direction.stencil.apply([v[k] for v in values]) for k in values[0]}
        return direction.stencil.apply(values)
