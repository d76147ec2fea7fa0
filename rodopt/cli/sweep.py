"""rodopt sweep SCENE.yaml --param PATH --to VALUE: follow an equilibrium, label its stability."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..io.sweep import SavedSweep
    from ..continuation.sweep import SweepResult, SweepSettings
    from ..scene.schema import Scene

log = logging.getLogger("rodopt")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt sweep`` to the command line."""
    p = sub.add_parser("sweep", help="follow an equilibrium while one scalar of the scene changes (continuation)")
    p.add_argument("scene", nargs="?", help="scene YAML file (with --resume: optional, taken from the sweep)")
    p.add_argument("--param", action="append", help="key path of the scalar, e.g. ends.end.position[2] (or "
                   "sweep.param); repeat --param/--to for several sweeps, one after another or on Dask workers")
    p.add_argument("--to", type=float, action="append", help="end value (or sweep.to); one per --param")
    p.add_argument("--from", dest="start", type=float, action="append",
                   help="start value (default: the scene's value); none or one per --param")
    p.add_argument("--steps", type=int, help="number of steps over the range (default 20)")
    p.add_argument("--method", choices=["natural", "arclength"], help="natural steps, or pseudo-arclength (default)")
    p.add_argument("--max-step", type=float, help="largest step, parameter units")
    p.add_argument("--min-step", type=float, help="smallest step before the branch counts as lost")
    p.add_argument("--switch-branch", action="store_true", default=None, help="switch to the first bifurcating branch")
    p.add_argument("--no-bifurcations", action="store_true", help="do not locate changes of stability")
    p.add_argument("--out", help="output directory (default: runs/<scene>-sweep, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace the files of an earlier sweep in --out")
    p.add_argument("--resume", metavar="DIR", help="continue a sweep that stopped, from its last point")
    p.add_argument("--elements", type=int, help="override discretisation.elements")
    p.add_argument("--render", action=argparse.BooleanOptionalAction, default=None,
                   help="animate the shapes along the branch (default: the scene's render.enabled)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary, only errors")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="several sweeps: on a local Dask cluster of N workers (a sweep's own points follow one another)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="several sweeps: on a running Dask scheduler")
    p.set_defaults(handler=handle)


class ProgressBar:
    """One line on stderr, redrawn: how far the parameter has got, and the last label."""

    def __init__(self, settings, stream=None, width: int = 28):
        self.s, self.stream, self.width = settings, stream or sys.stderr, width  # sys.stderr now, not at import
        self.best = 0.0
        self.tty = self.stream.isatty()
        self.count = 0
        self.bifurcations = 0

    def __call__(self, kind, payload) -> None:
        if kind == "bifurcation":
            self.bifurcations += 1
            self._line(f"{payload['kind']} at {self.s.param} = {payload['parameter']:.8g}", newline=True)
            return
        if kind not in ("point", "resumed"):
            return
        self.count += 1
        frac = abs(payload.value - self.s.start) / self.s.span
        self.best = max(self.best, min(frac, 1.0))
        bar = "#" * int(round(self.best * self.width))
        label = "stable" if payload.result.stability.stable else f"unstable ({payload.negative})"
        text = (f"[{bar:<{self.width}}] {100 * self.best:3.0f}%  {self.s.param} = {payload.value:.6g}  {label}  "
                f"{self.count} points, {self.bifurcations} changes")
        self._line(text, newline=not self.tty and self.count % 10 == 1)

    def _line(self, text: str, newline: bool = False) -> None:
        if self.tty:
            self.stream.write("\r\033[K" + text + ("\n" if newline else ""))
        elif newline:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line on a terminal."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _one(values, i: int = 0):
    return values[i] if values else None


