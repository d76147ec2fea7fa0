"""rodopt batch SCENE --grid PATH=START:STOP:NUM ... --out DIR: many solves as one table."""

from __future__ import annotations

import argparse
import logging
import sys
import time


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt batch`` and its options to the command line."""
    p = sub.add_parser("batch", help="solve a scene over a grid or samples of its numbers (in-process or on Dask)")
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("--grid", action="append", default=[], metavar="PATH=START:STOP:NUM",
                   help="a key path and its values (NUM values from START to STOP, or V1,V2,...); repeat for a "
                        "grid, the last varying fastest (points are solved along it, each from the one before)")
    p.add_argument("--zip", action="store_true", help="take the --grid values together instead of every combination")
    p.add_argument("--samples", metavar="FILE.csv", help="points as rows of a CSV file whose columns are key paths "
                                                         "(with --grid: every sample at every grid point)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="start a local Dask cluster of N single-threaded workers")
    where.add_argument("--scheduler", metavar="ADDRESS", help="use a running Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", required=True, metavar="DIR", help="the batch directory; the same command again resumes it")
    p.add_argument("--overwrite", action="store_true", help="start afresh in --out (the earlier batch's files go)")
    p.add_argument("--checks", default="auto", choices=["auto", "all", "label", "none"],
                   help="what runs per point (default auto: the stability label everywhere, all checks at 5 points)")
    p.add_argument("--cross-check", metavar="K", type=int,
                   help="all checks (cross-check, conjugate points) at every K-th point and the last, "
                        "instead of auto's five")
    p.add_argument("--save", default="all", choices=["none", "failed", "all"],
                   help="which points keep their solution under DIR/points (default all)")
    p.add_argument("--chunk", type=int, default=None, metavar="K", help="points per chunk along the fastest path (default 25)")
    p.add_argument("--cold", action="store_true", help="solve every point from the scene's guess (no warm starts)")
    p.add_argument("--elements", type=int, metavar="N", help="override discretisation.elements")
    p.add_argument("--no-report", action="store_true", help="skip report.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary, only errors")
    p.set_defaults(handler=handle)


class ProgressBar:
    """One line on stderr: points done, failures, time so far and an estimate of the time left."""

    def __init__(self, stream=None, width: int = 28):
        self.stream, self.width = sys.stderr if stream is None else stream, width  # the stderr of now
        self.tty = self.stream.isatty()
        self.last = 0.0
        self.shown = False

    def __call__(self, p) -> None:
        now = time.monotonic()
        final = p.remaining == 0
        if not final and now - self.last < (0.2 if self.tty else 5.0):
            return
        self.last = now
        frac = p.done / max(p.total, 1)
        bar = "#" * int(round(frac * self.width))
        eta = p.eta
        left = "" if eta is None else f", about {_duration(eta)} left"
        unconfirmed = f", {p.unconfirmed} unconfirmed" if p.unconfirmed else ""
        text = (f"[{bar:<{self.width}}] {p.done}/{p.total} points, {p.failed} not converged{unconfirmed}, "
                f"{_duration(p.elapsed)}{left}")
        if self.tty:
            self.stream.write("\r\033[K" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the progress line (where one was drawn on a terminal)."""
        if self.tty and self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.1f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _samples(path: str):
    import pandas as pd

    from . import UsageError

    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise UsageError(f"--samples {path}: no such file") from None
    except (OSError, ValueError, pd.errors.ParserError) as e:
        raise UsageError(f"--samples {path}: cannot read it as CSV ({str(e).splitlines()[0]})") from None


def handle(args: argparse.Namespace) -> int:
    """Run ``rodopt batch``: solve the grid or samples into --out (resuming what is there) and write
    the report; the exit status (0 every point converged, 3 some failed, 5 unconfirmed, 130
    interrupted)."""
    from ..batch import Checks, solve_many
    from ..cluster import ClusterError
    from ..batch.points import DEFAULT_CHUNK, parse_axis
    from . import EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK, UsageError
    from .run import load_for_run

    scene = load_for_run(args)
    if not args.grid and not args.samples:
        raise UsageError("nothing to solve: give --grid PATH=START:STOP:NUM (repeatable) or --samples FILE.csv")
    axes = dict(parse_axis(g) for g in args.grid)
    if len(axes) != len(args.grid):
        raise UsageError("--grid: the same key path given twice")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a whole number >= 1, got {args.workers}")
    if args.cross_check is not None and args.cross_check < 1:
        raise UsageError(f"--cross-check: expected a whole number >= 1, got {args.cross_check}")
    chunk = DEFAULT_CHUNK if args.chunk is None else args.chunk
    if chunk < 1:
        raise UsageError(f"--chunk: expected a whole number >= 1, got {chunk}")
    checks = Checks.of(args.checks)
    if args.cross_check is not None:
        checks = Checks(checks.level, args.cross_check)
    samples = _samples(args.samples) if args.samples else None
    bar = None if args.quiet else ProgressBar()
    # each point's own INFO lines (the shooting's record, ...) would bury the progress bar:
    # the table has what they say; warnings still show
    logging.getLogger("rodopt").setLevel(max(logging.getLogger("rodopt").level, logging.WARNING))
    try:
        batch = solve_many(scene, axes or None, samples=samples, grid=not args.zip, checks=checks, workers=args.workers,
                           scheduler=args.scheduler, out=args.out, save=args.save, chunk=chunk, warm=not args.cold,
                           overwrite=args.overwrite, progress=bar)
    except ClusterError as e:
        raise UsageError(str(e)) from None
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"rodopt batch: interrupted; every finished point is kept in {args.out}; run the same command again "
              f"to solve the rest", file=sys.stderr)
        return EXIT_INTERRUPTED
    if bar is not None:
        bar.close()
    written = ["results.csv", "results.parquet", "summary.json"]
    if not args.no_report:
        from ..report.batch_report import write_batch_report

        try:
            written += write_batch_report(batch.directory)
        except Exception as e:  # noqa: BLE001 - a report must never lose the batch
            print(f"rodopt batch: no report: {type(e).__name__}: {e}", file=sys.stderr)
    if not args.quiet:
        print(f"{scene.name}: {batch.headline()}")
        print(f"  {len(batch.points)} points over {', '.join(batch.points.paths)}; {batch.checks.describe()}")
        extra = f" ({batch.resumed} done by an earlier run)" if batch.resumed else ""
        where = {(): "nowhere (every point was done before)", ("in-process",): "in this process"}.get(
            tuple(batch.workers), f"on {len(batch.workers)} workers ({', '.join(batch.workers)})")
        print(f"  {batch.seconds:.1f} s, {where}{extra}")
        for note in batch.notes:
            print(f"  {note}")
        print(f"  wrote {batch.directory}: {', '.join(written)}" + (", points/" if args.save != "none" else ""))
    status = batch.status
    if status == "converged":
        return EXIT_OK
    if status == "unconfirmed":
        return EXIT_UNCONFIRMED
    return EXIT_NOT_CONVERGED


EXIT_UNCONFIRMED = 5
