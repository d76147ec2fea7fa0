"""rodopt fit SCENE --data DATA --free PATH [--free PATH ...] --out DIR: fit numbers of a scene to data."""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from pathlib import Path

    from ..fitting.leastsq import FitResult

log = logging.getLogger("rodopt")

EXIT_UNIDENTIFIABLE = 6
FIT_JSON, FITTED_YAML, SOLUTION, INITIAL = "fit.json", "fitted.yaml", "solution.npz", "initial.npz"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rodopt fit`` to the command line."""
    p = sub.add_parser("fit", help="fit numbers of a scene (stiffnesses, loads, intrinsic strains, ...) to measured "
                                   "points and end quantities")
    p.add_argument("scene", help="scene YAML file (its numbers are the start of the fit)")
    p.add_argument("--data", required=True, help="points (CSV: s, x, y, z or x, y, z) or a YAML with points, end "
                                                 "quantities and weights")
    p.add_argument("--free", action="append", required=True, metavar="PATH",
                   help="a number to fit by its key path (repeat for more); a table path frees its values at every "
                        "breakpoint, [*] ranges over an index")
    p.add_argument("--bounds", action="append", default=[], metavar="PATH=LO:HI",
                   help="bounds on a free number (either side may be empty)")
    p.add_argument("--smooth", type=float, default=0.0, metavar="WEIGHT",
                   help="weight of the smoothness of freed tables (sum of int (dv/ds)^2 ds)")
    p.add_argument("--max-iterations", type=int, default=50)
    p.add_argument("--no-check", action="store_true", help="skip the stability label and the Hamiltonian cross-check "
                                                           "of the fitted equilibrium")
    p.add_argument("--out", help="output directory (default: runs/<scene>-fit, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace the files of an earlier fit in --out")
    p.add_argument("--elements", type=int, help="override discretisation.elements")
    p.add_argument("--quiet", action="store_true", help="no progress or summary, only errors")
    p.set_defaults(handler=handle)


def parse_bounds(items: list[str]) -> dict:
    """{path: (low, high)} of ``--bounds PATH=LO:HI`` items (either side may be empty: None);
    UsageError naming the item otherwise."""
    from . import UsageError

    out = {}
    for item in items:
        path, eq, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        if not eq or not colon or not path.strip():
            raise UsageError(f"--bounds {item!r}: expected PATH=LO:HI (e.g. rod.stiffness[1]=0.5:2, a side may be empty)")
        try:
            pair = tuple(None if not v.strip() else float(v) for v in (lo, hi))
        except ValueError:
            raise UsageError(f"--bounds {item!r}: LO and HI must be numbers") from None
        if any(v is not None and not math.isfinite(v) for v in pair):
            raise UsageError(f"--bounds {item!r}: LO and HI must be finite numbers (leave a side empty for none)")
        if path.strip() in out:
            raise UsageError(f"--bounds: {path.strip()} is bounded twice")
        out[path.strip()] = pair
    return out


def fitted_yaml(fit: FitResult, scene_source: str, data_source: str) -> str:
    """The fitted scene as YAML, with a header saying where its numbers came from."""
    import io

    from ruamel.yaml import YAML

    raw = fit.scene.raw
    buf = io.StringIO()
    yaml = YAML()
    yaml.default_flow_style = None
    yaml.dump(raw, buf)
    head = [f"# Fitted by rodopt fit from {scene_source} and {data_source} ({fit.status}):"]
    for p, v in fit.parameters.items():
        se = fit.standard_errors.get(p)
        head.append(f"#   {p} = {v!r}" + (f" +- {se:.3g}" if se is not None else " (standard error unbounded)"))
    return "\n".join(head) + "\n" + buf.getvalue()


def summary(fit: FitResult, out: Path | None) -> list[str]:
    """The lines ``rodopt fit`` prints: the status, each fitted number with its standard error
    and start value, the residual, and what was written."""
    lines = [f"{fit.status.upper()}: {fit.message}" if fit.status != "converged" else f"fit converged: {fit.message}"]
    for p, v in fit.parameters.items():
        se = fit.standard_errors.get(p)
        lines.append(f"  {p} = {v:.10g}" + (f" +- {se:.3g}" if se is not None else "  (unbounded: not determined)")
                     + f"   (scene: {fit.initial[p]:.6g})")
    if fit.residual_rms is not None:
        lines.append(f"  residual rms {fit.residual_rms:.4g}, {fit.iterations} iterations, {fit.seconds:.2f} s")
    if out is not None:
        lines.append(f"  wrote {out} (fit.json, fitted.yaml, report: {out}/report.html)")
    return lines


def handle(args: argparse.Namespace) -> int:
    """Fit the scene's free numbers to the data and write the fit directory; 0 when converged,
    3 when not, 6 when the data cannot tell the free numbers apart."""
    from ..fitting import CONVERGED, UNIDENTIFIABLE, fit
    from ..io.rundir import choose_output, staged, write_arrays, write_json
    from ..report.fit_report import write_fit_report
    from . import EXIT_NOT_CONVERGED, EXIT_OK, UsageError
    from .run import load_for_run

    if args.max_iterations < 1:
        raise UsageError(f"--max-iterations: expected a whole number >= 1, got {args.max_iterations}")
    scene = load_for_run(args)
    bounds = parse_bounds(args.bounds)
    out = choose_output(args.out if args.out is not None else None, f"{scene.name}-fit", overwrite=args.overwrite)
    t0 = time.perf_counter()
    result = fit(scene, args.data, args.free, bounds=bounds, smooth=args.smooth, max_iterations=args.max_iterations,
                 check=not args.no_check, keys=("--free", "--bounds", "--data", "--smooth"))
    with staged(out) as stage:
        record = {**result.to_dict(), "scene": scene.name}
        write_json(stage / FIT_JSON, record)
        if result.scene is not None:
            (stage / FITTED_YAML).write_text(fitted_yaml(result, args.scene, args.data))
        if result.result is not None:
            write_arrays(stage / SOLUTION, result.result.equilibrium.arrays())
        if result.initial_result is not None and result.initial_result.converged:
            write_arrays(stage / INITIAL, result.initial_result.equilibrium.arrays())
        write_fit_report(stage)
    log.info("done in %.2f s", time.perf_counter() - t0)
    if not args.quiet:
        print("\n".join(summary(result, out)))
    if result.status == CONVERGED:
        return EXIT_OK
    return EXIT_UNIDENTIFIABLE if result.status == UNIDENTIFIABLE else EXIT_NOT_CONVERGED
