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
    from ..constitutive import constitutive_of
    from ..scene.memory import estimate, gib
    from ..scene.scales import scales_of
    from ..scene.supports import AXES, supports_of

    sup = supports_of(scene)
    law = constitutive_of(scene.rod).describe()
    N = scene.discretisation.elements
    free_nodes = N + 1 - (sup.start_clamp is not None) - (sup.end_clamp is not None)
    chord = "".join(AXES[j] for j in sup.chord_components)
    loads = [f"{AXES[j]}" for j in range(3) if sup.load_coefficients[j] != 0]
    lines = [
        f"scene {scene.name!r}: valid",
        f"  rod: length {scene.rod.length:g}, {'isotropic' if scene.rod.isotropic else 'anisotropic'}, "
        f"{'uniform' if scene.rod.uniform else 's-dependent'}",
        f"  energy: {law['law']}" + (f", parameters {law['parameters']}" if law.get("parameters") else ""),
        f"  mesh: {N} elements; unknowns: Euler parameters at {free_nodes} free nodes ({4 * free_nodes} numbers)",
        f"  constraints: unit norm at {free_nodes} nodes"
        + (f", chord r(L) - r(0) in {chord} (multiplier: the force)" if chord else "")
        + (f"; dead load potential in {''.join(loads)}" if loads else ""),
    ]
    lines += section_lines(scene)
    lines += _loads_lines(scene)
    for note in sup.notes:
        lines.append(f"  symmetry: {note}")
    lines += rotation_lines(scene)
    sc = scales_of(scene.rod)
    lines.append(f"  solved in scaled units: lengths by L = {sc.length:g}, stiffness by K0 = {sc.stiffness:g}, "
                 f"moments by K0/L = {sc.moment:g}, forces by K0/L^2 = {sc.force:g}")
    lines.append(f"  memory: about {gib(estimate(N))} for {N} elements"
                 + (f"; automatic refinement up to {scene.discretisation.refine_cap} elements"
                    if scene.discretisation.refine else "; automatic refinement off"))
    if scene.rod.radius is not None:
        a = scene.rod.radius
        lines.append(f"  radius {a:g}: the pictures' tube; parts of the rod closer than {2 * a:g} pass through each other "
                     "(reported, not prevented: no contact is modelled)")
    if scene.initial_guess.from_ is not None:
        from ..scene.guess_file import read_solution

        saved = read_solution(scene.initial_guess.from_)
        lines.append(f"  initial guess: from {scene.initial_guess.from_} ({len(saved['s']) - 1} elements, interpolated)")
    return lines


def _loads_lines(scene) -> list[str]:
    from ..scene.loads import load_model

    loads = scene.loads
    if not loads.given:
        return []
    model = load_model(scene)
    parts = []
    if loads.distributed:
        parts.append(f"{len(loads.distributed)} distributed")
    if loads.point:
        parts.append(f"{len(loads.point)} point load{'s' if len(loads.point) > 1 else ''} at s = "
                     + ", ".join(f"{s:g}" for s in model.point_s))
    if loads.gravity is not None:
        parts.append(f"gravity {loads.gravity.weight_per_length:g} per length")
    total = ", ".join(f"{x:.6g}" for x in model.total())
    nodes = len(model.mesh_points())
    return [f"  loads along the rod: {'; '.join(parts)}; in all [{total}]; as one dead-load weight per element "
            f"(n varies along s)" + (f"; mesh nodes at the {nodes} load positions" if nodes else "")]


def section_lines(scene: Scene) -> list[str]:
    """The section, the material and the stiffness they give (nothing when K is given)."""
    rod = scene.rod
    if rod.section is None:
        return []
    g = lambda x: f"{x:.6g}"  # noqa: E731
    sec, mat = rod.section.at_stations(), rod.material.material()
    dims = ", ".join(f"{k} {_range(v)}" for k, v in sec.dimensions.items())
    lines = [f"  section: {sec.shape}, {dims}" + (" (tapered)" if rod.section.tapered else ""),
             f"    area {_range(sec.area)}, I1 {_range(sec.I1)}, I2 {_range(sec.I2)}, J {_range(sec.J)} "
             f"(I1 about d1, I2 about d2)",
             f"  material: E {g(mat.youngs_modulus)}, G {g(mat.shear_modulus)}, nu {g(mat.poissons_ratio)}"]
    K = rod.stiffness
    if K.constant is not None:
        lines.append(f"  stiffness K = [E I1, E I2, G J] = [{', '.join(g(k) for k in K.constant)}]")
    else:
        lines.append(f"  stiffness K = [E I1, E I2, G J]: a table of {len(K.s)} points in s, within "
                     f"{rod.stiffness_table_error:.1e} (relative) of the taper's exact stiffness between them")
    return lines


def _range(v) -> str:
    import numpy as np

    a = np.atleast_1d(np.asarray(v, float))
    return f"{a.min():.6g}" if np.ptp(a) == 0 else f"{a[0]:.6g} .. {a[-1]:.6g}"


def rotation_lines(scene: Scene) -> list[str]:
    """Every clamp's rotation in radians, degrees and turns, and the notes on large angles."""
    from ..scene.angles import angle_notes, describe_rotation

    lines = [f"  ends.{name}.rotation: {describe_rotation(end.rotation)}"
             for name, end in (("start", scene.ends.start), ("end", scene.ends.end)) if end.rotation is not None]
    return lines + [f"  note: {n}" for n in angle_notes(scene)]


def handle(args: argparse.Namespace) -> int:
    """Validate the scene (SceneError: exit 2) and print what would be modelled; 0."""
    from ..scene.loader import load_scene
    from ..variational.options import check_ipopt_options

    scene = load_scene(args.scene)
    # not validation (which never builds a solver): the model layer's probe, asked for here
    check_ipopt_options(scene.solver.ipopt)
    if not args.quiet:
        print("\n".join(describe(scene)))
    return 0
