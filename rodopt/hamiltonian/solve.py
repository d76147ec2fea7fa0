"""Scene + a starting equilibrium -> Newton on the shooting residual -> an Equilibrium.

The start (usually the variational solution) gives n, r(0), q(0), m(0) and, for multiple
shooting, the states at the segment starts: nu = 2 sum m_i B_i q + c q with the gauge
nu.q + 2 r.n = 0 (7.162). Newton then solves the scene's end conditions exactly, up to the
integrator's tolerance; the result is a solution in its own right, sampled at the start's s.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..constitutive import Constitutive, constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.loads import LoadModel, gauge_along, load_model
from ..scene.schema import Scene
from ..scene.supports import supports_of
from . import loads
from . import newton as nt
from . import system
from .boundary import Boundary, boundary_of
from .material import Scales, breakpoints, interval_material, min_bending_stiffness, scales_of
from .symmetry import counter_spin
from .shooting import Sampler, Structure, intervals, problem_for

log = logging.getLogger("rodopt.hamiltonian")

GAUGE = "nu.q + 2 r.n = 0: nu = 2 sum_i m_i B_i q + c q with c = -2 r.n/|q|^2 (7.162)"
GROWTH_PER_SEGMENT = 4.0  # sensitivities grow at most like sinh(4) ~ 27 across one segment
MAX_SEGMENTS = 400
WRONG_BRANCH = "wrong_branch"
INVERSE_FAILED = "inverse_failed"
INVERSE_TOL = 1e-10  # relative residual of phi(m) in the flow, at the samples

OPTIONS = ("segments", "rtol", "atol", "tol", "max_newton_iterations", "integrator", "steps", "compiled")


def _inverse_check(sh, equilibrium: Equilibrium) -> float:
    """How well the flow's phi = (dW/dw)^-1 met m = dW/dw(phi(m)) along the solution (0 for a
    quadratic law, whose phi is explicit)."""
    if sh.law.law.explicit:
        return 0.0
    rows, _ = sh.law.at(equilibrium.s)
    return sh.law.law.inverse_residual(equilibrium.m / sh.scales.moment, rows)


@dataclass
class HamiltonianResult:
    scene_name: str
    status: str  # "converged" or why not (newton.* statuses, "wrong_branch")
    converged: bool
    message: str
    equilibrium: Equilibrium | None  # the solution, or the last iterate (None if it cannot be integrated)
    residual: float  # max norm of the scaled Newton residual
    boundary_residual: dict  # every end condition of the scene, redundant rows included (scaled)
    seconds: float
    build_seconds: float
    segments: int
    intervals: int
    iterations: int
    tension_parameter: float  # L sqrt(|n|/K_min)
    condition: float  # condition number of the last Newton matrix
    rtol: float
    atol: float
    tol: float
    symmetries: tuple[str, ...] = ()
    history: list[float] = field(default_factory=list)
    scales: Scales | None = None
    minimum_norm_steps: int = 0
    integrator: str = "cvodes"
    steps: int = 0

    @property
    def shooting(self) -> str:
        return "single" if self.segments == 1 else "multiple"

    def to_dict(self) -> dict:
        e = self.equilibrium
        out = {
            "status": self.status,
            "converged": self.converged,
            "message": self.message,
            "shooting": self.shooting,
            "segments": self.segments,
            "intervals": self.intervals,
            "iterations": self.iterations,
            "residual": self.residual,
            "boundary_residual": self.boundary_residual,
            "residual_history": self.history,
            "jacobian_condition": self.condition,
            "minimum_norm_steps": self.minimum_norm_steps,
            "tension_parameter": self.tension_parameter,
            "seconds": self.seconds,
            "build_seconds": self.build_seconds,
            "integrator": ({"method": "cvodes (Adams), forward sensitivities", "rtol": self.rtol, "atol": self.atol}
                           if self.integrator == "cvodes" else
                           {"method": "rk8: explicit Runge-Kutta of order 8 (DOP853 tableau), fixed steps, AD sensitivities",
                            "steps_per_interval": self.steps}),
            "newton_tol": self.tol,
            "residual_scaling": "lengths by L, moments by K0/L, forces by K0/L^2 (K0 = the smallest stiffness: rodopt.scene.scales)",
            "gauge": GAUGE,
            "symmetries": list(self.symmetries),
        }
        if e is not None:
            out.update(
                force=e.force.tolist(),
                end_force=e.n_along[-1].tolist(),
                start_moment=e.start_moment.tolist(),
                end_moment=e.end_moment.tolist(),
                start_position=e.start_position.tolist(),
                end_position=e.end_position.tolist(),
                start_quaternion=e.q[0].tolist(),
                end_quaternion=e.end_quaternion.tolist(),
                energy=float(e.energy),
                total_energy=float(e.extras.get("total_energy", np.nan)),
            )
        return out


# -- the start ---------------------------------------------------------------------------------


def _interpolate(start: Equilibrium, s: np.ndarray):
    """r, q (unit, sign-continuous), m of the start at s."""
    scale = start.s[-1]
    q = quat.make_continuous(start.q)
    at = np.clip(s, 0.0, scale)
    lerp = lambda a: np.stack([np.interp(at, start.s, a[:, i]) for i in range(a.shape[1])], -1)  # noqa: E731
    qi = lerp(q)
    return lerp(start.r), qi / np.linalg.norm(qi, axis=-1, keepdims=True), lerp(start.m)


def start_states(start: Equilibrium, s: np.ndarray, scales: Scales, clamp: np.ndarray | None,
                 model: LoadModel | None = None) -> np.ndarray:
    """Scaled phase-space states of the start at s, (len(s), 14); with loads along the rod, n(s)
    from the start's n(0) (after a point load at s: the state a segment starts from)."""
    r, q, m = _interpolate(start, s)
    if clamp is not None and np.dot(q[0], clamp) < 0:
        q = -q
    n = np.asarray(start.force, float)
    gauge = 0.0
    if model is not None and model.active:
        n = loads.segment_forces(model, n, s)
        along = gauge_along(model, start.s, start.r, quat.d3(start.q))
        gauge = np.interp(s, start.s, along)[:, None]
    nu = system.conjugate_from_moments(q, m, r, n, gauge)
    return system.state(r, q, n, nu) / scales.state()


