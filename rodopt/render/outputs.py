"""What rendering writes into a run directory, and how result.json records it.

``pictures`` in result.json lists the PNG files (relative to the run directory) for the
report to embed; ``render`` says which backend drew them, how long each took, or why none
were drawn. rod.vtp needs no OpenGL and is written even where no backend works.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ..equilibrium import Equilibrium
from ..io.rundir import RESULT, atomic_json
from .vtp import NAME as VTP, write_vtp

if TYPE_CHECKING:
    from ..result import Result
    from ..scene.schema import Render, Scene

log = logging.getLogger("rodopt.render")

NOT_CONVERGED = "NOT CONVERGED: the last iterate, not a solution"


@dataclass
class RenderReport:
    """What a render wrote: the pictures (for result.json's ``pictures``), every file (rod.vtp
    too), the backend, seconds per file, why nothing was drawn where no backend works, and the
    overlay's figures."""
    pictures: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)  # pictures and rod.vtp
    backend: str | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    unavailable: str | None = None  # why nothing was drawn
    overlay: dict | None = None
    probe: str | None = None  # "probed" in this process, or "remembered" from an earlier probe here

    def to_dict(self) -> dict:
        """The ``render`` section of result.json."""
        out = {"status": "unavailable" if self.unavailable else "rendered", "backend": self.backend, "files": self.files}
        if self.unavailable:
            out["message"] = self.unavailable
        if self.probe:
            out["probe"] = self.probe
        out["seconds"] = {k: round(v, 4) for k, v in self.seconds.items()}
        if self.overlay:
            out["overlay"] = self.overlay
        return out


def other_shape(result: Result) -> Equilibrium | None:
    """The Hamiltonian solution of a result, when one was computed (issue 3)."""
    section = getattr(result, "sections", {}).get("hamiltonian")
    if getattr(section, "converged", True) is False:  # a failed shooting's last iterate is no solution
        return None
    for candidate in (section, getattr(section, "equilibrium", None)):
        if isinstance(candidate, Equilibrium) and candidate.s is not None:
            return candidate
    return None


def render_solution(
    eq: Equilibrium, directory: str | Path, *, scene: Scene | None = None, options: Render | None = None, other: Equilibrium | None = None, title: str = "", banner: str = ""
) -> RenderReport:
    """rod.vtp, rod_<view>.png and rod_panel.png of ``eq`` in ``directory`` (and overlay_iso.png
    with ``other`` drawn over it). Raises nothing when no backend works: the report says why."""
    from ..scene.schema import Render
    from .backend import RenderUnavailable, forget, select_backend
    from .draw import rod_picture
    from .overlay import overlay_picture
    from .views import Canvas, render_views

    options = options or (scene.render if scene is not None else Render())
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    report = RenderReport()
    t = time.perf_counter()
    write_vtp(eq, directory / VTP)
    report.files.append(VTP)
    report.seconds[VTP] = time.perf_counter() - t
    try:
        backend = select_backend()
    except RenderUnavailable as e:
        report.unavailable = str(e)
        return report
    report.backend = backend.label
    report.probe = "remembered" if backend.remembered else "probed"
    report.seconds["probe"] = backend.probe_seconds
    common = dict(size=options.size, background=options.background, title=title, banner=banner)
    picture = rod_picture(eq, scene=scene, field_name=options.field, colormap=options.colormap, radius=options.radius,
                          exaggerate=options.exaggerate)
    canvas = None
    try:
        canvas = Canvas(options.size, options.background)  # one window and OpenGL context for every view
        done = render_views(picture, directory, views=options.views, panel_too=options.panel, prefix="rod", canvas=canvas,
                            **common)
        if other is not None:
            labels = (eq.method, other.method)
            pic, diff = overlay_picture(eq, other, amplify=options.amplify, labels=labels, scene=scene, radius=options.radius)
            more = render_views(pic, directory, views=("iso",), panel_too=False, prefix="overlay", canvas=canvas, **common)
            done.files += more.files
            done.seconds.update(more.seconds)
            report.overlay = {"of": list(labels), "max_distance": diff.max_distance, "amplify": diff.amplify}
    except Exception:
        if backend.remembered:  # the machine changed under a remembered verdict: probe again next time
            forget()
        raise
    finally:
        if canvas is not None:
            canvas.close()
    report.pictures = list(done.files)
    report.files += done.files
    report.seconds.update(done.seconds)
    return report


def record(result_json: Path, report: RenderReport) -> None:
    """Add ``pictures`` and ``render`` to an existing result.json, replacing it in one step."""
    data = json.loads(result_json.read_text())
    for stale in set(data.get("pictures") or []) - set(report.pictures):
        (result_json.parent / stale).unlink(missing_ok=True)  # drawn by an earlier render, now replaced
    data["pictures"] = report.pictures
    data["render"] = report.to_dict()
    atomic_json(result_json, data)


def render_run(stage: Path, result: Result, *, enabled: bool | None = None) -> list[str]:
    """The hook of ``rodopt run``: render into the staging directory and rewrite result.json
    with the pictures. Whatever goes wrong here, the run's own files stay and are kept."""
    scene = result.scene
    if not (scene.render.enabled if enabled is None else enabled):
        return []
    banner = "" if result.converged else NOT_CONVERGED
    try:
        report = render_solution(result.equilibrium, stage, scene=scene, other=other_shape(result), title=scene.name, banner=banner)
    except Exception as e:  # noqa: BLE001  (pictures are an extra: never lose a solve to them)
        log.warning("rendering failed, no pictures: %s: %s", type(e).__name__, e)
        return []
    if report.unavailable:
        log.warning("no pictures: %s", report.unavailable)
    else:
        total = sum(v for k, v in report.seconds.items() if k.endswith(".png"))
        n = len(report.pictures)
        log.info("rendered %d picture%s with %s in %.2f s", n, "" if n == 1 else "s", report.backend, total)
    result.sections["pictures"] = report.pictures
    result.sections["render"] = report.to_dict()
    record(stage / RESULT, report)  # the two keys into the result.json just written, not the whole result again
    return report.files
