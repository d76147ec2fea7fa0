"""rodopt report DIR: rebuild DIR/report.html and DIR/report.md from the saved results."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("report", help="rebuild the report of a saved run (report.html, report.md)")
    p.add_argument("directory", help="a run directory written by rodopt run (or a fit directory: rodopt fit; "
                   "or a batch directory: rodopt batch)")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pathlib import Path

    from ..report import write_report

    if (Path(args.directory) / "fit.json").is_file() and not (Path(args.directory) / "result.json").exists():
        from ..report.fit_report import write_fit_report

        written = write_fit_report(args.directory)
    elif (Path(args.directory) / "batch.json").is_file() and (Path(args.directory) / "summary.json").is_file():
        from ..report.batch_report import write_batch_report

        written = write_batch_report(args.directory)
    else:
        written = write_report(args.directory)
    if not args.quiet:
        print("wrote " + ", ".join(str(Path(args.directory) / name) for name in written))
    return 0
