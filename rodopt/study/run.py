"""A convergence study of one scene: a ladder of meshes, every route's time and error.

Routes (each a point on the speed-against-error chart):
  - ``variational``: one solve at N, CasADi construction included (cold, in-process);
  - ``variational-repeat``: the same solve with the problem already built (what each solve
    of a sweep or a repeated study costs);
  - ``richardson`` / ``romberg``: extrapolation from 2 / 3 consecutive ladder meshes
    (declared orders 4 and 6; ``rodopt.study.extrapolate``), the time of all their solves;
  - ``hamiltonian``: shooting (7.159) started from the coarsest variational solution that
    makes it converge, the time of both.
Errors are against the scene's closed form (``reference:``), else against the tightest
Hamiltonian solution, else against the highest-order extrapolation of the finest meshes
(an estimate, and said so). Timings are medians of ``repeats`` runs where one run is cheap.
"""

from __future__ import annotations

import importlib
import logging
import statistics
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..cluster import map_unordered
from ..equilibrium import Equilibrium
from ..scene.reference import ReferenceSolution, chord_symmetry, reference_solution
from ..scene.schema import Scene
from ..scene.supports import supports_of
from ..variational.elements import ORDER
from ..variational.compiled import compiled_problem
from ..variational.nlp import Problem
from ..variational.solve import ipopt_options, solve_variational
from .extrapolate import ROUTES, asymptotic_points, extrapolate, fitted_order, pareto_front
from .reference_errors import error_of, measured

log = logging.getLogger("rodopt.study")

DEFAULT_LADDER = (25, 50, 100, 200, 400, 800, 1600, 3200)
TARGETS = (1e-3, 1e-6, 1e-9)
CHEAP_SECONDS = 1.0  # repeat a measurement only when one run is cheaper than this
ROUNDING = 1e-14  # relative floor below which errors are rounding, not discretisation


class StudyError(RuntimeError):
    """A study that cannot be scored: no mesh converged, or nothing to measure against."""


class MeasureError(ValueError):
    """A measure the study's reference does not fix (bad input)."""


@dataclass
class Point:
    """One route evaluated once: its wall time and its errors against the reference."""

    route: str
    elements: tuple[int, ...]
    seconds: float
    converged: bool
    errors: dict[str, float] = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    order: int | None = None
    detail: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """'route N=25+50': the route and its meshes."""
        return f"{self.route} N={'+'.join(map(str, self.elements))}"

    def to_dict(self) -> dict:
        """The point as study.json holds it."""
        return {"route": self.route, "elements": list(self.elements), "seconds": self.seconds,
                "converged": self.converged, "order": self.order, "errors": self.errors,
                "values": {k: np.asarray(v).tolist() for k, v in self.values.items()}, **self.detail}


@dataclass
class Study:
    """A convergence study: the scene, the reference it is measured against and where it came
    from, the measure ranked, the ladder of meshes, every route's points, the fitted orders,
    the Hamiltonian refinement, the Pareto front, the recommendations and the timings."""
    scene: Scene
    reference: ReferenceSolution
    reference_source: str  # "closed form", "hamiltonian", "extrapolation (estimate)"
    measure: str  # the measure ranked on the chart and in the recommendation
    ladder: tuple[int, ...]
    points: list[Point]
    orders: dict[str, dict]
    hamiltonian: dict
    pareto: list[int]  # indices into points
    recommendations: list[dict]
    repeats: int
    seconds: float
    ran_on: str = "in-process"  # or "N Dask workers": where the meshes were solved and timed

    def route_points(self, route: str) -> list[Point]:
        """The points of one route, in ladder order."""
        return [p for p in self.points if p.route == route]

    def to_dict(self) -> dict:
        """study.json: every point, the orders, the Pareto front and the recommendations."""
        ref = self.reference
        from ..constitutive import constitutive_of

        return {
            "scene": self.scene.name,
            "constitutive": constitutive_of(self.scene.rod).describe(),
            "reference": {"kind": ref.kind, "description": ref.description, "source": self.reference_source,
                          "measures": list(ref.measures), "params": ref.params},
            "measure": self.measure,
            "elements": list(self.ladder),
            "declared_order": ORDER,
            "orders": self.orders,
            "points": [p.to_dict() for p in self.points],
            "hamiltonian": self.hamiltonian,
            "pareto": [self.points[i].label for i in self.pareto],
            "recommendations": self.recommendations,
            "repeats": self.repeats,
            "seconds": self.seconds,
            "ran_on": self.ran_on,
            "timing_note": ("wall times in this process; " if self.ran_on == "in-process" else
                            f"wall times of each mesh on its worker ({self.ran_on}, each mesh on one; workers "
                            "sharing cores slow each other); ") + "medians of repeated runs where a run is cheap; "
            "'variational' includes building the CasADi problem and the Ipopt solver, "
            "'variational-repeat' reuses them",
        }


