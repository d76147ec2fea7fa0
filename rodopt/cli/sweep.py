"""rodopt sweep SCENE.yaml --param PATH --to VALUE: follow an equilibrium, label its stability."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

log = logging.getLogger("rodopt")


def register(sub) -> None:
    p = sub.add_parser("sweep", help="follow an equilibrium while one scalar of the scene changes (continuation)")
    p.add_argument("scene", nargs="?", help="scene YAML file (with --resume: optional, taken from the sweep)")
    p.add_argument("--param", help="key path of the scalar, e.g. ends.end.position[2] (or sweep.param)")
    p.add_argument("--to", type=float, help="end value (or sweep.to)")
    p.add_argument("--from", dest="start", type=float, help="start value (default: the scene's value)")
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
    p.set_defaults(handler=handle)


class ProgressBar:
    """One line on stderr, redrawn: how far the parameter has got, and the last label."""

    def __init__(self, settings, stream=sys.stderr, width: int = 28):
        self.s, self.stream, self.width = settings, stream, width
        self.best = 0.0
        self.tty = stream.isatty()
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
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _scene_and_settings(args):
    from ..io.sweep import read_sweep
    from ..continuation.sweep import SweepSettings
    from ..scene.build import build_scene
    from . import UsageError
    from .run import load_for_run

    overrides = {
        "param": args.param, "to": args.to, "start": args.start, "steps": args.steps, "method": args.method,
        "max_step": args.max_step, "min_step": args.min_step, "switch_branch": args.switch_branch,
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


def handle(args) -> int:
    from dataclasses import asdict

    from ..io.sweep import DIAGRAM, STATE, SweepWriter, atomic_json
    from ..report.sweep_diagram import diagram
    from ..continuation.summary import summary, summary_lines
    from ..continuation.sweep import Sweeper, SweepStartError
    from ..io.rundir import choose_output
    from . import EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK

    scene, settings, saved = _scene_and_settings(args)
    if saved is not None:
        out = Path(args.resume)
    else:
        out = choose_output(args.out, f"{scene.name}-sweep", overwrite=args.overwrite)
    writer = SweepWriter(out, scene.raw, settings, resume=saved is not None)
    if saved is not None and asdict(settings) != saved.settings:
        # the settings given on --resume (--to, --max-step, ...) hold for this run and the next resume
        atomic_json(out / STATE, {"scene": saved.scene, "settings": asdict(settings)})
    bar = None if args.quiet else ProgressBar(settings)

    def listener(kind, payload):
        if kind == "point":
            writer.point(payload)
            writer.tables(sweeper.rows, sweeper.bifurcations)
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
        return EXIT_NOT_CONVERGED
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
    enabled = args.render if args.render is not None else scene.render.enabled
    extras["animation"] = animation(result, out, scene) if enabled else {"note": "no animation (render disabled)"}
    writer.summary(summary(result, extras=extras))
    try:
        from ..report.sweep_report import write_sweep_report

        write_sweep_report(out)
    except Exception as e:  # noqa: BLE001 - a report must never lose the sweep
        log.warning("no report: %s: %s", type(e).__name__, e)
    if not args.quiet:
        print("\n".join(summary_lines(result, out)))
        note = extras["animation"].get("note")
        if note:
            print(f"  {note}")
    if result.completed:
        return EXIT_OK
    return EXIT_INTERRUPTED if result.status == "interrupted" else EXIT_NOT_CONVERGED


MAX_FRAMES = 40


def animation(result, out, scene) -> dict:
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