def _largest_force(eq: Equilibrium) -> np.ndarray:
    """The force n(s) of largest size along the rod (n(0) where no load acts along it)."""
    n = eq.n_along
    return n[int(np.argmax(np.linalg.norm(n, axis=1)))]


def segment_count(option, scene: Scene, force: np.ndarray) -> tuple[int, float]:
    """Segments (given, or 'auto' from the growth L sqrt(|n|/K)) and that growth parameter."""
    growth = scene.rod.length * math.sqrt(float(np.linalg.norm(force)) / min_bending_stiffness(scene.rod))
    if option == "auto":
        return int(np.clip(math.ceil(growth / GROWTH_PER_SEGMENT), 1, MAX_SEGMENTS)), growth
    return int(option), growth


# -- the answer --------------------------------------------------------------------------------


def _sample(problem, w, p, nodes, material, samples_scaled, sampler: Sampler):
    """States at the samples (scaled, (len, 14)) and the energy (scaled)."""
    starts, end = problem.states(w, p)
    starts = np.asarray(starts)
    out = np.empty((len(samples_scaled), system.STATE))
    owner = np.clip(np.searchsorted(nodes, samples_scaled, side="left") - 1, -1, len(nodes) - 2)
    energy = 0.0
    for j in range(len(nodes) - 1):
        here = np.nonzero(owner == j)[0]
        a, b = nodes[j], nodes[j + 1]
        # tau in (0, 1]: a sample on a node belongs to the interval it ends
        taus = np.clip((samples_scaled[here] - a) / (b - a), 1e-14, 1.0)
        xs, e = sampler.interval(starts[:, j], material[j], taus)
        out[here] = xs.T
        energy += e
    out[owner == -1] = starts[:, 0]
    return out, energy, np.asarray(end).ravel()


