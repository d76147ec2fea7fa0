"""rodopt compare DIR_A DIR_B: two saved runs side by side (Markdown on stdout; --out DIR
writes DIR/compare.html and DIR/compare.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt compare`` to the command line."""
    p = sub.add_parser("compare", help="compare two saved runs (e.g. two meshes, or one parameter changed)")
    p.add_argument("a", metavar="DIR_A", help="first run directory")
    p.add_argument("b", metavar="DIR_B", help="second run directory")
    p.add_argument("--out", help="directory for compare.html and compare.md")
    p.add_argument("--overwrite", action="store_true", help="replace compare.html/compare.md in --out")
    p.add_argument("--quiet", action="store_true", help="do not print the Markdown")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    """Compare two run directories: the Markdown on stdout, compare.html/.md with --out; 0."""
    from pathlib import Path

    from ..report.write import COMPARE_HTML, COMPARE_MD, write_comparison
    from . import UsageError

    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {out}: exists and is not a directory")
        clash = [n for n in (COMPARE_HTML, COMPARE_MD) if (out / n).exists()]
        if clash and not args.overwrite:
            raise UsageError(f"--out {out}: already holds {clash[0]}; pass --overwrite or choose another directory")
    md, written = write_comparison(args.a, args.b, args.out)
    if not args.quiet:
        print(md)
        for path in written:
            print(f"wrote {path}")
    return 0
