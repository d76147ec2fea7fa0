"""rodopt run [SCENE.yaml] --out DIR: solve a scene and write its results."""

from __future__ import annotations

import argparse
import logging
import time
from importlib import resources
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable
    from pathlib import Path

    from ..report.ahead import PlotsAhead
    from ..result import Result
    from ..scene.schema import Scene

log = logging.getLogger("rodopt")

DEFAULT_SCENE = "default.yaml"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt run`` and its options to the command line."""
    p = sub.add_parser("run", help="solve a scene (the built-in default scene when none is given)")
    p.add_argument("scene", nargs="?", help="scene YAML file (default: the built-in buckled rod)")
    p.add_argument("--out", help="output directory (default: runs/<scene name>, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace the files of an earlier run in --out")
    p.add_argument("--elements", type=int, help="override discretisation.elements")
    p.add_argument("--quiet", action="store_true", help="no progress or summary, only errors")
    p.add_argument("--render", action=argparse.BooleanOptionalAction, default=None,
                   help="draw the pictures and rod.vtp (default: the scene's render.enabled, true)")  # fmt: skip
    p.add_argument("--study", nargs="?", const="", metavar="LADDER",
                   help="also run the speed-against-error study (optionally on e.g. 25,50,100) into DIR/study "
                        "and add it to the report")
    p.add_argument("--sensitivities", metavar="PATH[,PATH...]",
                   help="derivatives of the answers with respect to these scalars of the scene (key paths, e.g. "
                        "ends.end.force[0],rod.stiffness[1]), written to result.json under sensitivities")
    p.set_defaults(handler=handle)


def default_scene_path() -> Traversable:
    """The built-in default scene (a buckled rod) shipped in rodopt/data."""
    return resources.files("rodopt") / "data" / DEFAULT_SCENE


def load_for_run(args: argparse.Namespace) -> Scene:
    """The scene ``rodopt run`` solves (the default one where none is given), with --elements applied
    and an initial_guess.from file checked before any solve; SceneError or UsageError otherwise."""
    from ..report.ahead import plots_process_setting
    from ..scene.loader import load_scene
    from . import UsageError

    plots_process_setting()  # a bad RODOPT_PLOTS_PROCESS is bad input: refused before any solve
    if args.scene is None:
        with resources.as_file(default_scene_path()) as path:
            scene = load_scene(path)
    else:
        scene = load_scene(args.scene)
    if args.elements is not None:
        if args.elements < 2:
            raise UsageError(f"--elements: expected a whole number >= 2, got {args.elements}")
        scene = scene.with_elements(args.elements)
    if scene.initial_guess.from_ is not None:  # a bad guess file is bad input: say so before any solve
        from ..scene.guess_file import read_solution

        read_solution(scene.initial_guess.from_)
    return scene


def write_artifacts(stage: Path, result: Result, args: argparse.Namespace, *, ahead: PlotsAhead | None = None) -> list[str]:
    """Files besides result.json and the arrays; each writer returns the names it wrote.
    The report goes last: it is built from the files in the stage, and embeds the PNGs the
    renderer listed under result.json's "pictures". ``ahead``: the report plots' child process,
    started earlier (``plots_child``); it is sent the plots here, or one is started here."""
    from ..io.hamiltonian import write_hamiltonian
    from ..render.outputs import render_run
    from ..report import write_report

    # --no-render draws nothing: the report's plots cost a run as much as the pictures;
    # `rodopt report DIR` draws them later
    figures = getattr(args, "render", None) is not False
    written = write_hamiltonian(stage, result)  # first: the report's plots read it
    if not figures:
        ahead = None
    else:
        from ..report.ahead import plots_ahead

        ahead = plots_ahead(stage, ahead)  # where a core is free, drawn by a second process during the pictures
    try:
        written = render_run(stage, result, enabled=getattr(args, "render", None)) + written
        if getattr(args, "study", None) is not None:
            from .study import run_into

            written += run_into(stage, result.scene, args)
        # inside the try: a child started just above is this function's alone to stop (handle()
        # stops only the one it started), also where the report itself fails or is interrupted
        written += write_report(stage, figures=figures, ahead=ahead)
    except BaseException:
        if ahead is not None:
            ahead.close()  # no child left drawing for a run that stops here
        raise
    return written


def headline(result: Result) -> str:
    """The first line: the status and, where the answer is not confirmed, why and what to do."""
    name = result.scene.name
    v = result.variational
    if not v.converged:
        return f"{name}: NOT CONVERGED: {v.message}"
    a = result.answer
    if result.status == "unconfirmed":
        return f"{name}: UNCONFIRMED (exit 5): {result.why}"
    if a is None:
        return f"{name}: converged in {v.iterations} {v.solver} iterations"
    met = f"; accuracy {a.accuracy:g} met" if a.accuracy is not None else ""
    return f"{name}: converged, {a.describe()}{met}"


def answer_lines(result: Result) -> list[str]:
    """The answer with its error bars, one quantity a line."""
    a = result.answer
    if a is None:
        return []
    fmt = lambda x: "[" + ", ".join(f"{c:.10g}" for c in x) + "]"  # noqa: E731
    e = a.error_estimate or {}
    pm = lambda m: f" +- {e[m]:.1e}" if e.get(m) is not None else " (no error bar)"  # noqa: E731
    return [
        f"  answer ({a.source}: {a.route.get('text', '')}):",
        f"    force n = {fmt(a.force)}{pm('force')}",
        f"    start moment m(0) = {fmt(a.start_moment)}{pm('start_moment')}   end moment m(L) = {fmt(a.end_moment)}{pm('end_moment')}",
        f"    end position r(L) = {fmt(a.end_position)}{pm('end_position')}   elastic energy = {a.energy:.12g}{pm('energy')}",
    ]


def summary(result: Result, out: Path | None) -> list[str]:
    """The lines ``rodopt run`` prints: the engineering summary first, then the solver's status (Ipopt
    or Newton iterations), the force, moments, end position and energy, the cross-check, stability
    and what was written to ``out``."""
    from ..scene.loads import load_model

    v = result.variational
    e = v.equilibrium
    fmt = lambda a: "[" + ", ".join(f"{x:.8g}" for x in a) + "]"  # noqa: E731
    from ..scene.angles import angle_notes
    from .engineering import engineering_lines

    # the first line leads with the answer and its error bars; the engineering summary follows
    # at once, then the answer's numbers
    lines = [headline(result)]
    if v.converged and v.message != "converged":
        lines.append(f"  {v.message}")  # how: Ipopt's acceptable level met solver.tol, a Newton polish, ...
    lines += [*(f"  note: {n}" for n in angle_notes(result.scene)), *engineering_lines(result.summary)]
    lines += answer_lines(result)
    if load_model(result.scene).active:
        lines.append(f"  loads along the rod: the force above is n(0); n(L) = {fmt(e.n_along[-1])}")
    refined = v.guess.get("refined_from")
    polished = [f" ({n})" for n in v.notes if n.startswith("polished by")]
    lines.append(f"  variational: {v.status} in {v.iterations} {v.solver} iterations{''.join(polished[:1])} on "
                 f"{v.elements} elements" + (f" (refined from {refined})" if refined else "")
                 + f"; build {v.build_seconds:.3f} s, solve {v.solve_seconds:.3f} s")
    if result.answer is None:
        lines += [
            f"  force n = {fmt(e.force)}   start moment m(0) = {fmt(e.start_moment)}",
            f"  end position r(L) = {fmt(e.end_position)}   elastic energy = {e.energy:.10g}",
        ]
    for g in v.gauges:
        lines.append(f"  gauge: {g['symmetry']} removed ({g['kind']})")
    for w in v.warnings:
        lines.append(f"  warning: {w}")
    if v.stability is not None:
        lines.append(f"  {v.stability.describe()}")
    lines += cross_check_lines(result)
    lines += sensitivity_lines(result)
    lines.append(f"  wrote {out} (report: {out}/report.html)")
    return lines


def cross_check_lines(result: Result) -> list[str]:
    """The Hamiltonian cross-check's lines of the summary: the shooting's status, segments and residual
    and the verdict (nothing where it was not asked for)."""
    h = result.sections.get("hamiltonian")
    comp = result.sections.get("comparison") or {}
    agreement = comp.get("agreement", {})
    word = agreement.get("verdict")
    if h is None or word is None:
        return []
    if word == "not run":
        return [f"  Hamiltonian cross-check not run: {agreement.get('reason', '')}"]
    if word == "cross-check failed":
        return [f"  Hamiltonian cross-check FAILED: {agreement.get('reason', '')}",
                "  (the answer rests on the meshes' own convergence instead)"]
    return [
        f"  Hamiltonian shooting: {h.status}, {h.segments} segment(s), residual {h.residual:.2e}, {h.seconds:.3f} s",
        f"  cross-check: {word.upper()}: max |r_var - r_ham| = {comp['max_position_difference']:.3e}, "
        f"|n_var - n_ham| = {comp['force_difference']:.3e}"
        + (f" (exceeds: {', '.join(agreement['exceeded'])})" if agreement.get("exceeded") else ""),
    ]


def sensitivity_lines(result: Result) -> list[str]:
    """One summary line per swept path: the derivatives of the end position, force, start moment and
    energy, or why they were not computed."""
    sens = result.sections.get("sensitivities")
    if sens is None:
        return []
    fmt = lambda a: "[" + ", ".join(f"{x:.6g}" for x in a) + "]"  # noqa: E731
    lines = []
    for path in sens:
        e = sens[path]
        if e.status != "computed":
            lines.append(f"  d/d {path}: {e.status.upper()}: {e.message}")
            continue
        d = e.derivatives
        line = (f"  d/d {path}: end position {fmt(d['end_position'])}, force {fmt(d['force'])}, "
                f"start moment {fmt(d['start_moment'])}, energy {float(d['energy']):.6g}")
        if e.comparison is not None:
            line += (f" (Hamiltonian route {e.comparison['verdict']}s: largest relative difference "
                     f"{e.comparison['max_relative_difference']:.1e})")
        else:
            line += f" (Hamiltonian route {e.hamiltonian_status}: {e.hamiltonian_message})"
        lines.append(line)
    return lines


def plots_child(args: argparse.Namespace) -> PlotsAhead | None:
    """The report plots' child process, started before the scene is read (where the report
    draws its plots and a second process is used: rodopt.report.ahead), so that its imports
    run beside this process's solve; None where there is none to start."""
    from ..report.ahead import PlotsAhead

    # a bad RODOPT_PLOTS_PROCESS is refused before anything starts: by PlotsAhead's second_process,
    # or, without a render, by load_for_run (before the scene is read)
    if getattr(args, "render", None) is False:
        return None
    ahead = PlotsAhead()
    return ahead if ahead.process is not None else None


