"""rodopt.fit: the free numbers of a scene that make its equilibrium match measured data.

The route is Levenberg-Marquardt (Gauss-Newton with Marquardt's damping) on the exact
sensitivities of rodopt.sensitivity, not one Ipopt problem with the equilibrium as
constraints. Why: (1) every iterate is an equilibrium of the scene, found by Newton from
the sensitivities' first-order prediction on the branch the fit started on, so a fit that
stops early still stops at a real equilibrium, and a saddle is followed as surely as a
minimum; (2) the Jacobian of the residuals costs one factorisation of the KKT matrix and
one back-substitution per free number per iteration, and it is the same Jacobian the
standard errors need at the optimum; (3) the equilibrium-constrained problem would need
second derivatives of the first-order conditions (third derivatives of the energy) and an
inertia control that could not tell a fit's saddle from the rod's. Bounds are kept by
projection (the numbers at a bound with the gradient pushing out are held there).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..scene.errors import SceneError
from ..scene.schema import Scene
from ..sensitivity.scalars import base_scene, expand, scalar
from ..sensitivity.variational import Unavailable
from .data import FitData, load_data
from .model import Model, State
from .residuals import Residuals, tables_of
from .statistics import statistics

if TYPE_CHECKING:
    import os
    from collections.abc import Sequence

log = logging.getLogger("rodopt.fit")

METHOD = ("Levenberg-Marquardt on the exact sensitivities (implicit function theorem on the KKT system, one "
          "factorisation per iteration); every iterate an equilibrium, found by Newton on the first-order "
          "conditions from the sensitivities' prediction; bounds by projection")
CONVERGED, UNIDENTIFIABLE, NOT_CONVERGED = "converged", "unidentifiable", "not converged"
XTOL = 1e-10  # a step below this (relative to the numbers' sizes) ends the iteration
FTOL = 1e-10  # so does a step whose actual and predicted reductions of the cost are below this, relative
MAX_REJECTIONS = 12


@dataclass
class FitResult:
    """The outcome of a fit: ``status``, ``parameters`` (path -> value), ``standard_errors``,
    ``correlation`` (path -> path -> value), ``residual_rms``, the fitted ``scene`` and its
    equilibrium ``result`` (a VariationalResult), and what the data were."""

    status: str
    message: str
    paths: list[str]
    parameters: dict
    initial: dict
    standard_errors: dict
    correlation: dict
    residual_rms: float | None
    cost: float | None
    iterations: int
    seconds: float
    scene: Scene | None
    result: object | None  # VariationalResult of the fitted equilibrium
    initial_result: object | None
    data: FitData
    bounds: dict = field(default_factory=dict)
    at_bounds: list = field(default_factory=list)
    smooth: float = 0.0
    stats: dict = field(default_factory=dict)
    distances: np.ndarray | None = None  # of every point from its model point, at the optimum
    model_points: np.ndarray | None = None  # those model points (r at s, or the closest point)
    model_s: np.ndarray | None = None
    history: list = field(default_factory=list)
    method: str = METHOD
    checks: dict = field(default_factory=dict)  # stability and cross-check of the fitted equilibrium

    @property
    def converged(self) -> bool:
        """True where the fit converged."""
        return self.status == CONVERGED

    def to_dict(self) -> dict:
        """fit.json: status, message, the fitted numbers with their standard errors and
        correlation, the residual, start values, bounds, data and iterations."""
        from ..result import jsonable

        out = {
            "status": self.status,
            "message": self.message,
            "scene": None if self.scene is None else self.scene.name,
            "method": self.method,
            "parameters": self.parameters,
            "standard_errors": self.standard_errors,
            "correlation": self.correlation,
            "residual_rms": self.residual_rms,
            "initial": self.initial,
            "bounds": {p: list(b) for p, b in self.bounds.items()},
            "at_bounds": self.at_bounds,
            "smooth": self.smooth,
            "cost": self.cost,
            "residual_variance": self.stats.get("residual_variance"),
            "degrees_of_freedom": self.stats.get("degrees_of_freedom"),
            "condition": self.stats.get("condition"),
            "unidentifiable": self.stats.get("unidentifiable", []),
            "iterations": self.iterations,
            "seconds": self.seconds,
            "history": self.history,
            "data": self.data.summary(),
        }
        if self.distances is not None and len(self.distances):
            out["point_distances"] = {"max": float(np.max(self.distances)), "rms": float(np.sqrt(np.mean(self.distances**2)))}
            d = self.data
            out["points"] = {"measured": d.points, "s": [None if not np.isfinite(x) else x for x in d.s],
                             "model": self.model_points, "model_s": self.model_s, "distance": self.distances}
        if self.data.end and self.result is not None:
            out["end_residuals"] = _end_residuals(self.data, self.result.equilibrium)
        if self.result is not None:
            v = self.result.to_dict()
            out["equilibrium"] = {k: v[k] for k in ("force", "start_moment", "end_moment", "end_position",
                                                    "end_quaternion", "energy", "elements")}
        out.update(self.checks)
        return jsonable(out)


def parse_bounds(scene: Scene, bounds: dict[str, tuple[float | None, float | None]] | None, paths: list[str], *, key: str = "--bounds") -> dict:
    """{path: (lo, hi)} with None for an open side; a bound may name a table (all its values)."""
    out = {}
    for name, pair in (bounds or {}).items():
        try:
            lo, hi = pair
        except (TypeError, ValueError):
            raise SceneError(key, f"{name}: expected (low, high), got {pair!r}") from None
        lo = None if lo is None else float(lo)
        hi = None if hi is None else float(hi)
        if (lo is not None and not math.isfinite(lo)) or (hi is not None and not math.isfinite(hi)):
            raise SceneError(key, f"{name}: bounds must be finite numbers (leave a side empty for none)")
        if lo is not None and hi is not None and not lo < hi:
            raise SceneError(key, f"{name}: the lower bound {lo:g} is not below the upper {hi:g}")
        targets = expand(scene, name, key=key, tables=True)
        for t in targets:
            if t not in paths:
                raise SceneError(key, f"{t}: not a free number (free it with --free {t})")
            v = scalar(scene, t, key=key).value
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                raise SceneError(key, f"{t}: the scene's value {v:g} lies outside [{lo}, {hi}]: start inside the bounds")
            out[t] = (lo, hi)
    return out


def free_paths(scene: Scene, free: str | Sequence[str], *, key: str = "--free") -> list[str]:
    """The key paths of the free numbers (a table path expands to its values at every
    breakpoint, [*] to every index); SceneError where one is freed twice or none is given."""
    if isinstance(free, str):
        free = [free]
    paths: list[str] = []
    for f in free or []:
        for p in expand(scene, f, key=key, tables=True):
            if p in paths:
                raise SceneError(key, f"{p!r} is freed twice")
            paths.append(p)
    if not paths:
        raise SceneError(key, "no free number: name at least one key path, e.g. --free rod.stiffness[1]")
    return paths


def _start(scene: Scene):
    from ..variational.kkt import polish, solve_by_newton
    from ..variational.solve import solve_variational

    res = solve_by_newton(scene) if scene.solver.method == "newton" else solve_variational(scene)
    if res.status == "Solved_To_Acceptable_Level":
        res = polish(scene, res)
    return res


class _Fit:
    def __init__(self, model: Model, residuals: Residuals, lo, hi, D):
        self.model, self.res = model, residuals
        self.lo, self.hi, self.D = lo, hi, D

    def cost(self, state: State) -> tuple[float, np.ndarray]:
        e = self.res.data_rows(state.result.equilibrium, self.res.freeze(state.result.equilibrium))
        r, _ = self.res.smooth_rows(state.theta)
        return float(e @ e + r @ r), e

    def jacobian(self, state: State):
        frozen = self.res.freeze(state.result.equilibrium)
        lin, dirs = self.model.linearise(state)
        J = self.model.jacobian(lin, dirs, lambda eq: self.res.data_rows(eq, frozen))
        e = self.res.data_rows(state.result.equilibrium, frozen)
        r, R = self.res.smooth_rows(state.theta)
        return lin, dirs, e, J.reshape(len(e), len(state.theta)), r, R

    def run(self, state: State, max_iterations: int):
        mu = 1e-3
        history = []
        converged, message = False, ""
        k = len(state.theta)
        for it in range(max_iterations + 1):
            lin, dirs, e, J, r, R = self.jacobian(state)
            cost = float(e @ e + r @ r)
            history.append(cost)
            if converged or it == max_iterations:
                break
            Js = np.vstack([J, R]) * self.D
            rows = np.concatenate([e, r])
            g = Js.T @ rows
            A = Js.T @ Js
            th = state.theta
            held = [j for j in range(k) if (self.lo[j] is not None and th[j] <= self.lo[j] and g[j] > 0)
                    or (self.hi[j] is not None and th[j] >= self.hi[j] and g[j] < 0)]
            free = np.array([j for j in range(k) if j not in held], int)
            if free.size == 0:
                converged, message = True, "every free number is held at a bound"
                continue
            Af, gf = A[np.ix_(free, free)], g[free]
            diag = np.maximum(np.diag(Af), 1e-12 * max(np.max(np.diag(Af)), 1e-300))
            accepted = False
            for _ in range(MAX_REJECTIONS):
                try:
                    step = np.linalg.solve(Af + mu * np.diag(diag), -gf)
                except np.linalg.LinAlgError:
                    mu *= 10
                    continue
                delta = np.zeros(k)
                delta[free] = step
                trial_theta = np.clip(th + self.D * delta, [-np.inf if v is None else v for v in self.lo],
                                      [np.inf if v is None else v for v in self.hi])
                small = np.max(np.abs(trial_theta - th) / self.D) <= XTOL
                pred = -(gf @ step + 0.5 * step @ Af @ step)
                trial = self.model.solve(trial_theta, state, lin, dirs)
                if isinstance(trial, str):
                    log.info("  fit: step rejected: %s", trial)
                    mu *= 10
                    continue
                cost_t, _ = self.cost(trial)
                if cost_t <= cost or small:
                    rho = (cost - cost_t) / pred if pred > 0 else 0.0
                    mu = mu / 3 if rho > 0.75 else (mu * 2 if rho < 0.25 else mu)
                    mu = max(mu, 1e-15)
                    state, accepted = trial, True
                    log.info("  fit iteration %d: cost %.6e (step %.2e)", it + 1, cost_t,
                             float(np.max(np.abs(trial_theta - th) / self.D)))
                    if small or cost_t <= 1e-28 * max(history[0], 1e-300):
                        converged, message = True, "converged: the step fell below the tolerance"
                    elif cost - cost_t <= FTOL * cost and pred <= FTOL * cost:
                        converged, message = True, "converged: the cost no longer decreases"
                    break
                mu *= 4
                if pred <= 1e-14 * cost:
                    converged, message = True, "converged: no step reduces the residuals further"
                    break
            if not accepted and not converged:
                message = f"no step reduces the residuals (damping {mu:.1e}): the fit is stuck"
                break
        return state, (lin, dirs, e, J, r, R), converged, message, it, history


def fit(scene: Scene, data: FitData | str | os.PathLike | dict | np.ndarray, free: str | Sequence[str], *, bounds: dict[str, tuple[float | None, float | None]] | None = None, smooth: float = 0.0, max_iterations: int = 50, check: bool = True,
        keys: tuple[str, ...] = ("free", "bounds", "data", "smooth")) -> FitResult:
    """Fit the free numbers of a scene (key paths; a table path frees its values at every
    breakpoint, ``[*]`` ranges over an index) to measured data (rodopt.fitting.data).

    ``bounds``: {path: (low, high)} (None for an open side); ``smooth``: weight of the
    smoothness rows of freed tables; ``check``: label the fitted equilibrium's stability and
    cross-check it by shooting. Bad input raises SceneError/DataError before any solve;
    a fit that fails says so in ``status``."""
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        from ..scene.loader import load_scene

        scene = load_scene(scene)
    kf, kb, kd, ks = keys
    base = base_scene(scene)
    paths = free_paths(base, free, key=kf)
    limits = parse_bounds(base, bounds, paths, key=kb)
    data = load_data(data)
    data.check(base.rod.length, len(paths), key=kd)
    smooth = float(smooth)
    if not (math.isfinite(smooth) and smooth >= 0):
        raise SceneError(ks, f"expected a weight >= 0, got {smooth}")
    tables = tables_of(base, paths)
    if smooth > 0 and not tables:
        raise SceneError(ks, "smoothness applies to freed table values (e.g. --free rod.intrinsic_strains), "
                                   "and none is free")
    scalars = [scalar(base, p, key=kf) for p in paths]
    theta0 = np.array([s.value for s in scalars])
    D = np.array([s.scale for s in scalars])
    lo = [limits.get(p, (None, None))[0] for p in paths]
    hi = [limits.get(p, (None, None))[1] for p in paths]
    residuals = Residuals(data, tables, smooth)

    def result(status, message, **kw):
        values = dict(status=status, message=message, paths=paths, parameters=dict(zip(paths, theta0.tolist())),
                      initial=dict(zip(paths, theta0.tolist())), standard_errors={p: None for p in paths},
                      correlation={}, residual_rms=None, cost=None, iterations=0, seconds=time.perf_counter() - t0,
                      scene=None, result=None, initial_result=None, data=data, bounds=limits, smooth=smooth)
        values.update(kw)
        return FitResult(**values)

    start = _start(base)
    if not start.converged:
        return result(NOT_CONVERGED, f"the scene's own equilibrium did not converge: {start.message}",
                      initial_result=start)
    state = State(theta0.copy(), base, start)
    fitter = _Fit(Model(base, paths), residuals, lo, hi, D)
    try:
        state, last, converged, message, iterations, history = fitter.run(state, max_iterations)
    except Unavailable as e:
        return result(NOT_CONVERGED, f"the sensitivities are not available: {e}", initial_result=start)
    lin, dirs, e, J, r, R = last
    theta = state.theta
    at_bounds = [p for j, p in enumerate(paths) if (lo[j] is not None and theta[j] <= lo[j]) or
                 (hi[j] is not None and theta[j] >= hi[j])]
    fixed = [j for j, p in enumerate(paths) if p in at_bounds]
    stats = statistics(paths, theta, D, J, R, e, data.measurements, fixed)
    if not converged:
        status = NOT_CONVERGED
        message = message or f"no convergence in {max_iterations} iterations"
    elif not stats["identifiable"]:
        status = UNIDENTIFIABLE
        message = ("; ".join(u["text"] for u in stats["unidentifiable"]) +
                   ". The values are one point of a family that fits equally well; free fewer numbers or add data "
                   "that separate them (e.g. a measured force)")
    else:
        status = CONVERGED
        message = f"converged in {iterations} iterations" + (f"; at a bound: {', '.join(at_bounds)}" if at_bounds else "")
        if stats["degrees_of_freedom"] <= 0:
            message += ("; as many measured numbers as free ones: the data are met exactly and no standard error "
                        "can be estimated (measure more)")
    corr = {p: {q: (None if not np.isfinite(stats["correlation"][i, j]) else float(stats["correlation"][i, j]))
                for j, q in enumerate(paths)} for i, p in enumerate(paths)}
    model_points, model_s = residuals.model_points(state.result.equilibrium)
    distances = np.linalg.norm(model_points - data.points, axis=1) if len(model_points) else np.zeros(0)
    n_meas = len(data.points) + len(data.end)
    out = result(status, message, parameters=dict(zip(paths, theta.tolist())),
                 standard_errors=dict(zip(paths, stats["standard_errors"])), correlation=corr,
                 residual_rms=float(np.sqrt((e @ e) / max(n_meas, 1))), cost=float(e @ e + r @ r),
                 iterations=iterations, scene=state.scene, result=state.result, initial_result=start,
                 at_bounds=at_bounds, stats=stats, distances=distances, history=history, model_points=model_points,
                 model_s=model_s)
    if check:
        out.checks = _checks(out)
    out.seconds = time.perf_counter() - t0
    return out


def _end_residuals(data: FitData, eq) -> dict:
    """Measured against fitted, per end quantity (the frame: the angle between them, radians)."""
    from .residuals import frame_residual

    values = {"position": eq.end_position, "force": eq.force, "start_moment": eq.start_moment, "end_moment": eq.end_moment,
              "frame": eq.end_quaternion}
    out = {}
    for k, measured in data.end.items():
        e = frame_residual(eq.end_quaternion, measured) if k == "frame" else np.asarray(values[k]) - measured
        out[k] = {"measured": measured, "fitted": values[k], "difference": float(np.linalg.norm(e))}
    return out


def _checks(fit_result: FitResult) -> dict:
    """The fitted equilibrium labelled stable or not, and cross-checked by shooting."""
    from ..checks.crosscheck import cross_check
    from ..stability import stability_of

    v = fit_result.result
    v.stability = stability_of(v)
    out = {"stability": v.stability.to_dict()}
    hamiltonian, comparison = cross_check(fit_result.scene, v)
    out["cross_check"] = comparison["agreement"]["verdict"]
    out["comparison"] = {k: comparison.get(k) for k in ("max_position_difference", "force_difference", "agreement")}
    return out


__all__ = ["CONVERGED", "FitResult", "METHOD", "NOT_CONVERGED", "UNIDENTIFIABLE", "fit", "parse_bounds"]
