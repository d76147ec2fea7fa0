"""The in-process entry point: a scene in, a Result out."""

from __future__ import annotations

from .result import Result
from .scene.schema import Scene
from .variational.solve import solve_variational


def solve(scene: Scene, *, progress: bool = False, **options) -> Result:
    """Solve a validated scene. Options go to :func:`solve_variational` (guess, lam_g, ...).

    After a converged variational solve the Hamiltonian cross-check runs when
    ``scene.hamiltonian.enabled``; its sections (``hamiltonian``, ``comparison``,
    ``cross_check``) never change the top-level status, which is the variational answer's.
    """
    if not isinstance(scene, Scene):
        from .scene.loader import load_scene

        scene = load_scene(scene)
    variational = solve_variational(scene, progress=progress, **options)
    result = Result(scene=scene, variational=variational)
    _cross_check(result)
    return result


def _cross_check(result: Result) -> None:
    from .checks.crosscheck import cross_check

    hamiltonian, comparison = cross_check(result.scene, result.variational)
    result.sections["hamiltonian"] = hamiltonian
    result.sections["comparison"] = comparison
    result.sections["cross_check"] = comparison["agreement"]["verdict"]
