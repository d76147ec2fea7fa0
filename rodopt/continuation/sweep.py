"""Follow an equilibrium while one scalar of the scene changes, labelling every point.

Two steppers share the driver. ``natural``: the parameter is stepped and each point is an
Ipopt solve warm-started from the secant predictor (cheap, robust far from folds, but it
cannot turn round a fold). ``arclength``: pseudo-arclength continuation with a Newton
corrector (rodopt.continuation.arclength), which follows saddles and passes folds. After
every point the Morse index is computed (rodopt.stability); where it changes between two
points the change is located (rodopt.continuation.locate: a secant on the crossing eigenvalue,
bracketed by the count; a fold where the parameter turns back along the branch, a
bifurcation where it does not) and, if asked, the sweep switches to the
bifurcating branch along the critical eigenvector. A sweep that loses the branch stops with
the last solver status and keeps every point computed so far.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ..scene.errors import SceneError
from ..scene.scales import scales_of
from ..scene.schema import Scene, Sweep
from ..stability import stability_at, stability_of
from ..summary.contact import contact_radius
from ..variational.kkt import NEWTON_CONVERGED, KKTSystem, newton, polish, solve_by_newton, solver_tol
from ..variational.solve import problem_for, result_at, solve_variational
from .arclength import Arclength, Correction, Tangent, bend_of, next_step
from .locate import Probe, locate
from .mirror import image_of
from .parameter import LayoutChanged, ParameterPath, parameter_value
from .point import Point

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..io.sweep import SavedSweep

log = logging.getLogger("rodopt.continuation")



@dataclass(frozen=True)
class SweepSettings:
    """What a sweep follows and how (the scene's sweep section with the command line's on top):
    the key path, the start and end values, the steps, the step limits, the method, the
    bifurcation options and the response of the diagram."""
    param: str
    start: float
    to: float
    steps: int = 20
    max_step: float | None = None
    min_step: float | None = None
    method: str = "arclength"
    detect_bifurcations: bool = True
    bifurcation_tol: float = 1e-7
    location: str = "secant"  # how a change of the Morse index is located: "secant" or "bisection"
    switch_branch: bool = False
    switch_direction: int = 1
    max_points: int | None = None
    response: str | None = None

    @property
    def span(self) -> float:
        """|to - from|, the range of the parameter."""
        return abs(self.to - self.start)

    @property
    def direction(self) -> float:
        """+1 when the parameter increases from the start to the end, -1 when it decreases."""
        return float(np.sign(self.to - self.start))

    @property
    def first_step(self) -> float:
        """The first step: the range over the number of steps."""
        return self.span / self.steps

    @property
    def largest_step(self) -> float:
        """sweep.max_step, else the first step."""
        return self.max_step if self.max_step is not None else self.first_step

    @property
    def largest_arclength_step(self) -> float:
        """The cap on an arclength step: sweep.max_step where given, else the whole range. The
        metric counts a change of shape of size one over the rod as the whole range of the
        parameter, so where the shape changes with the parameter (a rod twisted through turns)
        a cap of range/steps would hold the parameter's step to about 1/steps of a radian
        whatever the range: the step controller (arclength.next_step) sets the length instead."""
        return self.max_step if self.max_step is not None else self.span

    @property
    def smallest_step(self) -> float:
        """sweep.min_step, else 1e-4 of the first step: below it the branch counts as lost."""
        return self.min_step if self.min_step is not None else 1e-4 * self.first_step

    @property
    def point_limit(self) -> int:
        """sweep.max_points, else 50 points a step and 100 more."""
        return self.max_points if self.max_points is not None else 50 * self.steps + 100

    @classmethod
    def resolve(cls, scene: Scene, **overrides) -> "SweepSettings":
        """The scene's sweep section with command-line overrides (None = not given)."""
        base = scene.sweep or Sweep()
        values = {k: getattr(base, k) for k in Sweep.model_fields if k != "from_"}
        values["start"] = base.from_
        values.update({k: v for k, v in overrides.items() if v is not None})
        if values["param"] is None:
            raise SceneError("sweep.param", "no parameter to follow: give --param PATH or sweep.param in the scene")
        current = parameter_value(scene, values["param"])
        if values["start"] is None:
            values["start"] = current
        if values["to"] is None:
            raise SceneError("sweep.to", "no end value: give --to VALUE or sweep.to in the scene")
        if values["to"] == values["start"]:
            raise SceneError("sweep.to", f"equals the start value {values['start']:g}: nothing to follow")
        if values["steps"] < 1:
            raise SceneError("sweep.steps", f"expected a whole number >= 1, got {values['steps']}")
        if values.get("location", "secant") not in ("secant", "bisection"):
            raise SceneError("sweep.location", f"expected 'secant' or 'bisection', got {values['location']!r}")
        return cls(**values)


