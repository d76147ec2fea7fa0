"""Scene -> discrete energy -> Ipopt -> Equilibrium, with the solver's verdict kept as data."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..cache import Built
from ..constitutive import Constitutive, constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.loads import LoadModel, gauge_along, load_model
from ..scene.scales import Scales, min_bending_stiffness, scales_of
from ..scene.schema import Scene
from ..scene.supports import Supports, supports_of
from . import loads
from .compiled import compiled_problem
from .elements import B_JL, ORDER, legendre, strains, tangents
from .guess import default_guess, interpolated_guess, onto_clamps
from .mesh import Mesh, scene_mesh
from .nlp import Layout, Problem
from .numeric import NumericProblem
from .options import check_ipopt_options
from .resolution import Resolution, finite, resolution, wavenumber
from . import sequenced

log = logging.getLogger("rodopt.variational")

try:
    # Every solve needs Ipopt: load CasADi's plugin (and MUMPS) with rodopt, ~2 ms, rather
    # than inside the first solve.
    ca.load_nlpsol("ipopt")
except RuntimeError:  # pragma: no cover - reported by the first solve that needs it
    pass

SUCCESS = "Solve_Succeeded"
# statuses of a solve that converged to a point the mesh does not resolve (rodopt.variational.resolution)
PHASE_SLIP, UNDER_RESOLVED = "Phase_Slip", "Under_Resolved"
_PROBLEMS: "Built[Problem]" = Built(6)


def problem_for(layout: Layout, compiled: bool = False) -> tuple[Problem, float]:
    """The (cached) problem of a layout and the seconds spent building it now (0 if cached);
    ``compiled``: its functions as generated C, from the disk cache (rodopt.variational.compiled).
    On a fine mesh (from SEQUENCE_FROM elements) the problem's derivatives at a point are
    computed in numpy (rodopt.variational.numeric: no CasADi graph for Newton and the stability
    label; Ipopt, where it is still asked for, builds the graph on first use)."""
    if not compiled and layout.elements >= sequenced.SEQUENCE_FROM:
        return _PROBLEMS.get((layout, "numeric"), lambda: NumericProblem(layout))
    return _PROBLEMS.get((layout, compiled), lambda: compiled_problem(layout) if compiled else Problem(layout))


@dataclass
class VariationalResult:
    """The solve of the discrete energy (7.137): Ipopt's (or Newton's) status, the equilibrium (the
    last iterate when not converged), the mesh, iterations, timings, the gauges fixed and notes."""
    scene_name: str
    status: str  # Ipopt's return status
    converged: bool
    message: str
    equilibrium: Equilibrium  # the answer, or the last iterate when not converged
    elements: int
    iterations: int
    build_seconds: float
    solve_seconds: float
    total_seconds: float
    gauges: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    residuals: dict = field(default_factory=dict)
    guess: dict = field(default_factory=dict)
    x: np.ndarray | None = None  # the NLP primal and dual solution, for warm starts
    lam_g: np.ndarray | None = None
    layout: Layout | None = None
    p: np.ndarray | None = None  # the NLP parameters (numbers of the scene in its scales, gauges chosen on the guess)
    stability: object | None = None  # rodopt.stability.Stability, when computed
    model: str = "spatial"  # or "planar": solved with one angle per node (rodopt.planar)
    planar: dict | None = None  # the planar model's plane and Newton record
    scales: Scales | None = None  # the units x, lam_g and p are in (rodopt.scene.scales)
    resolution: Resolution | None = None  # the resolution guard of the solution (rodopt.variational.resolution)
    solver_status: str | None = None  # Ipopt's (or Newton's) own status, where ``status`` is the guard's
    warnings: list[str] = field(default_factory=list)  # notes the user must see (the CLI prints them)
    optimality: dict | None = None  # where Ipopt stopped short of solver.tol: what it reached
    q_guess: np.ndarray | None = None  # the start the solve was given (node frames)

    @property
    def solver(self) -> str:
        """Which solver's iterations ``iterations`` counts: Newton (solver.method: newton) or Ipopt."""
        return "Newton" if str(self.status).startswith("Newton") else "Ipopt"

    def to_dict(self) -> dict:
        """result.json's variational: status, message, elements, energy, the force and moments, end
        positions and frame, iterations, timings, gauges and notes."""
        e = self.equilibrium
        return {
            "status": self.status,
            "solver_status": self.solver_status or self.status,
            "converged": self.converged,
            "message": self.message,
            "elements": self.elements,
            "energy": float(e.energy),
            "total_energy": float(e.extras.get("total_energy", np.nan)),
            "force": e.force.tolist(),
            "end_force": e.n_along[-1].tolist(),
            "start_moment": e.start_moment.tolist(),
            "end_moment": e.end_moment.tolist(),
            "start_position": e.start_position.tolist(),
            "end_position": e.end_position.tolist(),
            "start_quaternion": e.q[0].tolist(),
            "end_quaternion": e.end_quaternion.tolist(),
            "iterations": self.iterations,
            "seconds": self.total_seconds,
            "build_seconds": self.build_seconds,
            "solve_seconds": self.solve_seconds,
            "gauges": self.gauges,
            "notes": self.notes,
            "residuals": self.residuals,
            "initial_guess": self.guess,
            "warnings": self.warnings,
            "order": ORDER,
            "model": self.model,
            **({"planar": {k: v for k, v in self.planar.items() if k != "residual_history"}} if self.planar else {}),
            "scales": self.scales.to_dict() if self.scales is not None else None,
            "resolution": self.resolution.to_dict() if self.resolution is not None else None,
            **({"optimality": self.optimality} if self.optimality is not None else {}),
            **({"stability": self.stability.to_dict()} if self.stability is not None else {}),
        }


