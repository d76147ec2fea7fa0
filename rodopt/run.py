"""The in-process entry point: a scene in, a Result out.

What every default solve runs (the planar model and its shooting, the checks, the label, the
answer) is imported with this module, at ``import rodopt``, rather than inside the first
solve: it is the package's entry point, and a first call then costs what a repeated one does
(about 15 ms of module and dataclass creation moved to ``import rodopt``, which takes 0.3 s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .answer import settle
from .checks.crosscheck import cross_check
from .planar import planar_setup, shooting, solve_planar  # noqa: F401 - the cross-check's planar shooting
from .result import Result
from .scene.schema import Scene
from .stability import conjugate, second_opinion, stability_of  # noqa: F401 - the second opinion's test
from .stability import ldlt  # noqa: F401 - the planar label's inertia count (its library loads on first use)
from .threads import blas_threads, small_pages, spare_core
from .variational.kkt import NEAR_SOLUTION, polish, solve_by_newton
from .variational.options import check_ipopt_options
from .variational.refine import refine_until_resolved
from .variational.solve import problem_for, solve_variational

if TYPE_CHECKING:
    from collections.abc import Mapping


def solve(scene: Scene, *, progress: bool = False, **options) -> Result:
    """Solve a validated scene. Options go to :func:`rodopt.variational.solve_variational` (guess, lam_g, ...).

    A solution the mesh does not resolve (a phase slip, or frames turning more than the
    midpoint rule resolves per element) is solved again on a refined mesh
    (rodopt.variational.refine) unless ``discretisation.refine`` is false; the Result's
    scene is then the refined one.

    After a converged variational solve the Hamiltonian cross-check runs when
    ``scene.hamiltonian.enabled``, then ``rodopt.answer`` forms the answer with its error
    bars (``Result.answer``), refining first where ``discretisation.accuracy`` asks for it.
    The top-level status is ``converged`` only for an answer an independent check backs
    (``Result.status``).
    """
    if not isinstance(scene, Scene):
        from .scene.loader import load_scene

        scene = load_scene(scene)
    with blas_threads(), small_pages():
        result = _pipeline(scene, progress=progress, **options)
        if result.converged:
            result = settle(result, lambda finer, guess: _pipeline(finer, progress=progress, guess=guess))
    return result


def _pipeline(scene: Scene, *, progress: bool = False, **options) -> Result:
    """Variational solve (refined until its mesh resolves it), stability, cross-check, second
    opinion."""
    # refused before any solve, whichever route solves (the planar Newton uses no Ipopt)
    check_ipopt_options(scene.solver.ipopt)
    _side_by_side_setting()

    def route(sc: Scene, guess=None):
        """One solve of the scene's route; ``guess`` where refinement starts from a solution.
        The planar model where the scene lies in a plane (it takes the same scales, guard and
        refinement as the spatial one: its result is the spatial discretisation's)."""
        opts = options if guess is None else {**{k: v for k, v in options.items() if k != "lam_g"}, "guess": guess}
        v = _planar(sc, opts)
        if v is None and sc.solver.method == "newton" and set(opts) <= {"guess"}:
            v = solve_by_newton(sc, progress=progress, guess=opts.get("guess"))
        elif v is None:
            v = solve_variational(sc, progress=progress, **opts)
        return polish(sc, v) if v.status in NEAR_SOLUTION else v

    # a phase slip or an aliased mesh is never the answer: refined (discretisation.refine)
    # or failed; the scene of the result is the one solved (its elements where refined)
    scene, variational = refine_until_resolved(scene, route(scene), route)
    labelled = variational.converged and scene.solver.stability
    if labelled and scene.hamiltonian.enabled and side_by_side(scene):
        result = _label_beside_cross_check(scene, variational)
    else:
        if labelled:
            variational.stability = stability_of(variational)
        result = Result(scene=scene, variational=variational)
        _cross_check(result)
    if labelled:
        _second_opinion(result)
    return result


# Elements from which the label runs beside the cross-check where a core is free: at 10^5
# elements each takes ~0.5 s; below a few thousand they take milliseconds and a thread's start
# and the GIL's hand-overs cost more than the overlap hides. From here (>= the variational
# SEQUENCE_FROM) the label's problem is the numpy one (variational.numeric, its element
# functions by ctypes): the label thread calls no CasADi function while the cross-check's do.
SIDE_BY_SIDE_FROM = 20_000


def side_by_side(scene: Scene, environ: Mapping[str, str] | None = None) -> bool:
    """Whether the stability label runs in a second thread while this one cross-checks:
    RODOPT_SIDE_BY_SIDE ``1`` wherever the label's problem is the numpy one (from the variational
    SEQUENCE_FROM elements), ``0`` never, ``auto`` (or unset) from SIDE_BY_SIDE_FROM elements
    where a core is free now (rodopt.threads.spare_core: on a busy machine the two threads only
    contend for the GIL and a core). Below SEQUENCE_FROM the label evaluates CasADi functions,
    which release the GIL and make DM results and sparsity patterns, whose reference counts are
    not thread-safe (casadi issue 3518), while the cross-check's integrators do the same."""
    from .variational.sequenced import SEQUENCE_FROM

    chosen = _side_by_side_setting(environ)
    if chosen == "0" or scene.discretisation.elements < SEQUENCE_FROM:
        return False
    return chosen == "1" or (scene.discretisation.elements >= SIDE_BY_SIDE_FROM and spare_core())


def _side_by_side_setting(environ: Mapping[str, str] | None = None) -> str:
    """RODOPT_SIDE_BY_SIDE as ``1``, ``0`` or ``auto`` (rodopt.scene.errors.switch_setting: any
    other value is bad input, refused before any solve by ``_pipeline``)."""
    from .scene.errors import switch_setting

    return switch_setting("RODOPT_SIDE_BY_SIDE", environ)


def _label_beside_cross_check(scene: Scene, variational) -> Result:
    """The label (numpy, ARPACK and the compiled block LDL^T, which release the GIL for most of
    its time) in a thread beside the cross-check: they read the same converged result and write
    nothing the other reads. A thread, not a process: nothing is forked, nothing pickled. The
    label's exception, if any, is raised here after both finished, as the sequential order would
    (there the label fails before the cross-check runs: its exception also where both fail)."""
    import threading

    box: dict = {}

    def label():
        try:
            box["stability"] = stability_of(variational)
        except BaseException as e:  # noqa: BLE001 - handed to the calling thread and raised there (a
            box["error"] = e            # KeyboardInterrupt or SystemExit too, not a missing "stability")

    # what the label builds on first use, here before the threads split: its numpy problem and
    # the element library, generated from CasADi's SX where the disk cache has none (the solve
    # has built both unless its route was another: the planar Newton, Ipopt's compiled problem)
    problem, _ = problem_for(variational.layout)
    getattr(problem, "compiled", None)
    worker = threading.Thread(target=label, name="rodopt-label", daemon=True)
    worker.start()
    result = Result(scene=scene, variational=variational)
    try:
        _cross_check(result)
    except Exception:
        worker.join()
        if "error" in box:  # one after the other the cross-check would not have run
            raise box["error"] from None
        raise
    finally:
        worker.join()
    if "error" in box:
        raise box["error"]
    variational.stability = box["stability"]
    return result


def _planar(scene: Scene, options: dict):
    """The planar model's result where the scene qualifies (solver.model auto or planar), else
    None. A planar Newton that does not converge hands over to the spatial model (noted)."""
    if scene.solver.model == "spatial" or set(options) - {"guess"}:
        return None
    setup = planar_setup(scene, options.get("guess"))
    if setup[0] is None:
        if scene.solver.model == "planar":
            from .scene import SceneError

            raise SceneError("solver.model", f"planar, but the scene is not planar: {setup[1]}")
        return None
    result = solve_planar(scene, setup)
    if result.converged or result.solver_status != "Planar_Newton_Failed":
        return result  # converged, or converged on a mesh the resolution guard refuses (it refines)
    import logging

    logging.getLogger("rodopt.variational").info("planar model: %s; solving the spatial model", result.message)
    return None


def _cross_check(result: Result) -> None:
    hamiltonian, comparison = cross_check(result.scene, result.variational)
    result.sections["hamiltonian"] = hamiltonian
    result.sections["comparison"] = comparison
    result.sections["cross_check"] = comparison["agreement"]["verdict"]


def _second_opinion(result: Result) -> None:
    """The conjugate-point test along the shooting solution (the variational one if the
    shooting did not converge or did not run)."""
    v = result.variational
    ham = result.sections.get("hamiltonian")
    if getattr(ham, "converged", False) and ham.equilibrium is not None:
        second_opinion(v.stability, result.scene, ham.equilibrium, v.gauges, along="the Hamiltonian shooting solution")
    else:
        second_opinion(v.stability, result.scene, v.equilibrium, v.gauges)