def handle(args: argparse.Namespace) -> int:
    """Run ``rodopt run``: load, solve, check and write the run directory; the exit status (0
    converged, 2 bad input, 3 not converged, 5 unconfirmed). The report plots' child started
    here (``plots_child``) is stopped on every way out, an interrupt or an error included."""
    ahead = plots_child(args)
    try:
        return _handle(args, ahead)
    finally:
        if ahead is not None:
            ahead.close()  # a run that stopped before its report leaves no child (after it: nothing to do)


def _handle(args: argparse.Namespace, ahead: PlotsAhead | None) -> int:
    from ..io.rundir import choose_output, staged, write_result
    from ..run import solve
    from . import EXIT_NOT_CONVERGED, EXIT_OK, EXIT_UNCONFIRMED

    scene = load_for_run(args)
    paths = None
    if args.sensitivities is not None:
        from ..sensitivity import check_paths

        paths = check_paths(scene, args.sensitivities, key="--sensitivities")
    out = choose_output(args.out, scene.name, overwrite=args.overwrite)
    log.info("solving %s on %d elements", scene.name, scene.discretisation.elements)
    t0 = time.perf_counter()
    result = solve(scene, progress=not args.quiet)
    if paths and result.converged:
        result.sensitivities(paths)
    with staged(out) as stage:
        write_result(stage, result)
        write_artifacts(stage, result, args, ahead=ahead)
    log.info("done in %.2f s", time.perf_counter() - t0)
    if not args.quiet:
        print("\n".join(summary(result, out)))
    return {"converged": EXIT_OK, "unconfirmed": EXIT_UNCONFIRMED}.get(result.status, EXIT_NOT_CONVERGED)
