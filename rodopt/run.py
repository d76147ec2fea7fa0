"""The in-process entry point: a scene in, a Result out."""

from __future__ import annotations

from .result import Result
from .scene.schema import Scene
from .variational.solve import solve_variational


def solve(scene: Scene, *, progress: bool = False, **options) -> Result:
    """Solve a validated scene. Options go to :func:`rodopt.variational.solve_variational` (guess, lam_g, ...).

    After a converged variational solve the Hamiltonian cross-check runs when
    ``scene.hamiltonian.enabled``; its sections (``hamiltonian``, ``comparison``,
    ``cross_check``) never change the top-level status, which is the variational answer's.
    """
    if not isinstance(scene, Scene):
        from .scene.loader import load_scene

        scene = load_scene(scene)
    if scene.solver.method == "newton" and not options:
        from .continuation.kkt import solve_by_newton

        variational = solve_by_newton(scene, progress=progress)
    else:
        variational = solve_variational(scene, progress=progress, **options)
    if variational.status == "Solved_To_Acceptable_Level":
        from .continuation.kkt import polish

        variational = polish(scene, variational)
    labelled = variational.converged and scene.solver.stability
    if labelled:
        from .stability import stability_of

        variational.stability = stability_of(variational)
    result = Result(scene=scene, variational=variational)
    _cross_check(result)
    if labelled:
        _second_opinion(result)
    return result


def _cross_check(result: Result) -> None:
    from .checks.crosscheck import cross_check

    hamiltonian, comparison = cross_check(result.scene, result.variational)
    result.sections["hamiltonian"] = hamiltonian
    result.sections["comparison"] = comparison
    result.sections["cross_check"] = comparison["agreement"]["verdict"]


def _second_opinion(result: Result) -> None:
    """The conjugate-point test along the shooting solution (the variational one if the
    shooting did not converge or did not run)."""
    from .stability import second_opinion

    v = result.variational
    ham = result.sections.get("hamiltonian")
    if getattr(ham, "converged", False) and ham.equilibrium is not None:
        second_opinion(v.stability, result.scene, ham.equilibrium, v.gauges, along="the Hamiltonian shooting solution")
    else:
        second_opinion(v.stability, result.scene, v.equilibrium, v.gauges)
