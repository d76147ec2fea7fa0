"""rodopt render SOURCE...: pictures of saved solutions, or an animation of a sequence.

One solution (a run directory or a solution.npz) gives rod.vtp, rod_<view>.png and
rod_panel.png next to it (or in --out) and, in a run directory, the ``pictures`` key of its
result.json. Several (a few sources, or a directory of .npz files or of run directories)
give an animation. Exit status 4: no OpenGL backend renders here (rod.vtp is still written).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

    from ..equilibrium import Equilibrium
    from ..scene.schema import Render, Scene

EXIT_NO_BACKEND = 4

FLAGS = ("field", "size", "views", "background", "colormap", "amplify", "exaggerate", "radius")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt render`` to the command line."""
    p = sub.add_parser("render", help="draw saved solutions (PNG views, rod.vtp) or animate a sequence of them")
    p.add_argument("sources", nargs="+", metavar="SOURCE", help="run directory, solution .npz, or a directory of them (a sequence)")
    p.add_argument("--out", help="directory to write to (default: the source's directory)")
    p.add_argument("--field", help="what colours the tube: bending_moment (default), twist, curvature, arc_length, none, ...")
    p.add_argument("--size", help="image size WIDTHxHEIGHT in pixels, e.g. 800x600")
    p.add_argument("--views", help="comma-separated views among iso, xy, xz, yz")
    p.add_argument("--no-panel", action="store_true", help="no combined panel image")
    p.add_argument("--background", help="background colour (name or #rrggbb)")
    p.add_argument("--colormap", help="a matplotlib colormap name")
    p.add_argument("--radius", type=float, help="tube radius in length units")
    p.add_argument("--overlay", metavar="OTHER", help="another solution of the same rod to draw over this one")
    p.add_argument("--amplify", help="factor on the overlay's difference, or 'auto'")
    p.add_argument("--exaggerate", help="factor on the displacement from the axis, or 'auto' (the picture says so)")
    p.add_argument("--animation", metavar="FILE", help="animation file name (.gif, or .mp4 with imageio-ffmpeg); default animation.gif")
    p.add_argument("--fps", type=float, default=8.0, help="animation frames per second (default 8)")
    p.add_argument("--quiet", action="store_true", help="print only errors")
    p.set_defaults(handler=handle)


def options_from(args: argparse.Namespace, scene: Scene | None) -> Render:
    """The scene's render options (or the defaults) with the command line's on top."""
    from pydantic import ValidationError

    from ..scene.schema import Render
    from . import UsageError

    base = (scene.render if scene is not None else Render()).model_dump()
    given = {}
    for flag in FLAGS:
        value = getattr(args, flag, None)
        if value is None:
            continue
        if flag == "size":
            try:
                value = [int(x) for x in value.lower().split("x")]
            except ValueError:
                raise UsageError(f"--size: expected WIDTHxHEIGHT in pixels, got {args.size!r}") from None
        elif flag == "views":
            value = [v.strip() for v in value.split(",") if v.strip()]
        elif flag in ("amplify", "exaggerate") and value != "auto":
            try:
                value = float(value)
            except ValueError:
                raise UsageError(f"--{flag}: expected a positive number or 'auto', got {value!r}") from None
        given[flag] = value
    if args.no_panel:
        given["panel"] = False
    try:
        return Render.model_validate({**base, **given})
    except ValidationError as e:
        err = e.errors()[0]
        flag = str(err["loc"][0]) if err["loc"] else ""
        msg = err["msg"].removeprefix("Value error, ")
        raise UsageError(f"--{flag}: {msg[0].lower()}{msg[1:]}") from None


def _out_dir(args, default: Path) -> Path:
    from . import UsageError

    out = Path(args.out) if args.out else default
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def handle(args: argparse.Namespace) -> int:
    """Draw one saved solution (its pictures and rod.vtp) or animate several; 0, or 4 where no
    backend renders."""
    from ..render.sources import solutions
    from . import EXIT_OK, UsageError

    found = solutions(args.sources)
    if len(found) > 1:
        if args.overlay:
            raise UsageError("--overlay: draws over one solution, but the sources hold a sequence")
        return _animate(args, found)
    if args.animation:
        raise UsageError("--animation: needs a sequence of solutions (a directory of them, or several sources)")
    return _pictures(args, found[0]) or EXIT_OK


def _pictures(args, src) -> int:
    from ..io.rundir import RESULT
    from ..render.outputs import NOT_CONVERGED, record, render_solution
    from ..render.sources import read_source

    options = options_from(args, src.scene)
    out = _out_dir(args, src.directory)
    if args.overlay:
        other = read_source(args.overlay).equilibrium
        if other.method == src.equilibrium.method:
            other = _renamed(other, Path(args.overlay).name)
    else:
        other = saved_hamiltonian(src.directory)
    title = src.scene.name if src.scene is not None else src.directory.name
    try:
        report = render_solution(
            src.equilibrium, out, scene=src.scene, options=options, other=other, title=title,
            banner="" if src.converged else NOT_CONVERGED,
        )  # fmt: skip
    except ValueError as e:  # e.g. an overlay of a rod of another length
        from . import UsageError

        raise UsageError(str(e)) from None
    if src.result is not None and out.resolve() == src.directory.resolve():
        record(out / RESULT, report)
    if report.unavailable:
        print(f"rodopt render: no pictures: {report.unavailable} (wrote {out / report.files[0]})", file=sys.stderr)
        return EXIT_NO_BACKEND
    if not args.quiet:
        for name in report.files:
            seconds = report.seconds.get(name)
            print(f"  wrote {out / name}" + (f"  ({seconds:.2f} s)" if seconds is not None else ""))
    return 0


def saved_hamiltonian(directory: Path) -> Equilibrium | None:
    """The Hamiltonian solution saved in a run directory, if any (``*hamiltonian*.npz``; a
    failed shooting's ``hamiltonian_last_iterate.npz`` is no solution)."""
    from ..render.sources import read_source

    found = sorted(p for p in directory.glob("*hamiltonian*.npz") if "last_iterate" not in p.name)
    return read_source(found[0]).equilibrium if found else None


def _renamed(eq, method):
    import dataclasses

    return dataclasses.replace(eq, method=method)


def _animate(args, found) -> int:
    from ..render.animation import animate
    from ..render.backend import RenderUnavailable
    from . import UsageError

    scene = next((s.scene for s in found if s.scene is not None), None)
    options = options_from(args, scene)
    first = found[0].directory or Path(".")
    default_dir = first.parent if len({s.directory for s in found}) > 1 else first
    out = _out_dir(args, default_dir)
    target = Path(args.animation) if args.animation else Path("animation.gif")
    path = target if target.is_absolute() or args.out is None and args.animation else out / target
    if not args.fps > 0:
        raise UsageError(f"--fps: expected a positive number, got {args.fps}")
    try:
        animate([s.equilibrium for s in found], path, scene=scene, options=options, fps=args.fps)
    except RenderUnavailable as e:
        print(f"rodopt render: no animation: {e}", file=sys.stderr)
        return EXIT_NO_BACKEND
    except ValueError as e:
        raise UsageError(str(e)) from None
    if not args.quiet:
        print(f"  wrote {path} ({len(found)} frames)")
    return 0