@dataclass
class SweepResult:
    """What a sweep found: its settings, the points computed in this run, every row (resumed
    ones included), the located folds and bifurcations, the shapes located this run, how it
    ended (status and message) and how long it took."""
    settings: SweepSettings
    points: list[Point]
    bifurcations: list[dict]
    status: str  # "completed", "closed" (the branch is a loop, followed once round), "lost", "interrupted", "max_points"
    message: str
    seconds: float
    rows: list[dict] = field(default_factory=list)  # every row, resumed ones included
    critical: list = field(default_factory=list)  # (index in bifurcations, Point) of the shapes located this run

    @property
    def completed(self) -> bool:
        """True where the sweep reached its end value, or followed a closed branch once round."""
        return self.status in ("completed", "closed")


class SweepStartError(RuntimeError):
    """The equilibrium the sweep starts from did not converge."""


class Sweeper:
    """Runs one sweep; ``listener(kind, payload)`` hears of points and bifurcations."""

    def __init__(self, scene: Scene, settings: SweepSettings, *, listener=None):
        self.scene = scene
        self.s = settings
        self.listener = listener or (lambda kind, payload: None)
        self.points: list[Point] = []
        self.bifurcations: list[dict] = []
        self.rows: list[dict] = []
        self.critical: list[tuple[int, Point]] = []
        self.switched = False
        self.first_row = 0  # rows before this run (a resumed sweep's): max_points counts the new ones
        self.path: ParameterPath | None = None
        self.arc: Arclength | None = None
        self.layout = None
        self.resume_step: float | None = None  # the first step of a resumed sweep given a new max_step

    # -- points ---------------------------------------------------------------------------
    def _label(self, result) -> None:
        result.stability = stability_of(result)

    def _point(self, result, *, value, iterations, solver, step, branch, arclength, tangent=None) -> Point:
        if result.stability is None:
            self._label(result)
        index = self.rows[-1]["index"] + 1 if self.rows else 0
        return Point(index=index, branch=branch, value=float(value), arclength=float(arclength), result=result,
                     iterations=int(iterations), solver=solver, step=float(step), tangent=tangent)

    def _accept(self, point: Point) -> None:
        self.points.append(point)
        self.rows.append(point.row(contact_radius(self.scene.rod)[0]))
        self.listener("point", point)

    def _newton_result(self, value: float, x, lam, iterations: int, seconds: float):
        setup = self.path.setup(value)
        return result_at(self.path.scene_at(value), setup, x, lam, status=NEWTON_CONVERGED, converged=True,
                         iterations=iterations, seconds=seconds)

    def _newton_at(self, value: float, x0, lam0) -> Correction:
        """Newton at a fixed parameter value, in the current path layout."""
        setup = self.path.nlp(value)
        if len(lam0) != setup.layout.n_g:
            lam0 = np.zeros(setup.layout.n_g)
        if len(x0) != setup.layout.n_x:
            return Correction(x0, lam0, value, False, 0, np.inf, "the layout changed")
        nr = newton(KKTSystem.of(setup.problem), x0, lam0, setup.p, tol=solver_tol(self.scene), gauges=setup.gauges)
        return Correction(nr.x, nr.lam, value, nr.converged, nr.iterations, nr.residual, nr.message)

    def _rebase(self, point: Point) -> Point:
        """The same equilibrium in the layout of the parameter path (gauges chosen on it)."""
        self.path.rechoose_gauges(point.result.equilibrium.q)
        setup = self.path.setup(point.value)
        self.layout = setup.layout
        if setup.layout == point.result.layout and np.allclose(setup.p, point.result.p):
            return point
        c = self._newton_at(point.value, point.x, point.lam)
        if not c.converged:
            raise SweepStartError(f"the start could not be carried into the continuation's gauges: {c.message}")
        result = self._newton_result(point.value, c.x, c.lam, point.iterations, 0.0)
        self._label(result)
        return replace(point, result=result)

    # -- start ----------------------------------------------------------------------------
    def start(self) -> Point:
        """The first point: the scene at the start value solved (Ipopt, or Newton for
        solver.method: newton), labelled, and carried into the continuation's gauges."""
        scene0 = self.scene.replace(self.s.param, self.s.start)
        scales = scales_of(self.scene.rod)  # the path's units (ParameterPath.scales)
        res = solve_by_newton(scene0) if scene0.solver.method == "newton" else solve_variational(scene0, scales=scales)
        if res.status == "Solved_To_Acceptable_Level":
            res = polish(scene0, res)
        if not res.converged:
            raise SweepStartError(f"the start at {self.s.param} = {self.s.start:.10g} did not converge: {res.message}")
        self._label(res)
        self.path = ParameterPath(self.scene, self.s.param, res.equilibrium.q, interval=(self.s.start, self.s.to))
        point = self._point(res, value=self.s.start, iterations=res.iterations, solver="ipopt", step=0.0, branch=0,
                            arclength=0.0)
        return self._rebase(point)

    def _arclength(self) -> Arclength:
        problem, _ = problem_for(self.layout)
        gauges = self.path.setup(self.points[-1].value).gauges if self.points else ()
        return Arclength(KKTSystem.of(problem), self.path, self.layout, span=self.s.span,
                         tol=solver_tol(self.scene), gauges=gauges)

    # -- driver ---------------------------------------------------------------------------
    def run(self, saved: SavedSweep | None = None) -> SweepResult:
        """Run from the start, or on from the last point of a saved sweep (rodopt.io.sweep)."""
        from ..threads import blas_threads

        with blas_threads():
            return self._run(saved)

    def _run(self, saved=None) -> SweepResult:
        t0 = time.perf_counter()
        status, message = "completed", ""
        try:
            if saved is not None:
                self.rows = list(saved.rows)
                self.first_row = len(self.rows)
                self.bifurcations = list(saved.bifurcations)
                self.switched = any(b.get("switched") for b in self.bifurcations)
                self.points = [self._resumed(saved.last)]
                if self.s.max_step is not None and saved.settings.get("max_step") != self.s.max_step:
                    self.resume_step = self.s.max_step  # asked for on --resume: honoured from the first step
                self.listener("resumed", self.points[0])
            else:
                self._accept(self.start())
            if saved is not None and self._crossed(self.points[0].value):
                status, message = "completed", (f"already at {self.s.param} = {self.points[0].value:.10g}; "
                                                f"give --to to go further")
            else:
                stepper = self._run_arclength if self.s.method == "arclength" else self._run_natural
                status, message = stepper()
        except KeyboardInterrupt:
            status, message = "interrupted", "interrupted by the user; every point so far is kept"
        except LayoutChanged as e:
            status, message = "lost", f"stopped: {e}; sweep each side of that value separately"
        return SweepResult(self.s, self.points, self.bifurcations, status, message, time.perf_counter() - t0,
                           rows=self.rows, critical=self.critical)

    def _resumed(self, last: dict) -> Point:
        """The last saved point, converged again in the continuation's layout."""
        value = float(last["parameter"])
        self.path = ParameterPath(self.scene, self.s.param, last["q"], interval=(self.s.start, self.s.to))
        self.layout = self.path.setup(value).layout
        c = self._newton_at(value, last["x"], last["lam_g"])
        if not c.converged:
            raise SweepStartError(f"the last saved point at {self.s.param} = {value:.10g} does not converge again: {c.message}")
        res = self._newton_result(value, c.x, c.lam, c.iterations, 0.0)
        self._label(res)
        tangent = None
        if "tangent_x" in last and len(last["tangent_x"]) == len(c.x) and len(last["tangent_lam"]) == len(c.lam):
            tangent = Tangent(np.array(last["tangent_x"]), np.array(last["tangent_lam"]), float(last["tangent_v"]))
        return Point(index=int(last["index"]), branch=int(last["branch"]), value=value,
                     arclength=float(last["arclength"]), result=res, iterations=int(last["iterations"]),
                     solver="newton", step=float(last["step"]), tangent=tangent)

    def _crossed(self, value: float) -> bool:
        return (value - self.s.to) * self.s.direction >= -1e-14 * max(1.0, self.s.span)

    def _adapt(self, step: float, iterations: int, *, easy: int, hard: int) -> float:
        if iterations <= easy:
            step *= 1.6
        elif iterations >= hard:
            step *= 0.5
        return float(np.clip(step, self.s.smallest_step, self.s.largest_step))

    def _lost(self, where: float, why: str) -> tuple[str, str]:
        msg = f"lost the branch at {self.s.param} = {where:.10g}: {why}"
        lowest = [p.result.stability.smallest_eigenvalues[0] for p in self.points
                  if p.branch == self.points[-1].branch and p.result.stability.smallest_eigenvalues]
        if len(lowest) >= 2 and 0 <= lowest[-1] < 0.2 * max(lowest):
            msg += f"; the lowest eigenvalue has fallen to {lowest[-1]:.3g} there (from {max(lowest):.3g}): a fold?"
        if self.s.method == "natural":
            msg += "; method arclength passes folds"
        msg += "; every point so far is kept; resume with --resume"
        log.warning(msg)
        return "lost", msg

    # -- natural parameter continuation ------------------------------------------------------
    def _run_natural(self) -> tuple[str, str]:
        step = self.s.first_step
        prev: Point | None = None
        last_failure = ""
        while True:
            A = self.points[-1]
            if len(self.rows) - self.first_row >= self.s.point_limit:
                return "max_points", (f"stopped after {len(self.rows) - self.first_row} points at {self.s.param} = {A.value:.10g} "
                                      f"(sweep.max_points); raise it, or the step (sweep.max_step)")
            v = A.value + self.s.direction * step
            if self._crossed(v):
                v = self.s.to
            q_guess = A.result.equilibrium.q
            if prev is not None and prev.branch == A.branch and prev.value != A.value:
                ratio = (v - A.value) / (A.value - prev.value)
                q_guess = q_guess + ratio * (q_guess - prev.result.equilibrium.q)
                q_guess = q_guess / np.linalg.norm(q_guess, axis=1, keepdims=True)
            res, solver, last_failure = self._natural_step(prev, A, v, q_guess)
            if res is None:
                step *= 0.5
                if step < self.s.smallest_step:
                    return self._lost(A.value, last_failure)
                continue
            B = self._point(res, value=v, iterations=res.iterations, solver=solver, step=abs(v - A.value),
                            branch=A.branch, arclength=A.arclength + abs(v - A.value))
            if self._check(A, B, None):
                prev = None  # continue on the bifurcating branch from its first point
                continue
            self._accept(B)
            prev = A
            if self._crossed(v):
                return "completed", f"reached {self.s.param} = {v:.10g}"
            easy, hard = (4, 10) if solver == "ipopt" else (2, 5)
            step = self._adapt(step, res.iterations, easy=easy, hard=hard)

    def _natural_step(self, prev, A: Point, v: float, q_guess):
        """(result, solver, why not) of one natural step. Ipopt looks for minima: from a
        stable point it is the robust choice, but on an unstable branch it crawls (its inertia
        correction regularises every step) or slides off, so from an unstable point Newton on
        the first-order conditions goes first; each is the other's fallback."""
        failures = []

        def ipopt():
            scene_v = self.path.scene_at(v)
            res = solve_variational(scene_v, guess=q_guess, lam_g=A.lam, scales=self.path.scales)
            if res.status == "Solved_To_Acceptable_Level":
                res = polish(scene_v, res)
            if not res.converged:
                failures.append(f"Ipopt: {res.status} ({res.message})")
                return None
            return res

        def newton_():
            res = self._newton_from(A, v, q_guess)
            if res is None:
                failures.append("Newton on the first-order conditions did not converge")
            return res

        order = [("ipopt", ipopt), ("newton", newton_)] if A.negative == 0 else [("newton", newton_), ("ipopt", ipopt)]
        for name, attempt in order:
            res = attempt()
            if res is None:
                continue
            if self._jumped(prev, A, q_guess, res, v):
                failures.append(f"{'Ipopt' if name == 'ipopt' else 'Newton'} converged to a shape far from the "
                                f"predicted one (another branch) at {v:.10g}")
                continue
            return res, name, ""
        return None, "", "; ".join(failures)

    def _newton_from(self, A: Point, v: float, q_guess):
        """Newton at the value v from the predictor q_guess, in the gauges chosen on A."""
        self.path.rechoose_gauges(A.result.equilibrium.q)
        setup = self.path.nlp(v)
        lam0 = A.lam if len(A.lam) == setup.layout.n_g else np.zeros(setup.layout.n_g)
        c = self._newton_at(v, q_guess[setup.layout.free_nodes].ravel(), lam0)
        if not c.converged:
            return None
        return self._newton_result(v, c.x, c.lam, c.iterations, 0.0)

    def _jumped(self, prev: Point | None, A: Point, q_guess, res, v: float) -> bool:
        """Whether Ipopt left the branch: its answer is further from the secant predictor than
        the previous step was long, and than the secant slope allows (distances in the
        arclength metric; near a fold the slope grows, so the step length is the bound)."""
        if prev is None or prev.branch != A.branch or prev.value == A.value:
            return False
        w = self.s.span / np.sqrt(max(1, len(A.result.equilibrium.q)))
        dist = lambda a, b: w * float(np.linalg.norm(a - b))  # noqa: E731
        last = dist(A.result.equilibrium.q, prev.result.equilibrium.q)
        slope = last / abs(A.value - prev.value)
        off = dist(res.equilibrium.q, q_guess)
        return off > max(last, 0.5 * abs(v - A.value) * max(1.0, slope))

    # -- pseudo-arclength continuation -----------------------------------------------------
    def _run_arclength(self) -> tuple[str, str]:
        self.arc = self._arclength()
        A = self.points[-1]
        if A.tangent is None:
            x, lam = A.x, A.lam
            start = Tangent(np.zeros_like(x), np.zeros_like(lam), float(np.sign(self.s.to - A.value)) or self.s.direction)
            A.tangent = self.arc.tangent(x, lam, A.value, start)
        ds = A.step if A.step > 0 else self.s.first_step
        if self.resume_step is not None:  # resumed with another sweep.max_step: start from it
            ds, self.resume_step = self.resume_step, None
        ds = float(np.clip(ds, self.s.smallest_step, self.s.largest_arclength_step))
        while True:
            A = self.points[-1]
            if len(self.rows) - self.first_row >= self.s.point_limit:
                return "max_points", (f"stopped after {len(self.rows) - self.first_row} points at {self.s.param} = {A.value:.10g} "
                                      f"(sweep.max_points); raise it, or the step (sweep.max_step)")
            bend = self._bend(A)
            c = self.arc.correct(A.x, A.lam, A.value, A.tangent, ds, bend)
            why = c.message
            tB = None
            if c.converged and self.arc.distance(A, ds, c) > 0.5 * ds:
                c.converged, why = False, "the corrector went far from the predictor (another branch?)"
            if c.converged:
                tB = self.arc.tangent(c.x, c.lam, c.v, A.tangent)
                if self.arc.inner(A.tangent, tB) < 0.8 and ds > self.s.smallest_step * 1.01:
                    c.converged, why = False, "the branch turned too sharply for the step"
            if not c.converged:
                ds *= 0.5
                if ds < self.s.smallest_step:
                    return self._lost(A.value, f"Newton corrector: {why}")
                continue
            crossed = self._crossed(c.v)
            if crossed:
                c, tB = self._land(A, c, tB)
            res = self._newton_result(c.v, c.x, c.lam, c.iterations, 0.0)
            B = self._point(res, value=c.v, iterations=c.iterations, solver="newton", step=ds, branch=A.branch,
                            arclength=A.arclength + ds, tangent=tB)
            if self._check(A, B, ds):
                self._regauge()  # continue on the bifurcating branch from its first point
                continue
            self._accept(B)
            self._regauge()
            if crossed and self.points[-1] is B:
                return "completed", f"reached {self.s.param} = {c.v:.10g}"
            closed = self._closed(B, ds)
            if closed:
                return "closed", closed
            ds = next_step(ds, c.iterations, self.arc.turn(A.tangent, tB), smallest=self.s.smallest_step,
                           largest=self.s.largest_arclength_step, bent=bend is not None)

    def _bend(self, A: Point) -> Tangent | None:
        """The branch's second derivative at A from the tangents at A and at the point before
        it (a second-order predictor: fewer corrector iterations, longer steps), where both
        are on one branch in one layout and the branch turned little between them."""
        if len(self.points) < 2 or A is not self.points[-1] or A.step <= 0:
            return None
        P = self.points[-2]
        if P.branch != A.branch or P.tangent is None or A.tangent is None or len(P.tangent.x) != len(A.tangent.x) \
                or len(P.tangent.lam) != len(A.tangent.lam) or self.arc.inner(P.tangent, A.tangent) < 0.8:
            return None
        return bend_of(P.tangent, A.tangent, A.step)

    def _closed(self, B: Point, ds: float) -> str:
        """A message when B has come back to the first point of its branch: the branch is a
        closed loop (between folds), and going on would only go round it again."""
        branch = [p for p in self.points if p.branch == B.branch]
        if len(branch) < 20 or B is branch[0]:
            return ""
        first = branch[0]
        scale = max(np.linalg.norm(first.x), 1.0)
        far = max(np.linalg.norm(p.x - first.x) for p in branch) / scale
        here = np.linalg.norm(B.x - first.x) / scale
        if abs(B.value - first.value) > 2 * ds or here > 0.05 * far:
            return ""
        values = [p.value for p in branch]
        return (f"the branch closed on itself after {len(branch)} points (a loop over {self.s.param} in "
                f"[{min(values):.10g}, {max(values):.10g}]); it was followed once round")

    def _land(self, A: Point, c: Correction, tB: Tangent) -> tuple[Correction, Tangent]:
        """The point at exactly ``to`` between A and the step that passed it."""
        f = (self.s.to - A.value) / (c.v - A.value)
        x0 = A.x + f * (c.x - A.x)
        lam0 = A.lam + f * (c.lam - A.lam)
        landed = self._newton_at(self.s.to, x0, lam0)
        if not landed.converged:
            return c, tB
        return landed, self.arc.tangent(landed.x, landed.lam, landed.v, tB)

    def _regauge(self) -> None:
        """Choose the gauges again on the newest shape (keeps the position gauge well posed)."""
        B = self.points[-1]
        old = self.path.reference_q
        self.path.rechoose_gauges(B.result.equilibrium.q)
        setup = self.path.setup(B.value)
        if setup.layout != self.layout:
            same_shape = (setup.layout.n_x, setup.layout.n_g) == (self.layout.n_x, self.layout.n_g)
            if not same_shape:  # another kind of gauge: keep the old one
                self.path.rechoose_gauges(old)
                return
            # the same gauge held at another node (the one now farthest from the axis)
            self.layout = setup.layout
            self.arc = self._arclength()
        if np.allclose(setup.p, B.result.p):
            return
        c = self._newton_at(B.value, B.x, B.lam)
        if not c.converged:
            self.path.rechoose_gauges(old)
            return
        res = self._newton_result(B.value, c.x, c.lam, B.iterations, 0.0)
        res.stability = B.result.stability
        B.result = res
        if self.arc is not None and B.tangent is not None:
            self.arc.gauges = setup.gauges
            B.tangent = self.arc.tangent(B.x, B.lam, B.value, B.tangent)

    # -- bifurcations ---------------------------------------------------------------------
    def _check(self, A: Point, B: Point, ds: float | None) -> bool:
        """Locate a change of the Morse index between A and B; True if the sweep switched branch."""
        if not self.s.detect_bifurcations or A.negative == B.negative or A.branch != B.branch:
            return False
        record, critical = self._locate(A, B, ds)
        tol = max(1e-5, 100 * self.s.bifurcation_tol)
        image = image_of(record, self.bifurcations, rtol=tol, same=tol * self.s.span)
        if image is not None:
            record["image_of"], record["image"] = image
        self.bifurcations.append(record)
        self.listener("bifurcation", record)
        if critical is not None:
            self.critical.append((len(self.bifurcations) - 1, critical))
            self.listener("critical", self.critical[-1])
        if self.s.switch_branch and not self.switched and record["kind"] == "bifurcation" and critical is not None:
            return self._switch(critical, record, ds if ds is not None else self.s.first_step)
        return False

    def _between(self, A: Point, B: Point, f: float, ds: float | None, known: list) -> Correction:
        """The point at the fraction f of the step from A to B (on the arclength hyperplane at
        f ds, or Newton at the interpolated value in natural steps), Newton started by linear
        interpolation between the nearest known points on either side (``known``: (f, x, lam, v),
        A's and B's at least): as a location closes in, one or two iterations."""
        known = [k for k in known if len(k[1]) == len(A.x) and len(k[2]) == len(A.lam)]
        below = max((k for k in known if k[0] <= f), key=lambda k: k[0])
        above = min((k for k in known if k[0] >= f), key=lambda k: k[0], default=None)
        start = None
        if above is not None:
            w = (f - below[0]) / (above[0] - below[0]) if above[0] > below[0] else 0.0
            start = tuple((1 - w) * below[j] + w * above[j] for j in (1, 2, 3))
        if ds is not None:
            return self.arc.correct(A.x, A.lam, A.value, A.tangent, f * ds, self._bend(A), start=start)
        v = A.value + f * (B.value - A.value)
        if start is None and len(B.x) == len(A.x):  # B's multipliers in another layout: A's
            start = (A.x + f * (B.x - A.x), A.lam, v)
        if len(A.x) != self.path.nlp(A.value).layout.n_x or start is None:
            return Correction(A.x, A.lam, v, False, 0, np.inf, "the layout changed")
        return self._newton_at(v, start[0], start[1])

    def _probe(self, A: Point, B: Point, f: float, ds: float | None, known: list) -> Probe | str:
        """The point at the fraction f of the step from A to B, corrected and labelled (the
        label a result there gets: its eigenvalues in the scene's units); why not, if not.
        A converged probe joins ``known``."""
        c = self._between(A, B, f, ds, known)
        if not c.converged:
            return c.message
        known.append((f, c.x, c.lam, c.v))
        nlp = self.path.nlp(c.v)
        st = stability_at(nlp.problem, c.x, nlp.p, c.lam, nlp.gauges).in_units(self.path.scales.force, self.path.scales.length)
        return Probe(f, c, st)

    def _locate(self, A: Point, B: Point, ds: float | None) -> tuple[dict, Point | None]:
        """The change of the Morse index on the step from A to B, located to bifurcation_tol
        (rodopt.continuation.locate: a secant on the crossing eigenvalue, bracketed by the count)."""
        if ds is None:  # natural steps: locate in the parameter, in the layout chosen on A
            self.path.rechoose_gauges(A.result.equilibrium.q)
        length = abs(ds) if ds is not None else abs(B.value - A.value)
        known = [(0.0, A.x, A.lam, A.value), (1.0, B.x, B.lam, B.value)]
        found = locate(lambda f: self._probe(A, B, f, ds, known), A.result.stability, B.result.stability, A.negative,
                       B.negative, length=length, tol=self.s.bifurcation_tol * self.s.span, method=self.s.location)
        lo, hi, note = found.lo, found.hi, found.note
        lo_c = found.lo_probe.point if found.lo_probe is not None else None
        hi_c = found.hi_probe.point if found.hi_probe is not None else None
        v_lo = lo_c.v if lo_c is not None else A.value
        v_hi = hi_c.v if hi_c is not None else B.value
        fold = ds is not None and A.tangent is not None and B.tangent is not None and A.tangent.v * B.tangent.v < 0
        record = {
            "parameter": 0.5 * (v_lo + v_hi),
            "kind": "fold" if fold else "bifurcation",
            "bracket": [v_lo, v_hi],
            "negative_eigenvalues_before": A.negative,
            "negative_eigenvalues_after": B.negative,
            "multiplicity": abs(B.negative - A.negative),
            "arclength": A.arclength + 0.5 * (lo + hi) * length,
            "branch": A.branch,
            "after_point": A.index,
            "location": found.method,
            "probes": found.probes,
        }
        if note:
            record["note"] = note
        critical = None
        nearest = found.lo_probe if found.lo_probe is not None else found.hi_probe
        if nearest is not None:
            near = nearest.point
            res = self._newton_result(near.v, near.x, near.lam, near.iterations, 0.0)
            res.stability = nearest.stability  # labelled at the probe: the same numbers
            e = res.equilibrium
            record.update(force=e.force.tolist(), end_moment=e.end_moment.tolist(), energy=e.energy,
                          eigenvalue_nearest_zero=_nearest_zero(res.stability.smallest_eigenvalues))
            if fold:  # the parameter is stationary along the branch there: tau_v ~ 0
                t = self.arc.tangent(near.x, near.lam, near.v, A.tangent)
                record["tangent_parameter"] = t.v
            critical = Point(index=-1, branch=A.branch, value=near.v, arclength=record["arclength"], result=res,
                             iterations=near.iterations, solver="newton", step=0.0,
                             tangent=None)
        log.debug("%s at %s = %.10g (negative eigenvalues %d -> %d)", record["kind"], self.s.param,
                 record["parameter"], A.negative, B.negative)
        return record, critical

    def _switch(self, critical: Point, record: dict, ds: float) -> bool:
        """Leave the branch at a bifurcation along the critical eigenvector."""
        self.layout = self.path.setup(critical.value).layout  # natural steps: the layout chosen on A
        self.arc = self._arclength()
        st = critical.result.stability
        j = int(np.argmin(np.abs(np.asarray(st.smallest_eigenvalues))))
        dx = st.mode(j)
        t = Tangent(dx, np.zeros_like(critical.lam), 0.0)
        n = self.arc.norm(t)
        t = Tangent(self.s.switch_direction * dx / n, np.zeros_like(critical.lam), 0.0)
        step = max(min(ds, self.s.largest_step), self.s.smallest_step)
        for _ in range(12):
            c = self.arc.correct(critical.x, critical.lam, critical.value, t, step)
            if c.converged:
                break
            step *= 0.5
        else:
            record["switch"] = f"could not leave the branch: {c.message}"
            return False
        tB = self.arc.tangent(c.x, c.lam, c.v, t)
        if tB.v * self.s.direction < 0 and self.s.method == "natural":
            record["switch_note"] = "the bifurcating branch turns back in the parameter (subcritical)"
        critical_point = self._point(critical.result, value=critical.value, iterations=critical.iterations,
                                     solver="newton", step=0.0, branch=critical.branch, arclength=critical.arclength)
        self._accept(critical_point)
        res = self._newton_result(c.v, c.x, c.lam, c.iterations, 0.0)
        branch = max(p.branch for p in self.points) + 1
        first = self._point(res, value=c.v, iterations=c.iterations, solver="newton", step=step, branch=branch,
                            arclength=critical.arclength + step, tangent=tB)
        self._accept(first)
        record["switched"] = True
        record["new_branch"] = branch
        self.switched = True
        log.info("switched to branch %d at %s = %.10g", branch, self.s.param, critical.value)
        return True


def _nearest_zero(values) -> float | None:
    values = np.asarray(values, float)
    return float(values[np.argmin(np.abs(values))]) if values.size else None


def sweep(scene: Scene, settings: SweepSettings | None = None, *, listener: Callable[[str, object], None] | None = None, **overrides) -> SweepResult:
    """Run a sweep of ``scene`` (its sweep section, or settings / keyword overrides)."""
    settings = settings or SweepSettings.resolve(scene, **overrides)
    return Sweeper(scene, settings, listener=listener).run()