# -- gauges ------------------------------------------------------------------------------


def _gauges(sup: Supports, mesh: Mesh, q_guess: np.ndarray, r_guess: np.ndarray):
    """Constraints removing the scene's continuous symmetries, chosen on the guess."""
    N = mesh.elements
    params: dict = {}
    frame_nodes, frame_vectors, described = [], [], []
    position_gauge = None
    first_free = 0  # spin and rigid rotations exist only without clamps, so node 0 is free
    if sup.spin:
        v = quat.multiply(q_guess[first_free], np.array([0.0, 0.0, 1.0, 0.0]))
        frame_nodes.append(first_free)
        frame_vectors.append(v)
        described.append({"symmetry": "spin", "kind": "frame", "node": first_free})
    turning = [(name, a, p) for name, a, p in (("rigid rotation", sup.rotation_axis, sup.rotation_point),
                                               ("counter-spin", sup.counter_axis, sup.counter_point)) if a is not None]
    for name, a, p in turning:  # at most one: the first needs no clamp, the second a clamp
        # hold the interior node farthest from the axis: the gauge is the better conditioned
        # the more the orbit moves it (an S-shaped guess crosses the axis at mid-length)
        offs = r_guess[1:N] - p
        perps = offs - np.outer(offs @ a, a)
        c = 1 + int(np.argmax(np.linalg.norm(perps, axis=1))) if N > 1 else 0
        perp = perps[c - 1] if N > 1 else np.zeros(3)
        if np.linalg.norm(perp) > 1e-6 * sup.length:
            # the orbit moves node c about the axis: hold it in its half-plane
            b = np.cross(a, perp / np.linalg.norm(perp))
            free_start = ~np.asarray(sup.held_start)
            known = np.nan_to_num(np.where(sup.held_start, sup.start_position, sup.end_position))
            params.update(gauge_before=b, gauge_all=-b * free_start, gauge_target=[np.dot(b, p) - np.dot(b, known)])
            position_gauge = c
            described.append({"symmetry": name, "kind": "position", "node": c, "axis": a.tolist()})
        elif name == "counter-spin":
            # on a guess along the axis the orbit is trivial (turn and spin-back cancel)
            described.append({"symmetry": name, "kind": "none: trivial on the straight guess", "axis": a.tolist()})
        else:
            tangent = quat.d3(q_guess[first_free])
            if sup.spin and np.linalg.norm(np.cross(tangent, a)) < 1e-6:
                described.append({"symmetry": name, "kind": "same as spin on the straight guess", "axis": a.tolist()})
            else:
                frame_nodes.append(first_free)
                frame_vectors.append(quat.multiply(np.r_[a, 0.0], q_guess[first_free]))
                described.append({"symmetry": name, "kind": "frame", "node": first_free, "axis": a.tolist()})
    params["frame_gauge"] = np.array(frame_vectors).T if frame_vectors else np.zeros((4, 0))
    return position_gauge, tuple(frame_nodes), params, described