# -- measuring one mesh -----------------------------------------------------------------------


def _median_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    times = [time.perf_counter() - t0]
    while len(times) < repeats and times[0] < CHEAP_SECONDS:
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _variational(scene: Scene, N: int, repeats: int) -> dict:
    s = scene.with_elements(N)
    first = solve_variational(s)
    opts = ipopt_options(s)

    def build():
        problem = compiled_problem(first.layout) if s.solver.compiled else Problem(first.layout)
        problem.solver(opts)
        return problem

    build_seconds, _ = _median_time(build, repeats) if first.layout is not None else (first.build_seconds, None)
    times = []
    result = first
    for _ in range(max(1, repeats if first.total_seconds < CHEAP_SECONDS else 1)):
        result = solve_variational(s)  # the problem is cached now: guess, solve and postprocess
        times.append(result.total_seconds)
    solve_seconds = statistics.median(times)
    return {
        "result": result,
        "build_seconds": build_seconds,
        "solve_seconds": solve_seconds,
        "iterations": result.iterations,
        "status": result.status,
        "converged": result.converged,
    }


# -- the reference ----------------------------------------------------------------------------


def _hamiltonian_module():
    # part of rodopt, not an optional route: an import error is a bug to see, not a study
    # that quietly drops its Hamiltonian refinement (issue 10)
    return importlib.import_module("rodopt.hamiltonian")


def computed_reference(scene: Scene, eq: Equilibrium, description: str) -> ReferenceSolution:
    """A reference from a (much more accurate) solution: every measure the scene leaves free,
    in the solution's own basis about the chord where the scene's equilibria come in a
    family turned about it (rodopt.scene.reference.chord_symmetry)."""
    sup = supports_of(scene)
    s, e = scene.ends.start, scene.ends.end
    family = chord_symmetry(scene)
    axis, point = (None, None) if family is None else family
    tangent = sup.spin or axis is not None
    free = ReferenceSolution(
        kind="computed",
        description=description,
        primary="force" if sup.chord_components else "position",
        force=np.zeros(3) if sup.chord_components else None,
        moment=np.zeros(3) if s.clamped else None,
        position=np.zeros(3) if not all(e.held) else None,
        frame=(np.zeros(3) if tangent else np.zeros(4)) if not e.clamped else None,
        frame_kind="tangent" if tangent else "frame",
        energy=0.0,
        plane_from_solution=axis is not None,
        chord=axis,
        axis_point=point,
    )
    values = measured(eq, free)
    return ReferenceSolution(**{**free.__dict__, **{k: np.asarray(v, float) if k != "energy" else float(v)
                                                   for k, v in values.items()}})


def _values(eq: Equilibrium, ref: ReferenceSolution) -> dict:
    return measured(eq, ref)


def _errors(values: dict, ref: ReferenceSolution) -> dict[str, float]:
    out = {}
    for k, v in values.items():
        if k == "frame":
            v = np.asarray(v, float) / np.linalg.norm(v)
        out[k] = error_of(k, v, ref)
    return out


# -- the study --------------------------------------------------------------------------------


def _progress_noop(done: int, total: int, label: str) -> None:
    pass