def _scene_and_settings(args):
    from ..io.sweep import read_sweep
    from ..continuation.sweep import SweepSettings
    from ..scene.build import build_scene
    from . import UsageError
    from .run import load_for_run

    overrides = {
        "param": _one(args.param), "to": _one(args.to), "start": _one(args.start), "steps": args.steps,
        "method": args.method, "max_step": args.max_step, "min_step": args.min_step, "switch_branch": args.switch_branch,
    }
    if args.no_bifurcations:
        overrides["detect_bifurcations"] = False
    saved = None
    if args.resume:
        saved = read_sweep(args.resume)
        scene = build_scene(saved.scene) if args.scene is None else load_for_run(args)
        stored = dict(saved.settings)
        stored.update({k: v for k, v in overrides.items() if v is not None and k != "start"})
        settings = SweepSettings(**stored)
    else:
        if args.scene is None:
            raise UsageError("a scene file is needed (or --resume DIR)")
        scene = load_for_run(args)
        settings = SweepSettings.resolve(scene, **overrides)
    if args.elements is not None and args.resume:
        raise UsageError("--elements cannot change the mesh of a sweep being resumed")
    if settings.steps < 1:
        raise UsageError(f"--steps: expected a whole number >= 1, got {settings.steps}")
    return scene, settings, saved


def handle(args: argparse.Namespace) -> int:
    """Run (or resume) a sweep into its directory, then its diagram, animation, summary and
    report; 0 when completed or closed, 3 when it lost the branch, 130 when interrupted."""
    from ..io.rundir import choose_output
    from . import UsageError

    if args.param and len(args.param) > 1:
        return _several(args)
    for name in ("to", "start"):
        if getattr(args, name) and len(getattr(args, name)) > 1:
            raise UsageError(f"--{'from' if name == 'start' else name}: given {len(getattr(args, name))} times for one --param")
    scene, settings, saved = _scene_and_settings(args)
    if args.workers is not None or args.scheduler is not None:
        log.info("one sweep: its points follow one another, so it runs in this process "
                 "(--workers and --scheduler spread several sweeps: repeat --param/--to)")
    if saved is not None:
        out = Path(args.resume)
    else:
        out = choose_output(args.out, f"{scene.name}-sweep", overwrite=args.overwrite)
    code, lines = run_sweep(scene, settings, out, saved=saved, quiet=args.quiet, render=args.render)
    if not args.quiet:
        print("\n".join(lines))
    return code


def run_sweep(scene: Scene, settings: SweepSettings, out: Path, *, saved: SavedSweep | None = None, quiet: bool = False,
              render: bool | None = None) -> tuple[int, list[str]]:
    """One sweep into ``out`` (written as it goes): (exit status, summary lines)."""
    from dataclasses import asdict

    from ..io.rundir import atomic_json
    from ..io.sweep import DIAGRAM, STATE, SweepWriter
    from ..report.sweep_diagram import diagram
    from ..continuation.summary import summary, summary_lines
    from ..summary.contact import contact_radius
    from ..continuation.sweep import Sweeper, SweepStartError
    from . import EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK

    writer = SweepWriter(out, scene.raw, settings, resume=saved is not None)
    if saved is not None and asdict(settings) != saved.settings:
        # the settings given on --resume (--to, --max-step, ...) hold for this run and the next resume
        atomic_json(out / STATE, {"scene": saved.scene, "settings": asdict(settings)})
    bar = None if quiet else ProgressBar(settings)

    def listener(kind, payload):
        if kind == "point":
            writer.point(payload)
            writer.tables(sweeper.rows, sweeper.bifurcations)
        if kind == "critical":
            writer.critical(*payload)
        if bar is not None:
            bar(kind, payload)

    sweeper = Sweeper(scene, settings, listener=listener)
    log.info("sweep of %s from %.8g to %.8g (%s, %d elements) into %s", settings.param,
             settings.start, settings.to, settings.method, scene.discretisation.elements, out)
    try:
        result = sweeper.run(saved)
    except SweepStartError as e:
        if bar is not None:
            bar.close()
        print(f"rodopt sweep: {e}", file=sys.stderr)
        return EXIT_NOT_CONVERGED, []
    if bar is not None:
        bar.close()
    writer.tables(result.rows, result.bifurcations)
    from ..constitutive import constitutive_of

    extras = {"constitutive": constitutive_of(scene.rod).describe()}
    try:
        extras["diagram"] = {"file": DIAGRAM, "response": diagram(result.rows, result.bifurcations, settings.param,
                                                                  out / DIAGRAM, response=settings.response)}
    except Exception as e:  # a plot must never lose the sweep
        extras["diagram"] = {"error": f"{type(e).__name__}: {e}"}
    enabled = render if render is not None else scene.render.enabled
    extras["animation"] = animation(result, out, scene) if enabled else {"note": "no animation (render disabled)"}
    writer.summary(summary(result, radius=contact_radius(scene.rod)[0], extras=extras))
    try:
        from ..report.sweep_report import write_sweep_report

        write_sweep_report(out)
    except Exception as e:  # noqa: BLE001 - a report must never lose the sweep
        log.warning("no report: %s: %s", type(e).__name__, e)
    lines = summary_lines(result, out, radius=contact_radius(scene.rod)[0])
    note = extras["animation"].get("note")
    if note:
        lines.append(f"  {note}")
    if result.completed:
        return EXIT_OK, lines
    return (EXIT_INTERRUPTED if result.status == "interrupted" else EXIT_NOT_CONVERGED), lines


