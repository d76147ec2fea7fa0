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
import scipy.sparse as sp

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
from .shooting import Intervals, Sampler, Structure, intervals, problem_for

log = logging.getLogger("rodopt.hamiltonian")

GAUGE = "nu.q + 2 r.n = 0: nu = 2 sum_i m_i B_i q + c q with c = -2 r.n/|q|^2 (7.162)"
GROWTH_PER_SEGMENT = 4.0  # sensitivities grow at most like sinh(4) ~ 27 across one segment
MAX_SEGMENTS = 400
# A segment whose measured sensitivity (scaled) grows beyond exp(8) ~ 3,000, where the
# estimate L sqrt(|n|/K) promised exp(4), is cut: the strains, not only a tension, can make
# perturbations grow.
GROWTH_LIMIT = math.exp(2 * GROWTH_PER_SEGMENT)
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
    """The Hamiltonian shooting of (7.159) from the variational solution: status, the equilibrium (or
    the last iterate, None if it could not be integrated), the scaled residuals, segments,
    intervals, iterations, timings and notes."""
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
    segment_growth: float = float("nan")  # largest measured sensitivity growth of a segment (scaled)
    levenberg_marquardt: int = 0  # Levenberg-Marquardt steps after Newton stalled
    newton_step: float = float("nan")  # size of the next Newton step at the answer, in the unknowns' units
    noise_floor: float = 0.0  # the largest row's noise floor (scaled): below it the residual is the integrator's
    newton_change: dict = field(default_factory=dict)  # how far the next Newton step would move each answer (scene units)

    @property
    def shooting(self) -> str:
        """"single" for one segment, else "multiple"."""
        return "single" if self.segments == 1 else "multiple"

    def to_dict(self) -> dict:
        """result.json's hamiltonian: status, message, shooting, segments, intervals, iterations,
        residuals, the conserved integrals, timings and notes."""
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
            "levenberg_marquardt_steps": self.levenberg_marquardt,
            "segment_growth": self.segment_growth,
            "newton_step": self.newton_step,
            "noise_floor": self.noise_floor,
            "newton_change": self.newton_change,
            "tension_parameter": self.tension_parameter,
            "seconds": self.seconds,
            "build_seconds": self.build_seconds,
            "integrator": ({"method": "cvodes (Adams), forward sensitivities", "rtol": self.rtol, "atol": self.atol}
                           if self.integrator == "cvodes" else
                           {"method": "rk8: explicit Runge-Kutta of order 8 (DOP853 tableau), fixed steps, AD sensitivities",
                            "steps_per_interval": self.steps}),
            "newton_tol": self.tol,
            "residual_scaling": ("lengths by L, moments by K0/L, forces by K0/L^2 (K0 = the smallest stiffness: "
                                 "rodopt.scene.scales); each continuity gap by its component's size at the nodes, "
                                 "each end condition by the size of what it measures"),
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


def segment_count(option: int | str, scene: Scene, force: np.ndarray) -> tuple[int, float]:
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


def segment_growth(sh: Shooting, J: np.ndarray | sp.spmatrix) -> np.ndarray:
    """The measured growth of each interior segment: the 2-norm of its sensitivity matrix (a
    diagonal block of the Newton matrix J of ``sh``) in balanced units, where the boundary
    layer mode exp(lambda s) of a rod in tension (lambda = sqrt(|n|/K)) has a frame angle 1, a
    displacement 1/lambda and a moment lambda K: so that a segment of length l shows
    exp(lambda l), not the units of its states."""
    M, d0 = sh.segments, sh.boundary.n_unknowns
    if M < 3:
        return np.zeros(0)
    J = sp.csr_matrix(J)
    lam = max(1.0, sh.growth)  # lambda L: scaled lengths are 1/lambda L, moments lambda L (K0/L)
    comp = sh.columns[d0:d0 + system.STATE].copy()
    comp[0:3] = 1.0 / lam
    comp[10:14] = np.maximum(comp[10:14], 2.0 * lam)
    rows = sh.rows[:system.STATE]
    out = []
    for k in range(1, M - 1):
        c0 = d0 + system.STATE * (k - 1)
        block = J[system.STATE * k:system.STATE * (k + 1), c0:c0 + system.STATE].toarray()
        out.append(np.linalg.norm(block * rows[:, None] / comp[:, None] * comp[None, :], 2))
    return np.array(out)


