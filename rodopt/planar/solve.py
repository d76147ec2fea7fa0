"""Scene -> planar energy -> Newton -> the 3-D VariationalResult of the same discretisation.

The answer is handed to the rest of the pipeline as the spatial model's would be: the frames
q_k = exp(theta_k e/2) q_ref, the multipliers of the held chord (the force) and of |q_k| = 1
(from the 3-D gradient at the solution, rodopt.planar.spatial), the layout, gauges and
parameters of the spatial problem, so that stability, sensitivities, sweeps and warm starts
read it unchanged (and build the spatial CasADi problem only if they need it).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..constitutive import constitutive_of
from ..scene.loads import load_model
from ..scene.scales import Scales, scales_of, stiffness_values
from ..scene.schema import Scene
from ..scene.supports import supports_of
from ..variational import loads as element_loads
from ..variational import solve as vs
from ..variational.mesh import Mesh, scene_mesh
from ..variational.nlp import parameter_layout
from . import newton, spatial
from .energy import PlanarEnergy
from .model import Plane, plane_of, quick_reason

if TYPE_CHECKING:
    from ..scene.supports import Supports


def _table(field) -> np.ndarray:
    return np.atleast_2d(np.asarray(field.constant if field.constant is not None else field.values, float))


def planar_setup(scene: Scene, guess: np.ndarray | None = None) -> tuple:
    """(plane or None, why not, supports, mesh, K, uhat, q0, guess_info): what deciding on the
    model needs; q0 is the start the spatial model would take (the default guess, or ``guess``),
    guess_info what the spatial solve would record of it (result.guess).

    From the default start it is a function of the (frozen) scene alone, so it is worked out
    once per scene, as its supports and loads are (rodopt.scene.supports.supports_of), its
    arrays read-only: a repeated solve of one scene does not build its mesh, start and plane
    again."""
    if guess is None:
        cached = _cached(scene)
        if "setup" in cached:
            return cached["setup"]
    out = _setup(scene, guess)
    if guess is None:
        _read_only(out)
        cached["setup"] = out
    return out


def _cached(scene: Scene) -> dict:
    """The scene's own store of the planar model's set-up (created empty)."""
    private = scene.__pydantic_private__ or {}
    store = private.get("_planar")
    if store is None:
        store = {}
        scene._planar = store
    return store


def _read_only(*items) -> None:
    """Mark the arrays among ``items`` (in tuples, dicts, the fields of a Plane or Mesh) read-only:
    what is kept on a scene is shared by every solve of it, and none may change it."""
    from dataclasses import fields, is_dataclass

    for x in items:
        if isinstance(x, np.ndarray):
            x.setflags(write=False)
        elif isinstance(x, (tuple, list)):
            _read_only(*x)
        elif isinstance(x, dict):
            _read_only(*x.values())
        elif is_dataclass(x) and isinstance(x, (Plane, Mesh)):
            _read_only(*(getattr(x, f.name) for f in fields(x)))


def _setup(scene: Scene, guess: np.ndarray | None) -> tuple:
    sup = supports_of(scene)
    mesh = scene_mesh(scene)
    law = constitutive_of(scene.rod)
    K, uhat = law.element(mesh.nodes)  # (N, 3) each: the diagonal stiffness rows where planar
    uhat_table = _table(scene.rod.intrinsic_strains)
    quick = quick_reason(scene, sup, uhat_table)
    if quick:  # no guess to make: the spatial model will make its own
        return None, quick, sup, mesh, K, uhat, None, {}
    if guess is not None:  # as the spatial solve takes it: onto this mesh and the clamps
        (q0, _), info = vs.given_start(sup, mesh, scene.rod.length, guess), {"source": "given"}
    elif scene.initial_guess.from_ is not None:
        return None, "the start is read from initial_guess.from", sup, mesh, K, uhat, None, {}
    else:
        q0, info = vs.default_start(scene, sup, mesh, law, K, uhat)  # the spatial solve's start
    weights = element_loads.element_weights(sup, load_model(scene), mesh.nodes)
    plane, why = plane_of(scene, sup, uhat_table, q0, weights)
    return plane, why, sup, mesh, K, uhat, q0, {"source": "default", **info} if guess is None else info


def energy_of(plane: Plane, mesh: Mesh, K: np.ndarray, uhat: np.ndarray, sc: Scales) -> PlanarEnergy:
    """The planar energy in the scene's scales (rodopt.scene.scales), as the spatial NLP takes
    its numbers: h/L, K/K0, u^ L, loads by K0/L^2, the chord by L; the energy comes out in
    K0/L and the chord multipliers nu in K0/L^2, whatever the scene's units."""
    a = plane.axis
    L, F = sc.length, sc.force
    return PlanarEnergy(h=mesh.h / L, K=K[:, a] / sc.stiffness, ubar=plane.sign * uhat[:, a] * L,
                        load=np.asarray(plane.load) / sc.stiffness * L * L, rows=plane.rows,
                        target=np.asarray(plane.target) / L)


def moment_scale(scene: Scene, sup: Supports, sc: Scales) -> float:
    """The moment the planar Newton's residual is measured against, in K0/L: the stiffest
    bending (K_max/K0) or the end loads' F L^2/K0, whichever is larger."""
    K = float(stiffness_values(scene.rod).max())
    forces = max(np.linalg.norm(sup.end_force), np.linalg.norm(sup.start_force))
    return max(K / sc.stiffness, forces / sc.stiffness * sc.length * sc.length)