def _equilibrium(scene, sup, scales: Scales, s: np.ndarray, X: np.ndarray, energy: float, shooting_s) -> Equilibrium:
    x = X * scales.state()
    r, q, n, nu = x[:, 0:3], x[:, 3:7], x[0, 7:10], x[:, 10:14]
    m = system.body_moments(q, nu)
    law = constitutive_of(scene.rod)
    rows, uhat = law.at(s)
    potential = -float(np.dot(sup.end_force, r[-1]) + np.dot(sup.start_force, r[0]))
    potential += loads.potential(load_model(scene), s, r, quat.d3(q))  # r' = d3(q)
    return Equilibrium(
        method="hamiltonian",
        s=np.asarray(s, float).copy(),
        r=r,
        q=q,
        u=uhat + law.law.strain(m, rows),
        m=m,
        force=n.copy(),
        energy=energy,
        nu=nu,
        extras={"total_energy": energy + potential, "shooting_nodes": np.asarray(shooting_s, float),
                "n_along": x[:, 7:10].copy()},
    )


def _message(outcome: nt.NewtonOutcome, segments: int, growth: float) -> str:
    if outcome.converged:
        return "converged"
    text = f"not converged: {outcome.status}" + (f" ({outcome.detail})" if outcome.detail else "")
    text += f"; residual {outcome.residual:.3e} after {outcome.iterations} Newton iterations"
    per_segment = growth / segments
    if per_segment > 20:
        need = math.ceil(growth / GROWTH_PER_SEGMENT)
        text += (f". Across one segment the sensitivities grow like sinh(L sqrt(|n|/K)/segments) = "
                 f"sinh({per_segment:.3g}) ~ {0.5 * math.exp(min(per_segment, 700)):.1e}, beyond double precision: "
                 f"use hamiltonian.segments: auto (here {need}) or more")
    elif outcome.status == nt.MAX_ITERATIONS:
        text += ". Raise hamiltonian.max_newton_iterations or start closer (a finer variational mesh)"
    return text


@dataclass
class Shooting:
    """One shooting of a scene set up from a start: the problem, its numbers, the first unknowns."""

    scene: Scene
    settings: dict
    segments: int
    growth: float
    grid: object
    shooting_s: np.ndarray
    boundary: Boundary
    problem: object
    build_seconds: float
    material: np.ndarray
    p: np.ndarray
    w0: np.ndarray
    magnitude: float  # the residual is divided by max(1, largest scaled phase variable)
    scales: Scales
    law: Constitutive  # the rod's law in the shooting's units

    def residual(self, w) -> np.ndarray:
        return self.problem.residual(w, self.p) / self.magnitude

    def residual_jacobian(self, w):
        F, J = self.problem.residual_jacobian(w, self.p)
        return F / self.magnitude, J / self.magnitude


def rk_steps(scene: Scene, start: Equilibrium, grid) -> int:
    """RK8 steps per interval: the solution turns at most at the rate of its largest strain
    or, in tension, of the boundary-layer decay sqrt(|n|/K), both per unit dimensionless s."""
    from .rk import steps_for

    L = scene.rod.length
    strain = float(np.max(np.abs(start.u))) if start.u.size else 0.0
    layer = math.sqrt(float(np.linalg.norm(_largest_force(start))) / min_bending_stiffness(scene.rod))
    rate = L * max(strain, layer) + 1.0
    return steps_for(rate, float(np.max(np.diff(grid.nodes))))


def _settings(scene: Scene, options: dict) -> dict:
    unknown = set(options) - set(OPTIONS) - {"samples"}
    if unknown:
        raise TypeError(f"solve_hamiltonian: unknown option {sorted(unknown)[0]!r}; expected one of {', '.join(OPTIONS)}, samples")
    return {k: options.get(k, getattr(scene.hamiltonian, k)) for k in OPTIONS}


def shooting_grid(scene: Scene, segments: int):
    """Uniform shooting nodes merged with the breakpoints of the material tables and of the loads
    (point loads, where n jumps, and the kinks of f), in units of the scene's length."""
    breaks = np.union1d(breakpoints(scene.rod), load_model(scene).breakpoints())
    return intervals(segments, breaks / scene.rod.length)