def _positions(sup: Supports, mesh: Mesh, q: np.ndarray) -> np.ndarray:
    T = mesh.h[:, None] * tangents(q[:-1], q[1:])
    r0 = sup.start_from_chord(T.sum(0))
    return r0 + np.vstack([np.zeros(3), np.cumsum(T, 0)])


# -- the solve ---------------------------------------------------------------------------


class _Monitor(ca.Callback):
    """Called by Ipopt after every iteration: logs progress once a solve has run for a while,
    and stops the solve cleanly (User_Requested_Stop) when the user pressed Ctrl-C."""

    def __init__(self, nx: int, ng: int, np_: int, after: float = 1.0):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.after = after
        self.reset(progress=False)
        self.construct("rodopt_monitor", {})

    def reset(self, *, progress: bool) -> None:
        self.progress = progress
        self.start = time.perf_counter()
        self.count = 0
        self.interrupted = False

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        if n == "lam_p":
            return ca.Sparsity.dense(self.np_)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.count += 1
        if self.interrupted:
            return [1]
        elapsed = time.perf_counter() - self.start
        if self.progress and elapsed > self.after:
            names = ca.nlpsol_out()
            g = np.asarray(arg[names.index("g")]).ravel()
            log.info("  Ipopt iteration %d: energy %.10g, constraint violation %.2e (%.1f s)",
                     self.count, float(arg[names.index("f")]), np.max(np.abs(g)) if g.size else 0.0, elapsed)
        return [0]


@dataclass
class DiscreteProblem:
    """The NLP of a scene with its numbers: layout, cached problem and parameter vector p."""

    sup: Supports
    mesh: Mesh
    material: np.ndarray  # (N, P) element rows of the constitutive law (rodopt.constitutive), physical
    uhat: np.ndarray  # (N, 3) element unstressed strains
    layout: Layout
    problem: Problem
    p: np.ndarray  # in the scene's scales (rodopt.scene.scales): h/L, K/K0, u^ L, loads by K0/L^2
    gauges: list[dict]
    build_seconds: float
    constitutive: Constitutive | None = None  # the law in physical units
    scales: Scales | None = None  # the units of p (default the scene's)
    r_guess: np.ndarray | None = None  # node positions of the frames the gauges were chosen on


def scaled_values(sup: Supports, mesh: Mesh, scaled: Constitutive, sc: Scales, model: LoadModel | None = None) -> dict:
    """The NLP's numbers in the scene's scales: the same dimensionless problem in any units,
    the material rows from the law's scaled copy (``Constitutive.scaled(L, K0)``). The load
    weights w_j (rodopt.variational.loads) are divided by K0 before they are multiplied by
    L^2 (no overflow on the way); without ``model`` they are not computed."""
    L = sc.length
    rows, uhat = scaled.element(mesh.nodes)
    out = {
        "h": mesh.h / L,
        "material": rows.T,
        "uhat": uhat.T,
        "chord_target": sup.chord_target / L,
    }
    if model is not None:
        out["w"] = loads.element_weights(sup, model, mesh.nodes).T / sc.stiffness * L * L
    return out


def spatial_layout(sup: Supports, mesh: Mesh, q0: np.ndarray, scaled: Constitutive, sc: Scales,
                   model: LoadModel) -> tuple[Layout, list[dict], dict, np.ndarray]:
    """The spatial NLP of a scene without its CasADi problem: the layout, the gauges chosen on the
    node frames q0, the parameter values in the scales ``sc`` (``scaled``: the law in them) and
    the node positions r_guess of q0. The spatial solve and the planar model's embedding
    (rodopt.planar) both take it from here."""
    r_guess = _positions(sup, mesh, q0)
    position_gauge, frame_nodes, gauge_params, gauges = _gauges(sup, mesh, q0, r_guess)
    layout = Layout(
        elements=mesh.elements,
        clamp_start=sup.start_clamp is not None,
        clamp_end=sup.end_clamp is not None,
        chord=sup.chord_components,
        position_gauge=position_gauge,
        frame_gauges=frame_nodes,
        law=scaled.law,
    )
    values = {**scaled_values(sup, mesh, scaled, sc, model), **gauge_params}
    if "gauge_target" in values:
        values["gauge_target"] = np.asarray(values["gauge_target"]) / sc.length
    if layout.clamp_start:
        values["q_start"] = sup.start_clamp
    if layout.clamp_end:
        values["q_end"] = sup.end_clamp
    return layout, gauges, values, r_guess