# -- several sweeps -----------------------------------------------------------------------

SWEEPS = "sweeps.json"


def _several(args) -> int:
    """Several sweeps of one scene, each from the scene's own state along its --param: they are
    independent, so with --workers or --scheduler each runs on a worker (into a directory
    there, whose files come back here); without, one after another. OUT/<path>/ each."""
    import json

    from ..cluster import ClusterError, cluster, map_unordered
    from ..continuation.sweep import SweepSettings
    from ..io.rundir import _safe, atomic_bytes, choose_output
    from . import EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK, UsageError
    from .run import load_for_run

    if args.resume:
        raise UsageError("--resume continues one sweep: give one of the directories of a run of several sweeps")
    n = len(args.param)
    if not args.to or len(args.to) != n:
        raise UsageError(f"--to: expected one per --param ({n}), got {len(args.to or [])}")
    if args.start and len(args.start) != n:
        raise UsageError(f"--from: expected none or one per --param ({n}), got {len(args.start)}")
    if len(set(args.param)) != n:
        raise UsageError("--param: the same key path given twice")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a whole number >= 1, got {args.workers}")
    scene = load_for_run(args)
    common = {"steps": args.steps, "method": args.method, "max_step": args.max_step, "min_step": args.min_step,
              "switch_branch": args.switch_branch}
    if args.no_bifurcations:
        common["detect_bifurcations"] = False
    settings = [SweepSettings.resolve(scene, param=p, to=t, start=args.start[i] if args.start else None, **common)
                for i, (p, t) in enumerate(zip(args.param, args.to))]
    for s in settings:
        if s.steps < 1:
            raise UsageError(f"--steps: expected a whole number >= 1, got {s.steps}")
    out = choose_output(args.out, f"{scene.name}-sweeps", overwrite=args.overwrite)
    names = [_safe(s.param.replace("[", "-").replace("]", "")) for s in settings]
    out.mkdir(parents=True, exist_ok=True)
    items = [(scene.raw, s.__dict__, args.render) for s in settings]
    index = []
    codes = []
    try:
        with cluster(workers=args.workers, scheduler=args.scheduler) as client:
            if client is None:
                for s, name in zip(settings, names):
                    code, lines = run_sweep(scene, s, out / name, quiet=args.quiet, render=args.render)
                    codes.append(code)
                    index.append({"param": s.param, "from": s.start, "to": s.to, "directory": name, "exit": code})
                    if not args.quiet:
                        print("\n".join(lines))
                    if code == EXIT_INTERRUPTED:
                        break
            else:
                for i, got in map_unordered(remote_sweep, items, client=client, key="rodopt-sweep"):
                    s, name = settings[i], names[i]
                    if isinstance(got, BaseException):
                        code = EXIT_NOT_CONVERGED
                        lines = [f"sweep of {s.param}: lost on its worker: {type(got).__name__}: {got}"]
                    else:
                        code, lines, files = got
                        _unpack(out / name, files)
                        lines = [ln.replace(files.get("\0dir", b"").decode(), str(out / name)) for ln in lines]
                    codes.append(code)
                    index.append({"param": s.param, "from": s.start, "to": s.to, "directory": name, "exit": code})
                    if not args.quiet:
                        print("\n".join(lines))
    except ClusterError as e:
        raise UsageError(str(e)) from None
    except KeyboardInterrupt:
        print(f"rodopt sweep: interrupted; the sweeps that finished are in {out}", file=sys.stderr)
        codes.append(EXIT_INTERRUPTED)
    finally:
        atomic_bytes(out / SWEEPS, (json.dumps(sorted(index, key=lambda e: names.index(e["directory"])),
                                               indent=2) + "\n").encode())
    if not codes or all(c == EXIT_OK for c in codes):
        return EXIT_OK
    if any(c == EXIT_INTERRUPTED for c in codes):
        return EXIT_INTERRUPTED
    return max(c for c in codes if c != EXIT_OK)


