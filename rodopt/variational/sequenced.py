"""Mesh sequencing, the default route on fine meshes: Ipopt on a coarse mesh (its line search
and inertia correction are the globalisation), the solution carried to the fine mesh, and
Newton there on the first-order conditions, each step one banded LU with a few dense
borders (rodopt.variational.banded) of derivatives in numpy (rodopt.variational.numeric):
O(N) per iteration and no CasADi graph of the fine mesh.

The fine start: the coarse node frames interpolated along the rod by a not-a-knot cubic spline
and normalised (rodopt.variational.guess.interpolated_guess, onto the clamps: piecewise linear,
every coarse node would be a kink whose slope jump the fine equations see whole); the chord multipliers (the
force, in K0/L^2 on any mesh) carried over; each node's unit-norm multiplier the least-squares
one of its own residual, mu_k = -(grad_k . q_k) / (2 |q_k|^2). Newton stops on the measure and
tolerance of every solve (rodopt.variational.kkt.optimality against solver.tol, the default one
yielding to the rounding floor of the mesh, as in the polish). Where the coarse solve fails,
or Newton does not converge, the caller solves the fine mesh with Ipopt as before: this route
never gives a worse answer, only a faster one.
"""

from __future__ import annotations

import logging
import time
from typing import TYPE_CHECKING

import numpy as np

from ..scene.schema import Scene
from ..threads import small_pages
from . import banded

if TYPE_CHECKING:
    from .kkt import KKTSystem
    from .solve import VariationalResult

log = logging.getLogger("rodopt.variational")

SEQUENCE_FROM = 1000  # elements: below, Ipopt on the mesh itself costs less than a coarse solve and Newton (hard case 9 at 1,000: 0.15 s against 0.22 s first call)
COARSE_PER_FINE = 50  # the coarse mesh: N / 50 elements, between these two
COARSE_MIN, COARSE_MAX = 200, 2000
MAX_NEWTON = 12