def discrete_problem(scene: Scene, q0: np.ndarray, *, sup: Supports | None = None, mesh: Mesh | None = None,
                     material: tuple | None = None, scales: Scales | None = None) -> DiscreteProblem:
    """Layout, problem and parameters of a scene, the gauges chosen on the node frames q0 (N+1, 4).

    Everything a solve needs but the start; continuation calls it again with the numbers of
    another parameter value and the same gauges (chosen on the same q0). ``scales``: the
    units of p (default the scene's own); a family of scenes (a sweep, a derivative's
    stencil) keeps one, since K0 = min K is not a smooth function of a stiffness."""
    sup = supports_of(scene) if sup is None else sup
    mesh = scene_mesh(scene) if mesh is None else mesh
    law = constitutive_of(scene.rod)
    rows, uhat = law.element(mesh.nodes) if material is None else material
    sc = scales_of(scene.rod) if scales is None else scales
    scaled = law.scaled(sc.length, sc.stiffness)
    layout, gauges, values, r_guess = spatial_layout(sup, mesh, q0, scaled, sc, load_model(scene))
    problem, build_seconds = problem_for(layout, getattr(scene.solver, "compiled", False))
    p = problem.params.pack(values)
    return DiscreteProblem(sup, mesh, rows, uhat, layout, problem, p, gauges, build_seconds, constitutive=law,
                           scales=sc, r_guess=r_guess)


# Below this many elements a solve takes milliseconds: Ctrl-C simply lands when Ipopt
# returns, and the per-iteration callback (a fifth of such a solve) is not worth it.
MONITOR_FROM = 2000


def setup_of(scene: Scene, result: VariationalResult) -> DiscreteProblem:
    """The DiscreteProblem a VariationalResult was solved with (its layout, p and gauges): what
    Newton on its KKT system (rodopt.variational.kkt) starts from."""
    mesh = scene_mesh(scene)
    law = constitutive_of(scene.rod)
    rows, uhat = law.element(mesh.nodes)
    problem, _ = problem_for(result.layout)
    scales = result.scales if result.scales is not None else scales_of(scene.rod)  # the units result.p is in
    return DiscreteProblem(supports_of(scene), mesh, rows, uhat, result.layout, problem, result.p, result.gauges, 0.0,
                           constitutive=law, scales=scales)


def _monitor_of(problem: Problem) -> _Monitor:
    """One monitor per problem, so that its Ipopt solvers stay cached."""
    if getattr(problem, "monitor", None) is None:
        problem.monitor = _Monitor(problem.layout.n_x, problem.layout.n_g, problem.params.size)
    return problem.monitor