def segments_for(growth: np.ndarray, segments: int) -> int:
    """Segments that bring every segment's measured growth to about exp(GROWTH_PER_SEGMENT)."""
    if not len(growth) or float(np.max(growth)) <= GROWTH_LIMIT:
        return segments
    logs = np.log(np.maximum(growth, math.e))
    total = float(np.mean(logs)) * segments  # the first and last segments are not measured: as the mean
    return int(min(MAX_SEGMENTS, max(segments + 1, math.ceil(total / GROWTH_PER_SEGMENT))))


def _message(outcome: nt.NewtonOutcome, sh: "Shooting", start: Equilibrium, growth: np.ndarray) -> str:
    """What happened and, where the shooting failed, what to try."""
    if outcome.converged:
        text = "converged"
        if outcome.levenberg_marquardt:
            text += (f" (Newton: {outcome.newton_status}; then {outcome.levenberg_marquardt} "
                     "Levenberg-Marquardt steps)")
        return text
    text = f"not converged: {outcome.status}" + (f" ({outcome.detail})" if outcome.detail else "")
    text += f"; residual {outcome.residual:.3e} after {outcome.iterations} iterations"
    advice = []
    per_segment = sh.growth / sh.segments
    if per_segment > 20:
        need = math.ceil(sh.growth / GROWTH_PER_SEGMENT)
        advice.append(f"across one segment the sensitivities grow like sinh(L sqrt(|n|/K)/segments) = "
                      f"sinh({per_segment:.3g}) ~ {0.5 * math.exp(min(per_segment, 700)):.1e}, beyond double precision: "
                      f"use hamiltonian.segments: auto (here {need}) or more")
    elif len(growth) and float(np.max(growth)) > GROWTH_LIMIT:
        advice.append(f"a segment's sensitivities grow by {float(np.max(growth)):.1e}: "
                      f"try hamiltonian.segments: {min(MAX_SEGMENTS, 2 * sh.segments)}")
    h = float(np.max(np.diff(start.s))) if len(start.s) > 1 else sh.scene.rod.length
    lam = max(float(np.max(np.linalg.norm(start.u, axis=-1))) if start.u.size else 0.0,
              sh.growth / sh.scene.rod.length)
    if lam * h > 0.05:
        advice.append(f"start from a finer variational solution (lambda h = {lam * h:.2g} there: the shooting starts "
                      f"from its states; try discretisation.elements: {2 * (len(start.s) - 1)})")
    if np.isfinite(outcome.condition) and outcome.condition > 1e12:
        advice.append(f"the Newton matrix is nearly singular (condition {outcome.condition:.1e}): the equilibrium is "
                      "nearly one of a family (a near-symmetry; see the stability label, marginal where the second "
                      "variation has a near-zero eigenvalue), so its position along the family is fixed only by tiny forces")
    if outcome.status == nt.MAX_ITERATIONS:
        advice.append("raise hamiltonian.max_newton_iterations")
    if not advice:
        advice.append("start closer (a finer variational mesh) or try hamiltonian.integrator: rk8")
    return text + ". To try: " + "; ".join(advice)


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
    rows: np.ndarray  # the residual's rows are divided by these (``residual_scales``)
    columns: np.ndarray  # typical size of each unknown
    floor: np.ndarray  # each scaled row's noise floor: how well the integrator can meet it
    scales: Scales
    law: Constitutive  # the rod's law in the shooting's units
    kinds: dict = field(default_factory=dict)  # natural size of a position, frame, force, moment (scaled)

    def residual(self, w: np.ndarray) -> np.ndarray:
        """The shooting residual F(w) at the fixed parameters, each row divided by its scale."""
        return self.problem.residual(w, self.p) / self.rows

    def residual_jacobian(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray | sp.spmatrix]:
        """(F, dF/dw) at w, each row divided by its scale (``rows``)."""
        F, J = self.problem.residual_jacobian(w, self.p)
        if sp.issparse(J):
            return F / self.rows, sp.diags(1.0 / self.rows) @ J
        return F / self.rows, J / self.rows[:, None]


def _kind_sizes(X0: np.ndarray) -> dict[str, float]:
    """Natural size (scaled) of each kind of quantity, read off the start's states."""
    m = system.body_moments(X0[:, 3:7], X0[:, 10:14])
    moment = max(1.0, float(np.max(np.abs(m))))
    force = max(1.0, float(np.max(np.abs(X0[:, 7:10]))))
    return {"position": 1.0, "frame": 1.0, "force": force, "moment": moment, "mixed": max(force, moment)}


NOISE_FACTOR = 100.0  # a row's noise floor is this many times the integrator's tolerance on what feeds it