def interval_parameters(scene: Scene, nodes: np.ndarray, scales: Scales) -> np.ndarray:
    """Each interval's numbers (dimensionless length, the law's material, loads:
    shooting.per_interval columns) for interval nodes in units of the scene's length, in the
    units of ``scales`` (a start's, whose length may differ from this scene's)."""
    L = scene.rod.length
    s = nodes * L
    law = constitutive_of(scene.rod).scaled(scales.length, scales.stiffness)
    return np.column_stack([np.diff(nodes) * (L / scales.length), interval_material(law, s),
                            loads.interval_loads(load_model(scene), s, scales)])


def set_up(scene: Scene, start: Equilibrium, **options) -> Shooting:
    """The shooting problem of a scene with its unknowns taken from ``start``."""
    settings = _settings(scene, options)
    sup = supports_of(scene)
    scales = scales_of(scene.rod)
    law = constitutive_of(scene.rod).scaled(scales.length, scales.stiffness)
    L = scales.length
    model = load_model(scene)
    segments, growth = segment_count(settings["segments"], scene, _largest_force(start))
    grid = shooting_grid(scene, segments)
    shooting_s = grid.nodes[list(grid.segment_starts)] * L
    X0 = start_states(start, shooting_s, scales, sup.start_clamp, model)
    XL = start_states(start, np.array([L]), scales, sup.start_clamp, model)[0]
    boundary = boundary_of(sup, scales, X0[0], XL, counter_spin(scene), model)
    steps = 0
    if settings["integrator"] == "rk8":
        steps = settings["steps"] if settings["steps"] != "auto" else rk_steps(scene, start, grid)
    structure = Structure(boundary.key, grid.count, grid.segment_starts, float(settings["rtol"]), float(settings["atol"]),
                          settings["integrator"], int(steps), bool(settings["compiled"]) and settings["integrator"] == "rk8",
                          law.law)
    problem, build_seconds = problem_for(structure, boundary)
    material = interval_parameters(scene, grid.nodes, scales)
    # Rows relative to the largest phase variable: the gauge term c = -2 r.n of nu and a
    # strong tension make some states large, and the integrator's noise is relative.
    magnitude = max(1.0, float(np.max(np.abs(X0))))
    return Shooting(scene=scene, settings=settings, segments=segments, growth=growth, grid=grid, shooting_s=shooting_s,
                    boundary=boundary, problem=problem, build_seconds=build_seconds, material=material,
                    p=np.concatenate([boundary.pack(), material.ravel()]), w0=problem.unknowns(boundary, X0),
                    magnitude=magnitude, scales=scales, law=law)


def diagnose(scene: Scene, equilibrium: Equilibrium, **options) -> dict:
    """Residual and Newton-matrix condition of a shooting whose unknowns are read off
    ``equilibrium`` without solving: how well that shooting could certify this solution.
    Started from an exact solution, single shooting across L sqrt(T/K) = 50 already misses
    its end conditions by the rounding of m(0) amplified ~sinh(50)."""
    sh = set_up(scene, equilibrium, **options)
    try:
        F, J = sh.residual_jacobian(sh.w0)
    except RuntimeError as e:
        return {"segments": sh.segments, "residual": float("inf"), "condition": float("nan"), "error": str(e).splitlines()[0]}
    return {"segments": sh.segments, "residual": float(np.max(np.abs(F))) if F.size else 0.0, "condition": nt.condition(J)}