def coarse_elements(N: int) -> int:
    """The elements of the coarse solve that starts a fine one of N elements."""
    return int(min(COARSE_MAX, max(COARSE_MIN, N // COARSE_PER_FINE)))


def applies(scene: Scene, *, guess: np.ndarray | None, lam_g: np.ndarray | None, ipopt_overrides: dict | None,
            scales: object | None) -> bool:
    """Whether a solve takes this route: a fine mesh, the default start and the default
    (Ipopt) method, no options of the Ipopt solve itself."""
    d, s = scene.discretisation, scene.solver
    return (d.elements >= SEQUENCE_FROM and guess is None and lam_g is None and not ipopt_overrides and scales is None
            and scene.initial_guess.from_ is None and d.coarse_to_fine is None and s.method == "ipopt"
            and not s.compiled and not s.ipopt and s.max_seconds is None)


def solve_sequenced(scene: Scene, *, progress: bool = False) -> tuple[VariationalResult | None, str | None]:
    """The VariationalResult of the route above, or (None, why) where it cannot give the answer
    (the caller then solves with Ipopt on the fine mesh)."""
    with small_pages():
        return _solve_sequenced(scene, progress=progress)


def _solve_sequenced(scene: Scene, *, progress: bool) -> tuple[VariationalResult | None, str | None]:
    from ..constitutive import constitutive_of
    from ..scene.supports import supports_of
    from .guess import interpolated_guess
    from .kkt import NEAR_SOLUTION, KKTSystem, acceptance, newton, polish
    from .mesh import scene_mesh
    from .solve import discrete_problem, note_distance_from_guess, result_at, solve_variational

    t0 = time.perf_counter()
    N = scene.discretisation.elements
    M = coarse_elements(N)
    coarse_scene = scene.with_elements(M)
    coarse = solve_variational(coarse_scene, progress=progress)
    if coarse.status in NEAR_SOLUTION:
        coarse = polish(coarse_scene, coarse)
    if not coarse.converged:
        return None, f"the coarse solve on {M} elements: {coarse.message}"
    t_coarse = time.perf_counter() - t0

    sup, mesh = supports_of(scene), scene_mesh(scene)
    law = constitutive_of(scene.rod)
    rows, uhat = law.element(mesh.nodes)
    q0, notes = interpolated_guess(sup, coarse.equilibrium.s, coarse.equilibrium.q, mesh, cubic=True)
    setup = discrete_problem(scene, q0, sup=sup, mesh=mesh, material=(rows, uhat))
    lay, problem, p = setup.layout, setup.problem, setup.p
    kkt = KKTSystem.of(problem)
    x0 = q0[lay.free_nodes].ravel()
    lam0, F0 = start_multipliers(kkt, coarse, x0, p)

    tol, floor, limit, met = acceptance(scene, N)
    t_solve = time.perf_counter()
    try:
        nr = newton(kkt, x0, lam0, p, tol=limit, max_iter=MAX_NEWTON, gauges=setup.gauges, progress=progress, start=F0)
    finally:
        banded.release()
    solve_seconds = time.perf_counter() - t_solve
    if not nr.converged:
        return None, f"Newton on {N} elements from the solution on {M}: {nr.message}"
    reached = nr.optimality  # a converged NewtonResult carries it (kkt.newton)
    message = (f"converged: Ipopt on {M} elements ({coarse.iterations} iterations), then {nr.iterations} Newton "
               f"iterations on the first-order conditions on {N} elements: {met(reached)}")
    guess_info = {"source": f"mesh sequencing from {M} elements", "coarse_elements": M,
                  "coarse_iterations": coarse.iterations, "coarse_status": coarse.status, "coarse_seconds": t_coarse}
    result = result_at(scene, setup, nr.x, nr.lam, status=SEQUENCED, converged=True, iterations=nr.iterations,
                       seconds=solve_seconds, message=message, build_seconds=setup.build_seconds,
                       total_seconds=time.perf_counter() - t0, guess=guess_info)
    result.optimality = {"solver_status": SEQUENCED, "reached": reached, "requested": tol, "rounding_floor": floor,
                         "measure": "max |grad L, g| / max(1, max |grad f|), in the scene's scales",
                         "newton_iterations": nr.iterations, "final": reached}
    result.notes += notes
    result.q_guess = q0
    if result.converged:
        note_distance_from_guess(result, sup, mesh, setup.r_guess)
    return result, None


# The status of a converged solve by this route: Newton's iterations counted (VariationalResult.solver)
SEQUENCED = "Newton_Converged_From_Coarse_Mesh"


def start_multipliers(kkt: KKTSystem, coarse: VariationalResult, x0: np.ndarray,
                      p: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, float]]:
    """The multipliers at the fine start: the tangent rows' (the force) from the coarse solve,
    the gauges' zero, each unit norm's the least-squares one of its node's residual; and
    ``kkt.residual`` there (the unit norms' multipliers enter F only as 2 q_k mu_k in the q-rows)."""
    lay = kkt.problem.layout
    rows = lay.row_slices()
    lam = np.zeros(lay.n_g)
    crow = coarse.layout.row_slices()
    for name in ("chord", "position_gauge"):
        a, b = rows[name], crow[name]
        if a.stop - a.start == b.stop - b.start:
            lam[a] = coarse.lam_g[b]
    F, gscale = kkt.residual(x0, lam, p)  # with mu = 0: grad f + J_t^T lam_t
    g = F[:lay.n_x].reshape(-1, 4)
    q = x0.reshape(-1, 4)
    mu = lam[rows["norm"]] = -np.sum(g * q, 1) / (2 * np.sum(q * q, 1))
    g += 2 * q * mu[:, None]  # F at lam: the norms' columns of J^T lam added (their rows of F are g, unchanged)
    return lam, (F, gscale)