@contextlib.contextmanager
def _interruptible(monitor: _Monitor):
    """Ctrl-C during Ipopt (which never returns to Python) is turned into a request to stop
    at the next iteration; KeyboardInterrupt is raised once Ipopt has returned."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        monitor.interrupted = True

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if monitor.interrupted:
        raise KeyboardInterrupt


def default_tol(elements: int) -> float:
    """Ipopt's tol when the scene sets none. Strains (2/h) q_k+1.B q_k carry a rounding error
    of order eps/h, which puts a floor of about 1e-15 N under the dual infeasibility (1.4e-10
    seen at N = 10^5); 1e-10 is reachable below 10^4 elements."""
    return max(1e-10, 1e-14 * elements)


def rounding_floor(elements: int, stiffness_ratio: float) -> float:
    """The first-order residual rounding alone leaves at a solution, in the scaled units
    (K0 = min K): the strain error eps/h of each element becomes a moment error K_i eps N,
    largest for the stiffest K_i, so the floor of default_tol grows by K_max/K_min (5.2e-9
    measured on the steel strip, N = 20,000 and K2/K1 = 1600, against 3.2e-7 here)."""
    return 1e-14 * elements * max(1.0, stiffness_ratio)


def ipopt_options(scene: Scene) -> dict:
    """The Ipopt options of a scene's solve: its print level, tolerance (default by the mesh),
    iteration and time limits, the ordering and dual step choices below, and solver.ipopt_options on
    top."""
    opts = {
        "print_level": scene.solver.print_level,
        "sb": "yes",
        "tol": scene.solver.tol if scene.solver.tol is not None else default_tol(scene.discretisation.elements),
        "max_iter": scene.solver.max_iter,
        # QAMD copes with the few dense chord rows; the default ordering does not (5x at 10^5)
        "mumps_pivot_order": 6,
        # Full dual steps: the chord multiplier (the force) can be 10^4 times its start value
        # (a curved rod pulled straight); tied to short primal steps it crawls (726 iterations
        # against 28 on such a scene; never worse on the configs).
        "alpha_for_y": "full",
    }
    if scene.solver.max_seconds is not None:
        opts["max_wall_time"] = scene.solver.max_seconds
    check_ipopt_options(scene.solver.ipopt)
    opts.update(scene.solver.ipopt)
    return opts


def solve_variational(
    scene: Scene,
    *,
    guess: np.ndarray | None = None,
    lam_g: np.ndarray | None = None,
    progress: bool = False,
    ipopt_overrides: dict | None = None,
    scales: Scales | None = None,
) -> VariationalResult:
    """Solve the discrete energy of a scene. ``guess`` is q at the nodes, (N+1, 4).

    Never raises for numerical trouble: overflow or NaN (extreme scenes, a bad guess) ends as
    a result with Ipopt's status, not converged.
    """
    with np.errstate(all="ignore"):
        return _solve(scene, guess=guess, lam_g=lam_g, progress=progress, ipopt_overrides=ipopt_overrides,
                      scales=scales)


def given_start(sup: Supports, mesh: Mesh, length: float, guess: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """A start given as node frames (k, 4), equally spaced along the rod of ``length``, on this
    mesh and onto the clamps: (q0 (N+1, 4), notes on what was changed)."""
    q0 = np.asarray(guess, float)
    if q0.shape != (mesh.elements + 1, 4):
        return interpolated_guess(sup, np.linspace(0, length, len(q0)), q0, mesh)
    return onto_clamps(sup, mesh.nodes, q0)


def default_start(scene: Scene, sup: Supports, mesh: Mesh, law: Constitutive, rows: np.ndarray,
                  uhat: np.ndarray) -> tuple[np.ndarray, dict]:
    """The scene's default start (initial_guess.mode etc., rodopt.variational.guess) on the mesh,
    with the law's element rows: (q0 (N+1, 4), what result.guess records of it)."""
    ig = scene.initial_guess
    return default_guess(sup, mesh, uhat, law.law.diagonal(rows), mode=ig.mode, bend_direction=ig.bend_direction,
                         amplitude=ig.amplitude, along=load_model(scene).total())