def solve_hamiltonian(scene: Scene, start: Equilibrium, **options) -> HamiltonianResult:
    """Solve the scene's boundary-value problem for (7.159) by shooting from ``start``.

    options (each defaults to the scene's ``hamiltonian`` section): segments ('auto' or a
    count; 1 is single shooting), rtol, atol (integrator), tol (Newton, scaled residual),
    max_newton_iterations; and samples (the s of the returned equilibrium, default start.s).
    """
    t_start = time.perf_counter()
    sh = set_up(scene, start, **options)
    settings, boundary, grid, scales = sh.settings, sh.boundary, sh.grid, sh.scales
    samples = options.get("samples")
    samples = np.asarray(start.s if samples is None else samples, float)
    sup = supports_of(scene)
    outcome = nt.newton(sh.residual, sh.residual_jacobian, sh.w0, tol=float(settings["tol"]),
                        max_iterations=int(settings["max_newton_iterations"]))

    equilibrium, boundary_residual = None, {}
    status = outcome.status
    try:
        if sh.problem.structure.integrator == "rk8":
            from .rk import Sampler as RKSampler

            sampler = RKSampler(sh.problem.structure.steps, sh.law.law)
        else:
            sampler = Sampler(float(settings["rtol"]), float(settings["atol"]), sh.law.law)
        X, energy, xL = _sample(sh.problem, outcome.w, sh.p, grid.nodes, sh.material, samples / scales.length, sampler)
        equilibrium = _equilibrium(scene, sup, scales, samples, X, energy * scales.moment, sh.shooting_s)
        boundary_residual = {k: v / sh.magnitude for k, v in boundary.full_residual(xL).items()}
        if outcome.converged and sup.end_clamp is not None and np.dot(xL[3:7], sup.end_clamp) < 0:
            status = WRONG_BRANCH
    except RuntimeError as e:
        log.warning("the last Newton iterate could not be integrated: %s", str(e).splitlines()[0])
        if outcome.converged:
            status = nt.INTEGRATION_FAILED
    inverse = _inverse_check(sh, equilibrium) if equilibrium is not None else 0.0
    if status == nt.CONVERGED and inverse > INVERSE_TOL:
        status = INVERSE_FAILED
    converged = status == nt.CONVERGED
    # Rows a symmetry gauge left out hold through an integral, i.e. to the integrator's accuracy.
    allowed = 10 * float(settings["tol"]) + 1e4 * max(float(settings["rtol"]), float(settings["atol"]))
    if converged and boundary_residual and max(boundary_residual.values()) > allowed:
        converged, status = False, "boundary_conditions_not_met"
    message = _message(outcome, sh.segments, sh.growth)
    if converged and outcome.condition > 1e13:
        message += (f"; the Newton matrix is numerically singular (condition {outcome.condition:.1e}): this equilibrium "
                    "lies on a family that the gauges do not remove, and the shooting returned the member nearest the start")
    if status == WRONG_BRANCH:
        message = ("not converged: q(L) = -Q, the end clamp turned by a further 2 pi (a different literal angle, "
                   "a different equilibrium); start closer to the intended one")
    elif status == "boundary_conditions_not_met":
        message = f"not converged: Newton met its conditions but the full end conditions miss by {boundary_residual}"
    elif status == INVERSE_FAILED:
        message = (f"not converged: the strains phi(m) = (dW/dw)^-1(m) (7.150) solved inside the flow miss the moments "
                   f"by {inverse:.1e} (relative) along the solution: the energy is too steep or too flat at these strains")
    elif status == nt.INTEGRATION_FAILED and outcome.converged:
        message = "not converged: the converged unknowns could not be integrated again for the output"
    return HamiltonianResult(
        scene_name=scene.name,
        status=status,
        converged=converged,
        message=message,
        equilibrium=equilibrium,
        residual=outcome.residual,
        boundary_residual=boundary_residual,
        seconds=time.perf_counter() - t_start,
        build_seconds=sh.build_seconds,
        segments=sh.segments,
        intervals=grid.count,
        iterations=outcome.iterations,
        tension_parameter=sh.growth,
        condition=outcome.condition,
        rtol=float(settings["rtol"]),
        atol=float(settings["atol"]),
        tol=float(settings["tol"]),
        symmetries=boundary.symmetries,
        history=outcome.history,
        scales=scales,
        minimum_norm_steps=outcome.minimum_norm_steps,
        integrator=sh.problem.structure.integrator,
        steps=sh.problem.structure.steps,
    )
