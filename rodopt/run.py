"""The in-process entry point: a scene in, a Result out."""

from __future__ import annotations

from .result import Result
from .scene.schema import Scene
from .variational.solve import solve_variational


def solve(scene: Scene, *, progress: bool = False, **options) -> Result:
    """Solve a validated scene. Options go to :func:`solve_variational` (guess, lam_g, ...)."""
    if not isinstance(scene, Scene):
        from .scene.loader import load_scene

        scene = load_scene(scene)
    variational = solve_variational(scene, progress=progress, **options)
    if variational.status == "Solved_To_Acceptable_Level":
        from .continuation.kkt import polish

        variational = polish(scene, variational)
    if variational.converged and scene.solver.stability:
        from .stability import second_opinion, stability_of

        variational.stability = stability_of(variational)
        second_opinion(variational.stability, scene, variational.equilibrium, variational.gauges)
    return Result(scene=scene, variational=variational)