def _solve(scene, *, guess, lam_g, progress, ipopt_overrides, scales=None) -> VariationalResult:
    fallback = None
    if sequenced.applies(scene, guess=guess, lam_g=lam_g, ipopt_overrides=ipopt_overrides, scales=scales):
        result, fallback = sequenced.solve_sequenced(scene, progress=progress)
        if result is not None:
            return result
        log.info("%s: mesh sequencing: %s; Ipopt on %d elements", scene.name, fallback, scene.discretisation.elements)
    t_start = time.perf_counter()
    sup = supports_of(scene)
    N = scene.discretisation.elements
    mesh = scene_mesh(scene)
    law = constitutive_of(scene.rod)
    rows, uhat = law.element(mesh.nodes)
    guess_info: dict = {}
    coarse_seconds = 0.0

    guess_notes: list[str] = []
    if guess is not None:
        q0, guess_notes = given_start(sup, mesh, scene.rod.length, guess)
        guess_info["source"] = "given"
    elif scene.initial_guess.from_ is not None:
        from ..scene.guess_file import read_solution

        saved = read_solution(scene.initial_guess.from_)
        q0, guess_notes = interpolated_guess(sup, saved["s"], saved["q"], mesh)
        guess_info["source"] = f"from {scene.initial_guess.from_}"
    elif scene.discretisation.coarse_to_fine is not None and scene.discretisation.coarse_to_fine < N:
        M = scene.discretisation.coarse_to_fine
        coarse = _solve(scene.with_elements(M), guess=None, lam_g=None, progress=progress, ipopt_overrides=ipopt_overrides)
        coarse_seconds = coarse.total_seconds
        if not coarse.converged:
            log.warning("coarse solve on %d elements did not converge (%s); using its last iterate", M, coarse.status)
        q0, guess_notes = interpolated_guess(sup, coarse.equilibrium.s, coarse.equilibrium.q, mesh)
        guess_info.update(source=f"coarse-to-fine from {M} elements", coarse_seconds=coarse_seconds,
                          coarse_iterations=coarse.iterations, coarse_status=coarse.status)
    else:
        q0, info = default_start(scene, sup, mesh, law, rows, uhat)
        guess_info.update(source="default", **info)
    for note in guess_notes:
        log.warning("%s: %s", scene.name, note)

    setup = discrete_problem(scene, q0, sup=sup, mesh=mesh, material=(rows, uhat), scales=scales)
    layout, problem, p = setup.layout, setup.problem, setup.p
    build_seconds = setup.build_seconds

    opts = ipopt_options(scene)
    if ipopt_overrides:
        opts.update(ipopt_overrides)
    monitor = _monitor_of(problem) if layout.elements >= MONITOR_FROM else None
    if monitor is not None:
        monitor.reset(progress=progress)
    t_build = time.perf_counter()
    solver = problem.solver(opts, callback=monitor)
    build_seconds += time.perf_counter() - t_build

    x0 = q0[layout.free_nodes].ravel()
    args = {"x0": x0, "p": p, "lbg": 0.0, "ubg": 0.0}
    if lam_g is not None and len(lam_g) == layout.n_g:
        args["lam_g0"] = lam_g
    t_solve = time.perf_counter()
    try:
        with _interruptible(monitor) if monitor is not None else contextlib.nullcontext():
            sol = solver(**args)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iterations = int(stats.get("iter_count", -1))
    except RuntimeError as e:  # CasADi raises on evaluation errors it cannot recover from
        sol = {"x": ca.DM(x0), "lam_g": ca.DM.zeros(layout.n_g)}
        status, iterations = f"Error: {str(e).splitlines()[0]}", -1
    solve_seconds = time.perf_counter() - t_solve

    x = np.asarray(sol["x"]).ravel()
    converged = status == SUCCESS and bool(np.all(np.isfinite(x)))
    result = result_at(scene, setup, x, np.asarray(sol["lam_g"]).ravel(), status=status, converged=converged,
                       iterations=iterations, seconds=solve_seconds,
                       message="converged" if converged else _failure_message(status, scene),
                       build_seconds=build_seconds, total_seconds=time.perf_counter() - t_start, guess=guess_info)
    result.notes += guess_notes
    result.warnings += guess_notes
    if fallback is not None:
        result.notes.append(f"mesh sequencing did not give the answer ({fallback}): solved by Ipopt on the mesh itself")
    result.q_guess = q0
    if result.converged:
        note_distance_from_guess(result, sup, mesh, setup.r_guess)
    return result


def result_at(
    scene: Scene,
    setup: DiscreteProblem,
    x: np.ndarray,
    lam_g: np.ndarray,
    *,
    status: str,
    converged: bool,
    iterations: int,
    seconds: float,
    message: str | None = None,
    build_seconds: float | None = None,
    total_seconds: float | None = None,
    guess: dict | None = None,
) -> VariationalResult:
    """A VariationalResult for a point (x, lam_g) of ``setup``, found by Ipopt or by another
    solver (continuation's Newton corrector): the one post-processing."""
    law = setup.constitutive or constitutive_of(scene.rod)
    equilibrium, residuals = _postprocess(scene, setup, law, x, lam_g)
    guard = resolution(equilibrium.q, equilibrium.s,
                       wavenumber(equilibrium.force, equilibrium.u, min_bending_stiffness(scene.rod), scene.rod.length))
    solver_status = status
    message = message or ("converged" if converged else f"not converged: {status}")
    if converged and not guard.resolved:
        # a phase slip or an aliased element is a stationary point of the discrete energy, not
        # a solution of the continuous problem, however well the solver converged
        converged = False
        status = PHASE_SLIP if guard.phase_slip else UNDER_RESOLVED
        message = f"not converged: {guard.problem()} ({solver_status} on {setup.mesh.elements} elements)"
    return VariationalResult(
        scene_name=scene.name,
        status=status,
        solver_status=solver_status,
        resolution=guard,
        converged=bool(converged),
        message=message,
        equilibrium=equilibrium,
        elements=setup.mesh.elements,
        iterations=iterations,
        build_seconds=setup.build_seconds if build_seconds is None else build_seconds,
        solve_seconds=seconds,
        total_seconds=seconds if total_seconds is None else total_seconds,
        gauges=setup.gauges,
        notes=list(setup.sup.notes) + _convexity_notes(law, setup.material, equilibrium),
        residuals=residuals,
        guess={"source": "continuation"} if guess is None else guess,
        x=np.asarray(x, float),
        lam_g=np.asarray(lam_g, float),
        layout=setup.layout,
        p=setup.p,
        scales=setup.scales,
    )