def run_study(
    scene: Scene,
    *,
    elements: tuple[int, ...] | None = None,
    repeats: int = 3,
    hamiltonian: bool = True,
    targets: tuple[float, ...] = TARGETS,
    measure: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    client: Any = None,
) -> Study:
    """Solve the scene on every mesh of the ladder and evaluate every route against the reference.

    ``client``: a Dask client (rodopt.cluster.cluster): the meshes of the ladder are
    independent and are solved and timed on its workers, each on one; the Hamiltonian
    refinement and the fits follow here."""
    t_start = time.perf_counter()
    progress = progress or _progress_noop
    ladder = tuple(sorted(set(int(n) for n in (elements or DEFAULT_LADDER))))
    ham = _hamiltonian_module() if hamiltonian else None
    total = len(ladder) + (1 if ham else 0) + 1
    done = 0

    runs = {}
    progress(done, total, f"variational N={ladder[0]}" if client is None else f"{len(ladder)} meshes on workers")
    # the largest meshes first: on workers the longest jobs start first
    order = sorted(ladder, reverse=client is not None)
    for i, run in map_unordered(_variational, [(scene, N, repeats) for N in order], client=client, key="rodopt-study"):
        N = order[i]
        if isinstance(run, BaseException):
            raise run
        runs[N] = run
        if not run["converged"]:
            log.warning("N=%d did not converge: %s", N, run["result"].message)
        done += 1
        following = [n for n in order if n not in runs]
        progress(done, total, f"variational N={following[0]}" if following and client is None else f"N={N} done")

    ref = reference_solution(scene)
    source = "closed form"
    ham_info: dict = {"available": ham is not None, "attempts": []}
    ham_point = None
    if ham is not None:
        progress(done, total, "hamiltonian refinement")
        ham_point, ham_info = _hamiltonian_refinement(ham, scene, ladder, runs, repeats)
        done += 1
    if ref is None:
        ref, source = _fallback_reference(scene, ladder, runs, ham, ham_info)
    if measure is not None and measure not in ref.measures:
        raise MeasureError(f"{measure!r} is not a measure of this reference; choose one of {', '.join(ref.measures)}")
    measure = measure or ref.primary

    progress(done, total, "extrapolation and fits")
    points: list[Point] = []
    for N in ladder:
        run = runs[N]
        vals = _values(run["result"].equilibrium, ref) if run["converged"] else {}
        errs = _errors(vals, ref) if vals else {}
        detail = {"build_seconds": run["build_seconds"], "solve_seconds": run["solve_seconds"],
                  "iterations": run["iterations"], "status": run["status"]}
        points.append(Point("variational", (N,), run["build_seconds"] + run["solve_seconds"], run["converged"],
                            errs, vals, ORDER, detail))
        points.append(Point("variational-repeat", (N,), run["solve_seconds"], run["converged"], errs, vals, ORDER,
                            dict(detail, build_seconds=0.0)))
    for route in ROUTES:
        for j in range(len(ladder) - route.meshes + 1):
            Ns = ladder[j:j + route.meshes]
            if not all(runs[N]["converged"] for N in Ns):
                continue
            if source.startswith("extrapolation") and Ns == ladder[-route.meshes:]:
                continue  # the reference itself
            vals = _extrapolated([_values(runs[N]["result"].equilibrium, ref) for N in Ns],
                                 [scene.rod.length / N for N in Ns])
            seconds = sum(runs[N]["build_seconds"] + runs[N]["solve_seconds"] for N in Ns)
            points.append(Point(route.name, Ns, seconds, True, _errors(vals, ref), vals, route.order))
    if ham_point is not None:
        ham_point.values = _values(ham_point.values.pop("equilibrium"), ref)
        ham_point.errors = _errors(ham_point.values, ref)
        points.append(ham_point)

    orders = _orders(points, ref)
    front = pareto_front([p.seconds if p.converged else np.nan for p in points],
                         [p.errors.get(measure, np.nan) for p in points])
    study = Study(scene, ref, source, measure, ladder, points, orders, ham_info, front.tolist(), [], repeats, 0.0)
    if client is not None:
        from ..cluster import workers_of

        study.ran_on = f"{workers_of(client)} Dask workers"
    study.recommendations = [recommend(study, t) for t in targets]
    study.seconds = time.perf_counter() - t_start
    progress(total, total, "done")
    return study


def _extrapolated(values: list[dict], hs: list[float]) -> dict:
    out = {}
    for k in values[0]:
        out[k] = extrapolate(hs, [v[k] for v in values], base_order=ORDER)
        if k == "energy":
            out[k] = float(out[k])
    return out


def _fallback_reference(scene, ladder, runs, ham, ham_info):
    finest = runs[ladder[-1]]["result"]
    if ham is not None and finest.converged:
        best = ham.solve_hamiltonian(scene.with_elements(ladder[-1]), finest.equilibrium)
        if best.converged:
            ham_info["reference_residual"] = float(best.residual)
            return computed_reference(scene, best.equilibrium, "the Hamiltonian solution started from the finest mesh"), "hamiltonian"
    route = max((r for r in ROUTES if r.meshes <= len(ladder)), key=lambda r: r.meshes, default=None)
    if route is None or not finest.converged:
        raise StudyError("no reference to measure against: the scene has no reference: section, no Hamiltonian "
                         "solution converged, and the finest meshes did not converge or are too few to extrapolate")
    Ns = ladder[-route.meshes:]
    pseudo = computed_reference(scene, finest.equilibrium, "")
    vals = _extrapolated([_values(runs[N]["result"].equilibrium, pseudo) for N in Ns], [scene.rod.length / N for N in Ns])
    if "frame" in vals:
        vals["frame"] = np.asarray(vals["frame"]) / np.linalg.norm(vals["frame"])
    desc = f"{route.name} extrapolation (order {route.order}) of N = {', '.join(map(str, Ns))}: an estimate"
    ref = ReferenceSolution(**{**pseudo.__dict__, "description": desc, **{k: v for k, v in vals.items()}})
    return ref, "extrapolation (estimate)"


