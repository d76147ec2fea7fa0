"""rodopt check SCENE.yaml: validate only, and say what would be modelled."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

    from ..scene.schema import Scene


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt check`` to the command line."""
    p = sub.add_parser("check", help="validate a scene without solving it")
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("--quiet", action="store_true", help="print nothing when the scene is valid")
    p.set_defaults(handler=handle)


def describe(scene: Scene) -> list[str]:
    """The lines ``rodopt check`` prints: the rod, the mesh and its unknowns, the constraints
    and loads the supports give, the symmetries gauged, the radius and a guess file."""
    from ..scene.supports import AXES, supports_of

    sup = supports_of(scene)
    N = scene.discretisation.elements
    free_nodes = N + 1 - (sup.start_clamp is not None) - (sup.end_clamp is not None)
    chord = "".join(AXES[j] for j in sup.chord_components)
    loads = [f"{AXES[j]}" for j in range(3) if sup.load_coefficients[j] != 0]
    lines = [
        f"scene {scene.name!r}: valid",
        f"  rod: length {scene.rod.length:g}, {'isotropic' if scene.rod.isotropic else 'anisotropic'}, "
        f"{'uniform' if scene.rod.uniform else 's-dependent'}",
        f"  mesh: {N} elements; unknowns: Euler parameters at {free_nodes} free nodes ({4 * free_nodes} numbers)",
        f"  constraints: unit norm at {free_nodes} nodes"
        + (f", chord r(L) - r(0) in {chord} (multiplier: the force)" if chord else "")
        + (f"; dead load potential in {''.join(loads)}" if loads else ""),
    ]
    for note in sup.notes:
        lines.append(f"  symmetry: {note}")
    if scene.rod.radius is not None:
        a = scene.rod.radius
        lines.append(f"  radius {a:g}: the pictures' tube; parts of the rod closer than {2 * a:g} pass through each other "
                     "(reported, not prevented: no contact is modelled)")
    if scene.initial_guess.from_ is not None:
        from ..io.solution import read_solution

        saved = read_solution(scene.initial_guess.from_)
        lines.append(f"  initial guess: from {scene.initial_guess.from_} ({len(saved['s']) - 1} elements, interpolated)")
    return lines


def handle(args: argparse.Namespace) -> int:
    """Validate the scene (SceneError: exit 2) and print what would be modelled; 0."""
    from ..scene.loader import load_scene

    scene = load_scene(args.scene)
    if not args.quiet:
        print("\n".join(describe(scene)))
    return 0