# How far a solve may move from its start before rodopt says the equilibrium found may not be
# the one meant: frames turned by more than 120 deg somewhere, or a node moved by more than L.
# A large-deflection cantilever from the straight start turns its tip by less than 90 deg and
# moves it by less than L; a column that swings round into tension turns by 180 deg and
# moves its end by 2 L.
FAR_ROTATION = 2 * np.pi / 3
FAR_DISPLACEMENT = 1.0  # in units of L


def note_distance_from_guess(result: VariationalResult, sup: Supports, mesh: Mesh,
                             r0: np.ndarray | None = None) -> dict | None:
    """Record how far the solution lies from its start ``result.q_guess`` (node positions
    ``r0``, computed where not given) in ``result.guess["distance"]``, and warn when it is far.
    Frames are compared sign-blind (q and -q are one frame), by geometry.quaternion.frame_angle."""
    q0 = result.q_guess
    if q0 is None or q0.shape != result.equilibrium.q.shape:
        return None
    r0 = _positions(sup, mesh, q0) if r0 is None else r0
    e = result.equilibrium
    L = float(e.s[-1] - e.s[0])
    turned = quat.frame_angle(q0, e.q)
    moved = quat.norms(e.r - r0) / L  # np.linalg.norm's numbers without its dispatch
    k, j = int(turned.argmax()), int(moved.argmax())
    far = bool(turned[k] > FAR_ROTATION or moved[j] > FAR_DISPLACEMENT)
    distance = {"max_rotation": float(turned[k]), "node_of_max_rotation": k, "max_displacement": float(moved[j] * L),
                "node_of_max_displacement": j, "far": far,
                "limits": {"rotation": FAR_ROTATION, "displacement": FAR_DISPLACEMENT * L}}
    result.guess["distance"] = distance
    if far:
        note = (f"far from the guess: the frames turned by up to {np.degrees(turned[k]):.0f} deg (node {k}) and the "
                f"nodes moved by up to {moved[j]:.2f} L (node {j}) from the start: the equilibrium found may not be "
                "the one meant; solver.method: newton converges to the critical point nearest the guess, and "
                "rodopt sweep follows a branch from a state you trust")
        result.notes.append(note)
        result.warnings.append(note)
        log.warning("%s: %s", result.scene_name, note)
    return distance


def _convexity_notes(law: Constitutive, material: np.ndarray, eq: Equilibrium) -> list[str]:
    """Where a solution leaves the strains on which W was checked to be strictly convex."""
    if law.law.explicit:
        return []
    w = eq.extras["u_mid"] - eq.extras["uhat_mid"]
    with np.errstate(all="ignore"):
        low = np.linalg.eigvalsh(law.law.hessian(w, material))[:, 0]
    if np.all(low > 0):
        return []
    j = int(np.argmin(np.where(np.isfinite(low), low, -np.inf)))
    return [f"the solution reaches strains where W is not strictly convex (smallest Hessian eigenvalue {low[j]:.3g} at "
            f"s = {eq.extras['s_mid'][j]:.6g}, w = {np.round(w[j], 6).tolist()}): the moments do not determine the strains "
            "there (7.150), and the Hamiltonian cross-check cannot hold"]


def _failure_message(status: str, scene: Scene) -> str:
    hints = {
        "Maximum_Iterations_Exceeded": f"Ipopt stopped after solver.max_iter = {scene.solver.max_iter} iterations; "
        "raise it, or start closer (initial_guess.from, discretisation.coarse_to_fine)",
        "Maximum_WallTime_Exceeded": f"Ipopt stopped at solver.max_seconds = {scene.solver.max_seconds}",
        "Solved_To_Acceptable_Level": "Ipopt reached only its 'acceptable' tolerance, not solver.tol; "
        "loosen solver.tol or refine the start",
        "Infeasible_Problem_Detected": "Ipopt found the constraints locally infeasible: check the held positions and clamps",
        "Restoration_Failed": "Ipopt's feasibility restoration failed: the start is far from feasible; try initial_guess options",
        "Invalid_Number_Detected": "a function returned NaN or Inf during the solve",
        "Error_In_Step_Computation": "Ipopt could not compute a step (singular KKT system, e.g. redundant constraints)",
    }
    return f"not converged: {status}" + (f" ({hints[status]})" if status in hints else "")


