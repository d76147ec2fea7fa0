"""rodopt report DIR: rebuild DIR/report.html and DIR/report.md from the saved results."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt report`` to the command line."""
    p = sub.add_parser("report", help="rebuild the report of a saved run, sweep, fit or batch (report.html, report.md)")
    p.add_argument("directory", help="a run directory written by rodopt run (or a sweep's: rodopt sweep, a fit's: rodopt fit, a batch's: rodopt batch)")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    """Rebuild the report of a run, a sweep, a fit or a batch directory; 0."""
    from pathlib import Path

    from ..report import write_report

    d = Path(args.directory)
    if (d / "sweep.json").is_file() and (d / "summary.json").is_file():
        from ..report.sweep_report import write_sweep_report

        written = write_sweep_report(d)
    elif (d / "fit.json").is_file() and not (d / "result.json").exists():
        from ..report.fit_report import write_fit_report

        written = write_fit_report(d)
    elif (d / "batch.json").is_file() and (d / "summary.json").is_file():
        from ..report.batch_report import write_batch_report

        written = write_batch_report(d)
    else:
        written = write_report(d)
    if not args.quiet:
        print("wrote " + ", ".join(str(Path(args.directory) / name) for name in written))
    return 0