def _hamiltonian_refinement(ham, scene, ladder, runs, repeats):
    info: dict = {"available": True, "attempts": []}
    for N in ladder:
        run = runs[N]
        if not run["converged"]:
            continue
        s = scene.with_elements(N)
        try:
            first = ham.solve_hamiltonian(s, run["result"].equilibrium)
        except (RuntimeError, ValueError) as e:  # a failed shooting (or one it cannot set up) is data: try the next mesh
            info["attempts"].append({"elements": N, "status": f"error: {e}"})
            continue
        info["attempts"].append({"elements": N, "status": str(first.status), "converged": bool(first.converged)})
        if not first.converged:
            continue
        seconds = [float(first.seconds)]
        while len(seconds) < repeats and seconds[0] < CHEAP_SECONDS:
            seconds.append(float(ham.solve_hamiltonian(s, run["result"].equilibrium).seconds))
        ham_seconds = statistics.median(seconds)
        info.update(from_elements=N, seconds=ham_seconds, status=str(first.status), residual=float(first.residual),
                    converged=True)
        cold = run["build_seconds"] + run["solve_seconds"]
        point = Point("hamiltonian", (N,), cold + ham_seconds, True, {}, {"equilibrium": first.equilibrium}, None,
                      {"variational_seconds": cold, "hamiltonian_seconds": ham_seconds,
                       "status": str(first.status), "residual": float(first.residual)})
        return point, info
    info["converged"] = False
    return None, info


def _orders(points: list[Point], ref: ReferenceSolution) -> dict:
    out = {}
    for name in ref.measures:
        scale = max(1.0, float(np.max(np.abs(np.atleast_1d(getattr(ref, name))))))
        entry = {}
        for route, declared in (("variational", ORDER),) + tuple((r.name, r.order) for r in ROUTES):
            pts = [p for p in points if p.route == route and name in p.errors]
            if len(pts) < 2:
                continue
            Ns = [p.elements[0] for p in pts]
            errs = [p.errors[name] for p in pts]
            idx = asymptotic_points(Ns, errs, floor=ROUNDING * scale)
            fit = fitted_order(np.asarray(Ns)[idx], np.asarray(errs)[idx]) if len(idx) >= 2 else float("nan")
            entry[route] = {"declared": declared, "fitted": fit, "elements": [int(Ns[i]) for i in idx]}
        out[name] = entry
    return out


def recommend(study: Study, target: float) -> dict:
    """The fastest converged point whose error in the study's measure is at most ``target``."""
    m = study.measure
    # one solve from scratch: the build counts; a repeated solve is quoted beside it
    ok = [p for p in study.points if p.route != "variational-repeat" and p.converged and p.errors.get(m, np.inf) <= target]
    where = f"for error {target:.0e} in {m} on this scene"
    if not ok:
        best = min((p for p in study.points if p.converged and m in p.errors), key=lambda p: p.errors[m], default=None)
        text = f"{where}: no route of this study reaches it"
        if best is not None:
            text += f" (best: {describe(best)}, error {best.errors[m]:.1e}); extend the ladder or add the Hamiltonian refinement"
        return {"target": target, "route": None, "text": text}
    p = min(ok, key=lambda p: p.seconds)
    text = f"{where}, use {describe(p)}: {p.seconds * 1e3:.3g} ms (error {p.errors[m]:.1e})"
    plain = [q for q in ok if q.route == "variational"]
    if p.route == "variational":
        again = next(q for q in study.points if q.route == "variational-repeat" and q.elements == p.elements)
        text += f"; each further solve on this mesh (problem built once) {again.seconds * 1e3:.3g} ms"
    else:
        if plain:
            q = min(plain, key=lambda q: q.seconds)
            text += f"; plain variational needs N = {q.elements[0]} ({q.seconds * 1e3:.3g} ms)"
        else:
            text += "; plain variational does not reach it on this ladder" + _needed(study, target)
    return {"target": target, "route": p.route, "elements": list(p.elements), "seconds": p.seconds,
            "error": p.errors[m], "text": text}


def _needed(study: Study, target: float) -> str:
    pts = [p for p in study.points if p.route == "variational" and p.converged and study.measure in p.errors]
    if not pts:
        return ""
    p = pts[-1]
    N = p.elements[0] * (p.errors[study.measure] / target) ** (1 / ORDER)
    return f" (about N = {N:.2g} at order {ORDER})"


def describe(p: Point) -> str:
    """A point's route in words ('the variational solve on N = 200 elements', 'romberg
    extrapolation (order 6) of N = 50, 100, 200')."""
    if p.route == "variational":
        return f"the variational solve on N = {p.elements[0]} elements"
    if p.route == "variational-repeat":
        return f"the variational solve on N = {p.elements[0]} with the problem built once (repeated solves)"
    if p.route == "hamiltonian":
        return f"a variational solve on N = {p.elements[0]} refined by Hamiltonian shooting"
    order = p.order
    return f"{p.route} extrapolation (order {order}) of N = {', '.join(map(str, p.elements))}"