def _postprocess(scene, setup: DiscreteProblem, law: Constitutive, x, lam):
    """The Equilibrium at (x, lam): every product formed in the scaled units, multiplied out at
    the end, so that a scene in extreme units neither overflows nor underflows on the way."""
    sup, mesh, layout = setup.sup, setup.mesh, setup.layout
    sc = setup.scales if setup.scales is not None else scales_of(scene.rod)
    scaled = law.scaled(sc.length, sc.stiffness)
    L = sc.length
    N = mesh.elements
    q = np.empty((N + 1, 4))
    q[layout.free_nodes] = x.reshape(-1, 4)
    if layout.clamp_start:
        q[0] = sup.start_clamp
    if layout.clamp_end:
        q[-1] = sup.end_clamp
    values = scaled_values(sup, mesh, scaled, sc)
    h, material, uhat = values["h"], values["material"].T, values["uhat"].T  # dimensionless
    qa, qb = q[:-1], q[1:]
    T = h[:, None] * tangents(qa, qb)
    chord = T.sum(0)
    r0 = sup.start_from_chord(chord * L)
    walked = np.empty((N + 1, 3))  # 0 and the partial sums of T (np.vstack's rows without its copies)
    walked[0] = 0.0
    np.cumsum(T, 0, out=walked[1:])
    r = r0 + L * walked

    rows = layout.row_slices()
    # Ipopt's L = f + lam.g; int (r' - d3) has multiplier n (7.141), here n(s) with the loads;
    # the multipliers are in K0/L^2, the loads as given
    model = load_model(scene)
    weights = loads.element_weights(sup, model, mesh.nodes)
    chord_lam = lam[rows["chord"]] * sc.force
    n_mid = loads.element_forces(weights, layout.chord, chord_lam)
    n = finite(loads.start_force(sup, model, chord_lam))
    n_along = model.force_along(n, mesh.nodes)

    u_mid = strains(qa, qb, h)
    m_mid = scaled.law.moment(u_mid - uhat, material)
    pa, pb = legendre(qa, qb, h, m_mid, n_mid / sc.force)
    # Discrete conjugate of q at the nodes: the two one-sided transforms differ only along q_k
    # (the norm multiplier), which drops out of every moment m_i = p.B_i q / 2.
    p_nodes = np.empty((N + 1, 4))
    p_nodes[0], p_nodes[-1] = pa[0], pb[-1]
    p_nodes[1:-1] = 0.5 * (pb[:-1] + pa[1:])
    qn = q / quat.norms(q, keepdims=True)
    Bq = (qn @ B_JL).reshape(N + 1, 3, 4)  # B_i q_k, by one matrix product (not a per-node einsum)
    m = 0.5 * np.einsum("kij,kj->ki", Bq, p_nodes) * sc.moment
    material_nodes, uhat_nodes = law.at(mesh.nodes)
    u = uhat_nodes + law.law.strain(m, material_nodes)
    # nu.q + 2 r.n (7.162), 0 without loads (then without the tangents it would integrate against)
    gauge = gauge_along(model, mesh.nodes, r, quat.d3(qn) if model.active else None)
    nu = 2 * np.einsum("ki,kij->kj", m, Bq) + (gauge - 2 * np.add.reduce(r * n_along, -1))[:, None] * qn

    # reductions as array methods: numpy's numbers without its dispatch
    elastic = float((h * scaled.law.energy(u_mid - uhat, material)).sum()) * sc.energy
    potential = loads.potential(sup, model, mesh.nodes, r, T * L)
    norm_res = float(np.abs(np.add.reduce(q * q, 1) - 1).max())
    chord_res = float(np.abs(chord[list(layout.chord)] - values["chord_target"]).max()) * L if layout.chord else 0.0
    residuals = {"unit_norm": norm_res, "chord": chord_res}
    eq = Equilibrium(
        method="variational",
        s=mesh.nodes.copy(),
        r=r,
        q=q,
        u=u,
        m=m,
        force=n,
        energy=elastic,
        nu=nu,
        extras={"s_mid": mesh.midpoints, "u_mid": u_mid / L, "m_mid": m_mid * sc.moment, "K_mid": law.law.diagonal(setup.material),
                "uhat_mid": setup.uhat, "total_energy": elastic + potential, "n_along": n_along, "n_mid": n_mid},
    )
    return eq, residuals