def solve_planar(scene: Scene, setup: tuple | None = None, *, minimise: bool | None = None) -> vs.VariationalResult | None:
    """The planar model's solve of a planar scene (None where the scene is not planar).
    A result that did not converge is returned as such (the caller may try the spatial model)."""
    t0 = time.perf_counter()
    plane, why, sup, mesh, K, uhat, q0, guess_info = setup if setup is not None else planar_setup(scene)
    if plane is None:
        return None
    sc = scales_of(scene.rod)
    energy = energy_of(plane, mesh, K, uhat, sc)
    theta0 = np.array(plane.theta_guess, float)
    free = np.ones(len(theta0), bool)
    if plane.theta_start is not None:
        theta0[0], free[0] = plane.theta_start, False
    if plane.theta_end is not None:
        theta0[-1], free[-1] = plane.theta_end, False
    if minimise is None:
        minimise = scene.solver.method != "newton"
    t_solve = time.perf_counter()
    out = newton.solve(energy, theta0, free, minimise=minimise, max_iter=max(scene.solver.max_iter, 1),
                       moment_scale=moment_scale(scene, sup, sc))
    solve_seconds = time.perf_counter() - t_solve
    # the statuses of the spatial routes, so that what reads them need not know the model:
    # converged to solver.tol as a minimiser (Ipopt's word) or as Newton (solver.method: newton)
    done = "Solve_Succeeded" if minimise else "Newton_Converged"
    result = embed(scene, plane, sup, mesh, K, uhat, q0, out.theta, out.nu, guess=guess_info, status=done if out.converged else
                   "Planar_Newton_Failed", converged=out.converged, iterations=out.iterations, seconds=solve_seconds,
                   message="converged" if out.converged else f"not converged: planar Newton: {out.message}",
                   total_seconds=time.perf_counter() - t0)
    result.plane = plane
    result.planar = {"plane": plane.to_dict(), "newton_residual": out.residual, "inertia_corrections": out.corrections,
                     "residual_history": out.history}
    return result


def lam_chord(plane: Plane, sup: Supports, nu: np.ndarray) -> np.ndarray:
    """The spatial model's chord multipliers from the planar ones (both in K0/L^2): sum_j
    lam_j e_j projected on the plane is R^T nu, and the force along e vanishes (the reflection
    symmetry)."""
    comps = list(sup.chord_components)
    if not comps:
        return np.zeros(0)
    t, b, e = plane.t, plane.b, plane.normal
    M = np.array([[t[j] for j in comps], [b[j] for j in comps], [e[j] for j in comps]])
    rhs = np.r_[plane.rows.T @ nu if len(plane.rows) else np.zeros(2), 0.0]
    return np.linalg.lstsq(M, rhs, rcond=None)[0]


def embed(scene: Scene, plane: Plane, sup: Supports, mesh: Mesh, K: np.ndarray, uhat: np.ndarray, q0: np.ndarray,
          theta: np.ndarray, nu: np.ndarray, guess: dict | None = None, **status) -> vs.VariationalResult:
    """The VariationalResult of the spatial discretisation at the planar solution theta, nu
    (nu in K0/L^2): x, lam_g and p in the scene's scales, as the spatial solve leaves them, so
    that the post-processing, the resolution guard and the stability label are the same."""
    law = constitutive_of(scene.rod)
    sc = scales_of(scene.rod)
    store = _cached(scene)
    default = "setup" in store and store["setup"][6] is q0  # the scene's default start: its layout is kept too
    if default and "layout" in store:
        layout, gauges, values, r_guess, p = store["layout"]
    else:
        scaled = law.scaled(sc.length, sc.stiffness)
        layout, gauges, values, r_guess = vs.spatial_layout(sup, mesh, q0, scaled, sc, load_model(scene))
        p = parameter_layout(layout).pack(values)
        if default:
            _read_only(values, r_guess, p)
            store["layout"] = (layout, gauges, values, r_guess, p)
    gauges = [dict(g) for g in gauges]
    p = p.copy()
    q = plane.frames(theta)
    if sup.start_clamp is not None:
        q[0] = sup.start_clamp  # literally, not to rounding
    if sup.end_clamp is not None:
        q[-1] = sup.end_clamp
    lam = lam_chord(plane, sup, nu)
    coeff = values["w"].T.copy()
    for j, c in zip(sup.chord_components, lam):
        coeff[:, j] += c
    da, db = spatial.element_gradients(q, values["h"], values["material"].T, values["uhat"].T, coeff)
    grad = spatial.node_sum(da, db)
    mu = -0.5 * np.sum(grad * q, 1)  # grad + 2 mu q = 0 along q_k (|q_k| = 1)
    rows = layout.row_slices()
    lam_g = np.zeros(layout.n_g)
    lam_g[rows["chord"]] = lam
    lam_g[rows["norm"]] = mu[layout.free_nodes]
    x = q[layout.free_nodes].ravel()
    setup = vs.DiscreteProblem(sup, mesh, K, uhat, layout, None, p, gauges, 0.0, constitutive=law, scales=sc,
                               r_guess=r_guess)
    result = vs.result_at(scene, setup, x, lam_g, guess={**(guess or {"source": "default"}), "model": "planar"},
                          build_seconds=0.0, **status)
    result.q_guess = q0
    result.model = "planar"
    if result.converged:  # the spatial solve's note where the answer lies far from its start
        vs.note_distance_from_guess(result, sup, mesh, r_guess)
    return result
