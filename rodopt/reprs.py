"""Short ``repr`` texts for the objects a notebook shows: a few lines with the status, the
mesh and the key numbers, never the arrays (``repr`` of a Result once ran to 200,000
characters)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .equilibrium import Equilibrium
    from .result import Result
    from .scene.schema import Scene


def vector(v: Any, digits: int = 6) -> str:
    """[1.5, 0, -2e-08]: a short vector."""
    return "[" + ", ".join(f"{float(x):.{digits}g}" for x in np.asarray(v, float).ravel()) + "]"


def equilibrium(eq: Equilibrium) -> str:
    """<Equilibrium variational: 201 nodes on s in [0, 1], energy 0.5 / force [...], end position [...]>."""
    s = np.asarray(eq.s)
    return (f"<Equilibrium {eq.method}: {len(s)} nodes on s in [{s[0]:.6g}, {s[-1]:.6g}], energy {eq.energy:.8g}\n"
            f"  force n = {vector(eq.force)}, end position r(L) = {vector(eq.end_position)}>")


def result(res: Result) -> str:
    """Status, scene, mesh and solver; the force, end moment and position; stability, the
    cross-check, the answer's source and error bars (why, where it is unconfirmed) and a
    self-intersection warning where there is one."""
    v = res.variational
    head = (f"<Result {res.status}: {res.scene.name!r}, {v.elements} elements, {v.iterations} {v.solver} iterations, "
            f"{v.total_seconds:.3g} s")
    if not res.converged:
        return f"{head}\n  {v.message}>"
    e = res.equilibrium
    lines = [head,
             f"  force n = {vector(e.force)}, start moment m(0) = {vector(e.start_moment)}",
             f"  end position r(L) = {vector(e.end_position)}, elastic energy {e.energy:.10g}"]
    tail = []
    if v.stability is not None:
        tail.append("stable" if v.stability.stable else f"UNSTABLE (Morse index {v.stability.negative_eigenvalues})")
    verdict = res.sections.get("cross_check")
    if verdict:
        tail.append(f"cross-check: {verdict}")
    if tail:
        lines.append("  " + "; ".join(tail))
    answer = getattr(res, "answer", None)
    if answer is not None:
        err = answer.error_estimate
        bars = (f"r(L) +- {err['end_position']:.1e}, n +- {err['force']:.1e}" if err else "no error estimate")
        why = "" if res.status == "converged" else f": {res.why}"
        lines.append(f"  answer: {answer.source} ({bars}){why[:150]}")
    warning = ((res.summary or {}).get("self_intersection") or {}).get("warning")
    if warning:
        lines.append(f"  WARNING: {warning}")
    return "\n".join(lines) + ">"


def _end(end) -> str:
    held = end.held
    kind = "clamped" if end.clamped else "pinned" if all(held) else "free"
    parts = [kind + (f" at {vector(end.position)}" if all(held) else "")]
    if any(held) and not all(held):
        parts.append("position held in " + ", ".join("xyz"[j] for j in range(3) if held[j]))
    if np.any(end.dead_force):
        parts.append(f"force {vector(end.force)}")
    return ", ".join(parts)


def scene(sc: Scene) -> str:
    """Name, rod, mesh and how each end is held and loaded."""
    rod = sc.rod
    K = rod.stiffness
    stiffness = vector(K.constant) if K.constant is not None else f"a table over {len(K.s)} points"
    kind = f"{'isotropic' if rod.isotropic else 'anisotropic'}, {'uniform' if rod.uniform else 's-dependent'}"
    radius = f", radius {rod.radius:g}" if rod.radius is not None else ""
    return (f"<Scene {sc.name!r}: rod of length {rod.length:g}{radius}, K = {stiffness} ({kind}), "
            f"{sc.discretisation.elements} elements\n"
            f"  start: {_end(sc.ends.start)}; end: {_end(sc.ends.end)}>")
