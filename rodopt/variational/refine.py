"""Automatic refinement: a solution its mesh does not resolve is solved again on a finer one.

The resolution guard (rodopt.variational.resolution) turns a converged solve whose frames
turn by more than MAX_ROTATION in one element (aliasing) or by half a turn on S^3 or more
(q_k.q_k+1 <= 0, a phase slip) into a failure. Here, unless ``discretisation.refine: false``,
the scene is solved again on a doubled mesh:
  - under-resolved without a slip (every element below half a turn on S^3): straight to
    ``elements_needed`` (N 2^k), starting from the solution with every element halved along
    its own literal rotation, so that the turns it carries are kept;
  - a phase slip: its turn count is not to be trusted, so 2 N elements from the scene's own
    start (the default guess interpolates the clamps literally; a given guess is continued
    onto the clamps by rodopt.variational.guess.onto_clamps).
It stops at ``discretisation.max_elements`` (default max(20000, elements)) or where the mesh
would not fit in memory (rodopt.scene.memory), and the failure then names the element and
the number of elements needed.
"""

from __future__ import annotations

import logging
from typing import Callable

import numpy as np

from ..scene.memory import shortfall
from ..scene.schema import Discretisation, Scene
from .solve import PHASE_SLIP, UNDER_RESOLVED, VariationalResult

log = logging.getLogger("rodopt.variational")


def halved(q: np.ndarray, times: int = 1) -> np.ndarray:
    """Node frames with every element split in two ``times`` times: the new node is the
    midpoint on S^3, (q_k + q_k+1)/|q_k + q_k+1|, i.e. half of the literal rotation between
    its neighbours (valid while q_k.q_k+1 > -1)."""
    q = np.asarray(q, float)
    for _ in range(times):
        mid = q[:-1] + q[1:]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        out = np.empty((2 * len(q) - 1, 4))
        out[::2], out[1::2] = q, mid
        q = out
    return q


def refusal(d: Discretisation, target: int) -> str | None:
    """Why a solve is not refined to ``target`` elements, as the suffix its message gains
    (``discretisation.refine: false``, ``discretisation.max_elements``, or a mesh that would
    not fit in memory), or None where it may be. Both refinements (this guard's and the
    answer's, rodopt.answer) stop by these rules."""
    if not d.refine:
        return "; not refined (discretisation.refine: false)"
    if target > d.refine_cap:
        return (f"; automatic refinement stops at discretisation.max_elements = {d.refine_cap}: "
                f"set discretisation.elements: {target} (or more) to go on")
    why = shortfall(target)
    if why is not None:
        return f"; refinement stopped: {why}"
    return None


def unresolved(result: VariationalResult) -> bool:
    """True where the solve's status says the discrete rod does not resolve the solution (a phase slip,
    or under-resolved)."""
    return result.status in (PHASE_SLIP, UNDER_RESOLVED)


def refine_until_resolved(scene: Scene, result: VariationalResult,
                          solve: Callable[[Scene, np.ndarray | None], VariationalResult]
                          ) -> tuple[Scene, VariationalResult]:
    """Solve again on doubled meshes while the guard fails; ``solve(scene, guess)`` is the
    route that produced ``result`` (guess None: the scene's own start). Returns the scene of
    the last solve (its elements changed where refined) and its result."""
    d = scene.discretisation
    first = result.elements
    history: list[str] = []
    while unresolved(result):
        res = result.resolution
        N = result.elements
        target = 2 * N if res.phase_slip else max(2 * N, res.elements_needed)
        refused = refusal(d, target)
        if refused is not None:
            result.message += refused
            break
        how = "from the scene's start" if res.phase_slip else "from the solution, every element halved"
        note = f"refined from {N} to {target} elements ({how}): {res.problem()}"
        log.info("%s: %s", scene.name, note)
        history.append(note)
        guess = None if res.phase_slip else halved(result.equilibrium.q, int(np.log2(target // N)))
        scene = scene.with_elements(target)
        result = solve(scene, guess)
    if history:
        result.notes = history + result.notes
        result.warnings = history + result.warnings
        result.guess["refined_from"] = first
    return scene, result