def noise_floor(boundary: Boundary, states: np.ndarray, segments: int, rows: np.ndarray, tolerance: float) -> np.ndarray:
    """The noise floor of each scaled residual row: NOISE_FACTOR x the integrator's relative
    tolerance x the size of the integrated states the row is computed from, over the row's
    scale. The integration is in nu, whose gauge term -2 (r.n) q is 5.8e4 K0/L on a rod under
    T L^2/K0 = 2.9e4 while mu = nu + 2 (r.n) q/|q|^2 is 2: its rows cannot be met below
    rtol x 5.8e4 / 2 (seen: 8e-10 between two evaluations at the same point)."""
    raw = np.maximum(1.0, np.max(np.abs(states), axis=0))
    nu = float(np.max(raw[10:14]))
    ends = {"position": 1.0, "frame": 1.0, "moment": nu}
    magnitude = np.r_[np.tile(raw, segments - 1), [ends[k] for k in boundary.condition_kinds()]]
    return NOISE_FACTOR * tolerance * magnitude / rows


def residual_scales(boundary: Boundary, nodes: np.ndarray, kinds: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) scales of the shooting. A continuity gap is relative to the typical size of
    its component at the nodes (in the gauge-free coordinates of ``shooting.gauge_free``), an
    end condition to the size of what it measures; a node unknown likewise. So the tolerance
    means the same for a frame and for a force of 3,000 K0/L^2, and a gap in q is not hidden
    behind the size of nu (dividing every row by the largest state, as rodopt did, let q
    jump by 2e-4 at the nodes of a localized helix under T L^2/K0 = 2,900 while the residual
    read 4e-8)."""
    from .shooting import gauge_free

    per_component = np.maximum(1.0, np.max(np.abs(gauge_free(nodes)), axis=0)) if len(nodes) else np.ones(system.STATE)
    segments = len(nodes) + 1
    rows = np.r_[np.tile(per_component, segments - 1), [kinds[k] for k in boundary.condition_kinds()]]
    columns = np.r_[[kinds[k] for k in boundary.unknown_kinds()], np.tile(per_component, segments - 1)]
    return rows, columns


def rk_steps(scene: Scene, start: Equilibrium, grid: Intervals) -> int:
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


def shooting_grid(scene: Scene, segments: int) -> Intervals:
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
    kinds = _kind_sizes(np.vstack([X0, XL]))
    rows, columns = residual_scales(boundary, X0[1:], kinds)
    floor = noise_floor(boundary, np.vstack([X0, XL]), segments, rows, max(float(settings["rtol"]), float(settings["atol"])))
    return Shooting(scene=scene, settings=settings, segments=segments, growth=growth, grid=grid, shooting_s=shooting_s,
                    boundary=boundary, problem=problem, build_seconds=build_seconds, material=material,
                    p=np.concatenate([boundary.pack(), material.ravel()]), w0=problem.unknowns(boundary, X0),
                    rows=rows, columns=columns, floor=floor, scales=scales, law=law, kinds=kinds)


def _answers(X0: np.ndarray, XL: np.ndarray, energy: float, scales: Scales) -> dict:
    """force, start and end moments (fixed frame), end position and frame, energy of the scaled
    states at s = 0 and L."""
    def mbar(x):
        return system.fixed_moments(x[3:7], x[10:14]) * scales.moment

    q = XL[3:7] / np.linalg.norm(XL[3:7])
    return {"force": X0[7:10] * scales.force, "start_moment": mbar(X0), "end_moment": mbar(XL),
            "end_position": XL[0:3] * scales.length, "end_quaternion": q, "energy": energy * scales.moment}


def _newton_change(sh: Shooting, outcome, X: np.ndarray, energy: float, sampler) -> dict:
    """How far each answer would move with the next Newton step, in the scene's units (the
    end frame as an angle): a first-order estimate of what the converged unknowns still miss,
    measure by measure (a soft direction of the unknowns, a pattern that may slide, moves the
    answers far less than the unknowns)."""
    ends = np.array([0.0, 1.0])
    try:
        Xb, energy_b, _ = _sample(sh.problem, outcome.w + outcome.step_vector, sh.p, sh.grid.nodes, sh.material, ends, sampler)
        if X is None:
            X, energy, _ = _sample(sh.problem, outcome.w, sh.p, sh.grid.nodes, sh.material, ends, sampler)
    except RuntimeError:
        return {}
    a = _answers(X[0], X[-1], energy, sh.scales)
    b = _answers(Xb[0], Xb[-1], energy_b, sh.scales)
    out = {k: float(np.linalg.norm(np.asarray(a[k]) - np.asarray(b[k]))) for k in a if k != "end_quaternion"}
    out["end_quaternion"] = float(quat.frame_angle(a["end_quaternion"], b["end_quaternion"]))
    return out


def _first_jacobian(sh: Shooting):
    """((F, J) at the start or None where it cannot be integrated, measured segment growth)."""
    try:
        F, J = sh.residual_jacobian(sh.w0)
    except RuntimeError:
        return None, np.zeros(0)
    return (F, J), (segment_growth(sh, J) if sp.issparse(J) else np.zeros(0))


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
    return {"segments": sh.segments, "residual": float(np.max(np.abs(F))) if F.size else 0.0,
            "condition": nt.condition(J, sh.columns)}


def solve_hamiltonian(scene: Scene, start: Equilibrium, **options) -> HamiltonianResult:
    """Solve the scene's boundary-value problem for (7.159) by shooting from ``start``.

    options (each defaults to the scene's ``hamiltonian`` section): segments ('auto' or a
    count; 1 is single shooting), rtol, atol (integrator), tol (Newton, scaled residual),
    max_newton_iterations; and samples (the s of the returned equilibrium, default start.s).
    """
    t_start = time.perf_counter()
    sh = set_up(scene, start, **options)
    first, growth = _first_jacobian(sh)
    need = segments_for(growth, sh.segments) if sh.settings["segments"] == "auto" else sh.segments
    if need > sh.segments:
        log.info("the measured sensitivities grow by up to %.1e per segment: %d segments instead of %d",
                 float(np.max(growth)), need, sh.segments)
        sh = set_up(scene, start, **{**options, "segments": need})
        first, growth = _first_jacobian(sh)
    settings, boundary, grid, scales = sh.settings, sh.boundary, sh.grid, sh.scales
    samples = options.get("samples")
    samples = np.asarray(start.s if samples is None else samples, float)
    sup = supports_of(scene)

    def fun_jac(w):  # the first Newton matrix was computed to measure the growth: use it once
        nonlocal first
        if first is not None and np.array_equal(w, sh.w0):
            out, first = first, None
            return out
        return sh.residual_jacobian(w)

    outcome = nt.newton(sh.residual, fun_jac, sh.w0, tol=float(settings["tol"]) + sh.floor,
                        max_iterations=int(settings["max_newton_iterations"]), columns=sh.columns)

    equilibrium, boundary_residual, dropped, change = None, {}, 0.0, {}
    status = outcome.status
    try:
        if sh.problem.structure.integrator == "rk8":
            from .rk import Sampler as RKSampler

            sampler = RKSampler(sh.problem.structure.steps, sh.law.law)
        else:
            sampler = Sampler(float(settings["rtol"]), float(settings["atol"]), sh.law.law)
        X, energy, xL = _sample(sh.problem, outcome.w, sh.p, grid.nodes, sh.material, samples / scales.length, sampler)
        equilibrium = _equilibrium(scene, sup, scales, samples, X, energy * scales.moment, sh.shooting_s)
        sizes = {"end_position": 1.0, "end_quaternion": 1.0, "end_moment": sh.kinds["moment"],
                 "force_balance": sh.kinds["force"]}
        boundary_residual = {k: v / sizes[k] for k, v in boundary.full_residual(xL).items()}
        dropped = 10 * boundary.dropped_row_allowance(X)
        if outcome.converged and outcome.step_vector is not None:
            whole = samples[0] <= 0.0 and samples[-1] >= scales.length * (1 - 1e-14)
            change = _newton_change(sh, outcome, X if whole else None, energy, sampler)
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
    end_floor = float(np.max(sh.floor[-boundary.n_conditions:])) if boundary.n_conditions else 0.0
    allowed = 10 * float(settings["tol"]) + 1e4 * max(float(settings["rtol"]), float(settings["atol"])) + dropped + 10 * end_floor
    if converged and boundary_residual and max(boundary_residual.values()) > allowed:
        converged, status = False, "boundary_conditions_not_met"
    message = _message(outcome, sh, start, growth)
    if converged and outcome.condition > 1e13:
        message += (f"; the Newton matrix is numerically singular (condition {outcome.condition:.1e}): this equilibrium "
                    "lies on a family, or nearly (a near-symmetry), that the gauges do not remove, and the shooting "
                    "returned the member nearest the start")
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
        segment_growth=float(np.max(growth)) if len(growth) else float("nan"),
        levenberg_marquardt=outcome.levenberg_marquardt,
        newton_step=outcome.step,
        noise_floor=float(np.max(sh.floor)) if sh.floor.size else 0.0,
        newton_change=change,
    )
