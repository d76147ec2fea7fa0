"""The command line: the only place that prints, and that turns outcomes into exit codes.

Exit status: 0 converged (or valid), 1 internal error (a bug: one line, RODOPT_DEBUG=1 for
the traceback), 2 bad input (or a mesh that will not fit in memory), 3 not converged (Ipopt's
status, or a solution the mesh does not resolve), 5 converged but not confirmed (the
cross-check disagrees or is under-resolved, the requested accuracy is not met), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_NOT_CONVERGED, EXIT_UNCONFIRMED, EXIT_INTERRUPTED = 0, 1, 2, 3, 5, 130

# Every module of this package with a register(subparsers) is a subcommand; these come first.
FIRST = ["run", "check"]


def _command_modules() -> list[str]:
    import pkgutil

    names = [m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")]
    return [n for n in FIRST if n in names] + sorted(n for n in names if n not in FIRST)


class UsageError(Exception):
    """Bad input found by a command: printed as one line, exit status 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rodopt", description="Equilibria of elastic Kirchhoff rods.")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"rodopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules():
        module = importlib.import_module(f"{__name__}.{name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def _setup_logging(quiet: bool) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    root = logging.getLogger("rodopt")
    root.handlers[:] = [handler]
    root.setLevel(logging.WARNING if quiet else logging.INFO)
    root.propagate = False


def main(argv: list[str] | None = None) -> int:
    """Run the rodopt command line on argv (default sys.argv[1:]) and return its exit status: 0
    done, 2 bad input (one line naming the key path), 3 not converged, 130 interrupted, and the
    commands' own statuses."""
    from ..io.rundir import OutputError
    from ..scene.errors import SceneError

    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_INPUT
    _setup_logging(getattr(args, "quiet", False))
    try:
        return int(args.handler(args))
    except (SceneError, OutputError, UsageError) as e:
        print(f"rodopt {args.command}: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"rodopt {args.command}: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        # the estimate (rodopt.scene.memory) let the mesh through, but the machine disagreed
        print(f"rodopt {args.command}: error: out of memory; nothing was written (use fewer elements, "
              "or run where more memory is free)", file=sys.stderr)
        return EXIT_INPUT
    except Exception as e:  # noqa: BLE001  (the last boundary: a bug is one line, never a traceback)
        if os.environ.get("RODOPT_DEBUG"):
            raise
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        print(f"rodopt {args.command}: internal error (a bug in rodopt): {type(e).__name__}: {first}; "
              "nothing was written; RODOPT_DEBUG=1 shows the traceback", file=sys.stderr)
        return EXIT_INTERNAL


def entry() -> None:
    """The ``rodopt`` console script: exit with main()'s status."""
    sys.exit(main())
