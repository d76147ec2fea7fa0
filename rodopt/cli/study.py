"""rodopt study SCENE.yaml: every route's time and error on a ladder of meshes, and a recommendation."""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from pathlib import Path

    from ..scene.schema import Scene


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt study`` to the command line."""
    p = sub.add_parser("study", help="speed against error: a convergence study of a scene over a ladder of meshes")
    p.add_argument("scene", help="scene YAML file (a reference: section gives the closed form to measure against)")
    p.add_argument("--elements", help="comma-separated ladder of element counts (default 25,50,...,3200)")
    p.add_argument("--out", help="output directory (default: runs/<scene name>-study, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace the files of an earlier study in --out")
    p.add_argument("--repeats", type=int, default=3, help="timing runs per measurement when a run is cheap (median)")
    p.add_argument("--measure", help="the error ranked on the chart: force, moment, position, frame or energy")
    p.add_argument("--target", action="append", type=float, help="an error target for the recommendation (repeatable)")
    p.add_argument("--no-hamiltonian", action="store_true", help="skip the Hamiltonian refinement")
    p.add_argument("--compiled", action="store_true", help="solve with generated C (solver.compiled: true)")
    p.add_argument("--report", action="store_true", help="also write report.html and report.md (the run report's style)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="solve the meshes on a local Dask cluster of N single-threaded workers")
    where.add_argument("--scheduler", metavar="ADDRESS", help="solve the meshes on a running Dask scheduler")
    p.set_defaults(handler=handle)


def parse_ladder(text: str | None) -> tuple[int, ...] | None:
    """The element counts of ``--elements 25,50,100`` (None where not given); UsageError for
    fewer than two or any below 2."""
    from . import UsageError

    if text is None:
        return None
    try:
        ladder = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise UsageError(f"--elements: expected comma-separated whole numbers, got {text!r}") from None
    if len(ladder) < 2 or min(ladder) < 2:
        raise UsageError(f"--elements: expected at least two element counts, each >= 2, got {text!r}")
    return ladder


class ProgressBar:
    """A one-line bar on stderr."""

    def __init__(self, stream=None, width: int = 30):
        self.stream, self.width = stream or sys.stderr, width  # sys.stderr now, not at import
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, label: str) -> None:
        filled = int(self.width * done / max(total, 1))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r[{bar}] {done}/{total} {label:<28.28} {time.perf_counter() - self.start:6.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def handle(args: argparse.Namespace) -> int:
    """Run the convergence study of a scene and write its directory; 0, 2 for bad input, 3
    where the study cannot be made (no converged solve to measure)."""
    from ..io.rundir import choose_output, staged
    from ..scene.loader import load_scene
    from ..study import StudyError, run_study
    from ..report.study_output import write_study
    from ..report.study_report import write_study_report
    from ..study.run import MeasureError
    from . import EXIT_NOT_CONVERGED, EXIT_OK, UsageError

    scene = load_scene(args.scene)
    if args.compiled:
        scene = scene.replace("solver.compiled", True)
    ladder = parse_ladder(args.elements)
    if args.repeats < 1:
        raise UsageError(f"--repeats: expected a whole number >= 1, got {args.repeats}")
    if args.measure is not None:
        from ..scene.reference import MEASURES, reference_solution

        ref = reference_solution(scene)
        allowed = ref.measures if ref is not None else MEASURES
        if args.measure not in allowed:
            raise UsageError(f"--measure: expected one of {', '.join(allowed)}, got {args.measure!r}")
    out = choose_output(args.out, f"{scene.name}-study", overwrite=args.overwrite)
    kwargs = {} if not args.target else {"targets": tuple(args.target)}
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a whole number >= 1, got {args.workers}")
    from ..cluster import ClusterError, cluster

    try:
        with cluster(workers=args.workers, scheduler=args.scheduler) as client:
            study = run_study(scene, elements=ladder, repeats=args.repeats, hamiltonian=not args.no_hamiltonian,
                              measure=args.measure, progress=None if args.quiet else ProgressBar(), client=client,
                              **kwargs)
    except ClusterError as e:
        raise UsageError(str(e)) from None
    except MeasureError as e:
        raise UsageError(f"--measure: {e}") from None
    except StudyError as e:
        print(f"rodopt study: {e}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    with staged(out) as stage:
        names = write_study(stage, study)
        if args.report:
            names += write_study_report(stage, f"rodopt study: {scene.name}")
    if not args.quiet:
        print(f"{scene.name}: study over N = {', '.join(map(str, study.ladder))} against {study.reference.description} "
              f"({study.reference_source}), {study.seconds:.1f} s")
        for name, entry in study.orders.items():
            v = entry.get("variational")
            if v:
                print(f"  {name}: observed order {v['fitted']:.2f} (declared {v['declared']})")
        for r in study.recommendations:
            print(f"  {r['text']}")
        print(f"  wrote {out}: {', '.join(names)}")
    return EXIT_OK


def run_into(stage: Path, scene: Scene, args: argparse.Namespace) -> list[str]:
    """rodopt run --study: the study of the run's scene, written to STAGE/study/."""
    from ..study import StudyError, run_study
    from ..report.study_output import write_study
    from ..report.study_report import STUDY_DIR

    ladder = parse_ladder(args.study) if args.study else None
    try:
        study = run_study(scene, elements=ladder, progress=None if args.quiet else ProgressBar())
    except StudyError as e:
        print(f"rodopt run: study skipped: {e}", file=sys.stderr)
        return []
    d = stage / STUDY_DIR
    d.mkdir()
    names = [f"{STUDY_DIR}/{n}" for n in write_study(d, study)]
    if not args.quiet:
        for r in study.recommendations:
            print(f"  study: {r['text']}")
    return names
