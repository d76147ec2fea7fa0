"""Checks that need the whole scene: what the ends hold must make a well-posed equilibrium."""

from __future__ import annotations

import numpy as np

from .errors import SceneError
from .memory import shortfall
from .scales import check_magnitudes
from .schema import Scene
from .supports import AXES, supports_of


def _check_tables(scene: Scene) -> None:
    L = scene.rod.length
    for key in ("stiffness", "intrinsic_strains"):
        field = getattr(scene.rod, key)
        if field.constant is None:
            s = np.asarray(field.s)
            tol = 1e-12 * L
            if abs(s[0]) > tol or abs(s[-1] - L) > tol:
                raise SceneError(
                    f"rod.{key}.s", f"the table must run from s = 0 to s = length = {L:g}, got {s[0]:g} to {s[-1]:g}"
                )
    if scene.rod.radius is not None and scene.rod.radius >= L / 2:
        raise SceneError("rod.radius", f"{scene.rod.radius:g} is not small beside the length {L:g}: "
                         "a rod is slender (radius well below length / 2)")
    K = scene.rod.stiffness
    values = [K.constant] if K.constant is not None else K.values
    for i, row in enumerate(values):
        for j, k in enumerate(row):
            if not k > 0:
                where = "rod.stiffness" + (f"[{j}]" if K.constant is not None else f".values[{i}][{j}]")
                if K.matrix:
                    where = "rod.stiffness" + (f"[{j}][{j}]" if K.constant is not None else f".values[{i}][{j}][{j}]")
                raise SceneError(where, f"stiffnesses must be positive, got {k:g}")
    if K.coupled:
        for i, M in enumerate(K.matrices()):
            eig = np.linalg.eigvalsh(M)
            if not eig[0] > 1e-12 * eig[-1]:
                where = "rod.stiffness" + ("" if K.constant is not None else f".values[{i}]")
                raise SceneError(where, "the stiffness matrix must be symmetric positive definite; its eigenvalues are "
                                        + ", ".join(f"{e:.6g}" for e in eig))


def _check_ends(scene: Scene) -> None:
    ends = scene.ends
    for name in ("start", "end"):
        end = getattr(ends, name)
        if end.force is not None:
            for j in range(3):
                if end.held[j] and end.force[j] != 0:
                    raise SceneError(
                        f"ends.{name}.force[{j}]",
                        f"a force on the held coordinate {AXES[j]} is taken by the support; "
                        f"set it to 0 or free ends.{name}.position[{j}] (null)",
                    )
    for j in range(3):
        if not ends.start.held[j] and not ends.end.held[j]:
            raise SceneError(
                "ends",
                f"the {AXES[j]} position is held at neither end, so the rod is free to translate along {AXES[j]}; "
                f"hold ends.start.position[{j}] or ends.end.position[{j}]",
            )
    both = [j for j in range(3) if ends.start.held[j] and ends.end.held[j]]
    if both:
        d = np.array([ends.end.position[j] - ends.start.position[j] for j in both])
        dist = float(np.linalg.norm(d))
        L = scene.rod.length
        if dist >= L:
            what = "end distance" if len(both) == 3 else f"end distance in {''.join(AXES[j] for j in both)}"
            raise SceneError(
                "ends.end.position",
                f"{what} {dist:.12g} is not shorter than the rod length {L:.12g} "
                "(an inextensible rod cannot reach; at equality the tension is undetermined)",
            )
    free = supports_of(scene).free_rotations
    if free >= 2:
        raise SceneError(
            "ends",
            f"nothing holds the rod's orientation: {free} independent rigid rotations are free; "
            "clamp an end (rotation: ...), or hold or load more position components",
        )


def _check_loads(scene: Scene) -> None:
    from .loads import check_loads, load_model

    for key, message in check_loads(scene.loads, scene.rod.length):
        raise SceneError(key, message)
    if not scene.loads.given:
        return
    pieces = len(load_model(scene).mesh_points()) + 1
    d = scene.discretisation
    for key, n in (("elements", d.elements), ("coarse_to_fine", d.coarse_to_fine)):
        if n is not None and n < pieces:
            raise SceneError(f"discretisation.{key}", f"{n} elements cannot put a node at each of the "
                             f"{pieces - 1} point loads and load-range ends; use at least {pieces}")
    if scene.reference is not None and load_model(scene).active:
        raise SceneError("reference", f"the {scene.reference.kind} closed form has no loads along the rod: "
                         "remove loads or reference")


def _check_memory(scene: Scene) -> None:
    why = shortfall(scene.discretisation.elements)
    if why is not None:
        raise SceneError("discretisation.elements", why)


def check_scene(scene: Scene) -> None:
    """The checks across keys that pydantic's per-key validation cannot make (tables, rod.energy,
    loads, ends, Ipopt options, the reference), each raising rodopt.scene.errors.SceneError naming
    the key path."""
    _check_tables(scene)
    check_magnitudes(scene)
    _check_memory(scene)
    if scene.rod.energy is not None:
        from .energy_checks import check_energy

        check_energy(scene)
    _check_loads(scene)
    _check_ends(scene)
    if scene.reference is not None:
        from .reference import check_reference

        check_reference(scene)