def remote_sweep(raw: dict, settings: dict, render: bool | None) -> tuple[int, list[str], dict]:
    """One sweep on a worker, into a temporary directory there: (exit status, summary lines,
    {relative name: bytes} of every file written), so that no filesystem need be shared."""
    import shutil
    import tempfile

    from ..continuation.sweep import SweepSettings
    from ..scene.build import build_scene

    d = Path(tempfile.mkdtemp(prefix="rodopt-sweep-"))
    try:
        out = d / "sweep"
        code, lines = run_sweep(build_scene(raw), SweepSettings(**settings), out, quiet=True, render=render)
        files = {str(f.relative_to(out)): f.read_bytes() for f in out.rglob("*") if f.is_file()}
        files["\0dir"] = str(out).encode()
        return code, lines, files
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _unpack(directory: Path, files: dict) -> None:
    """A sweep's files, written into a staged directory that replaces ``directory`` in one step."""
    from ..io.rundir import staged

    with staged(directory) as stage:
        for name, data in files.items():
            if name.startswith("\0"):
                continue
            target = stage / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)


MAX_FRAMES = 40


def animation(result: SweepResult, out: Path, scene: Scene) -> dict:
    """The shapes along the branch (at most MAX_FRAMES, evenly spread), drawn by the renderer."""
    import numpy as np

    try:
        from ..render import RenderUnavailable, animate
    except ImportError:
        return {"note": "no animation: the renderer (rodopt.render) is not available in this version"}
    points = result.points
    if len(points) < 2:
        return {"note": "no animation: fewer than two points in this run"}
    pick = np.unique(np.linspace(0, len(points) - 1, min(MAX_FRAMES, len(points))).round().astype(int))
    titles = [f"{result.settings.param} = {points[i].value:.6g}, "
              + ("stable" if points[i].result.stability.stable else f"unstable ({points[i].negative})") for i in pick]
    path = out / "animation.gif"
    try:
        written = animate([points[i].result.equilibrium for i in pick], path, scene=scene, titles=titles)
    except RenderUnavailable as e:
        return {"note": f"no animation: {e}"}
    except Exception as e:  # noqa: BLE001 - a drawing must never lose the sweep
        return {"note": f"no animation: the renderer failed ({type(e).__name__}: {e})"}
    return {"file": Path(written).name, "frames": len(pick)}
