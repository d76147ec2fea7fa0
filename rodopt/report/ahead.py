"""The run report's plots drawn by a second process while the run draws its pictures.

``rodopt run`` spends about as long on the report's matplotlib plots as on the pictures, one
after the other on one core. The plots need nothing but numpy arrays and ``plots.py`` (which
imports only numpy and matplotlib), so a plain interpreter draws them from a pickle of their
arguments without importing rodopt (nor CasADi or pyvista), on the second core, while this
process imports vtk and renders. ``rodopt run`` starts the child as the command starts
(``PlotsAhead()``, before the scene is read): its imports of numpy and matplotlib, most of its
time, run beside the solve, and it is handed the calls (``send``) once the solution is on disk
(started after the solve, as before, the run waited ~0.5 s for it at load ~1); ``rodopt run``
stops it on every way out (bad input, an interrupt, an error). Whatever goes wrong there (no
interpreter, a crash, a timeout, a wrong answer) the plots are drawn here instead: the report is
the same either way.

A second process only helps where a core is idle: on a busy machine it competes for the
cores and repeats its imports. Measured on the 2-core machine (interleaved, medians of 5):
busy (load 4-9), 1.05x and 1.10x the wall time of drawing the plots here; idle (load 1.4 and
falling), 0.80x (2.20 s against 2.74 s for the whole `rodopt run`); the child started with the
command, 0.74x at load 2.4-2.7 with nothing else runnable (1.88 s against 2.53 s), about 1.05x
with one other process running. So the default, ``auto`` (also when unset), uses it where a
core is free: nothing else runnable now (/proc/loadavg) and the minute's load average at most
two per core (the runs before this one count in it: see ``second_process``), or
``rodopt.threads.spare_core`` (``os.getloadavg()[0] <= cores - 1`` where the runnable count is
unknown); ``RODOPT_PLOTS_PROCESS=1`` always, ``0`` never; ``scripts/bench_render.py --peer`` measures both.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from .. import threads
from . import plots
from .run_report import draw

if TYPE_CHECKING:
    from collections.abc import Mapping

log = logging.getLogger("rodopt.report")

TIMEOUT = 120.0
LOAD_PER_CORE = 2.0  # the minute's load average per core up to which a core with nothing runnable counts as free

# Loads plots.py by its path, so that the child imports numpy and matplotlib only; it imports
# them as soon as it starts (most of its time), then waits for the path of its input on stdin.
CHILD = r"""
import importlib.util, json, pickle, sys
spec = importlib.util.spec_from_file_location("rodopt_report_plots", sys.argv[1])
plots = importlib.util.module_from_spec(spec)
spec.loader.exec_module(plots)
import matplotlib.backends.backend_agg, matplotlib.figure, matplotlib.ticker
name = sys.stdin.readline().strip()
if name:
    with open(name, "rb") as f:
        calls = pickle.load(f)
    json.dump([getattr(plots, name)(*args) for name, args in calls], sys.stdout)
"""


def plots_process_setting(environ: Mapping[str, str] = os.environ) -> str:
    """RODOPT_PLOTS_PROCESS as ``1``, ``0`` or ``auto`` (rodopt.scene.errors.switch_setting: any
    other value is bad input). ``rodopt run`` asks before any solve."""
    from ..scene.errors import switch_setting

    return switch_setting("RODOPT_PLOTS_PROCESS", environ)


def second_process(environ: Mapping[str, str] = os.environ) -> bool:
    """Whether to draw the plots in a second process (see the module's docstring)."""
    chosen = plots_process_setting(environ)
    if chosen != "auto":
        return chosen == "1"
    # The child starts with the command, before this run has loaded a core, and the minute's load
    # average still counts the runs before it: runs one after another keep it at 2.3-2.7 on two
    # cores while nothing else runs (where the child took a run from 2.53 to 1.88 s, medians of 7).
    # So with nothing else runnable now, a core is free up to a load of LOAD_PER_CORE per core.
    return threads.spare_core(load_per_core=LOAD_PER_CORE)


class PlotsAhead:
    """The figure calls of a report (``run_report.figure_calls``), drawn by a child process;
    ``drawn()`` waits for it and returns the entries for ``run_report.build``.

    ``PlotsAhead()`` starts the child at once (where a second process is used, see
    ``second_process``): it imports numpy and matplotlib while this process solves, and draws
    when ``send(calls)`` hands it the calls. ``PlotsAhead(calls)`` starts and sends in one go."""

    def __init__(self, calls: list[tuple] | None = None):
        self.calls: list[tuple] | None = None
        self.figures: list[tuple] = []
        self.process: subprocess.Popen | None = None
        self.path: Path | None = None
        if second_process():
            try:
                env = dict(os.environ, MPLBACKEND="Agg")
                self.process = subprocess.Popen([sys.executable, "-c", CHILD, plots.__file__], env=env, stdin=subprocess.PIPE,
                                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
            except OSError as e:
                log.debug("report plots drawn in this process: %s", e)
        if calls is not None:
            self.send(calls)

    def send(self, calls: list[tuple]) -> None:
        """Hand the child its figure calls (a pickle in a temporary file, its path on the child's
        stdin: a path never fills the pipe while the child is still importing)."""
        self.calls = calls
        self.figures = [(c[2], c[3]) for c in calls if c[0] == "figure"]
        if self.process is None:
            return
        if not self.figures:
            self.close()
            return
        try:
            fd, name = tempfile.mkstemp(prefix="rodopt-plots-", suffix=".pickle")
            self.path = Path(name)
            with os.fdopen(fd, "wb") as f:
                pickle.dump(self.figures, f, protocol=pickle.HIGHEST_PROTOCOL)
            self.process.stdin.write(name.encode() + b"\n")
            self.process.stdin.flush()
        except (OSError, pickle.PicklingError) as e:  # a child already dead: a broken pipe
            log.debug("report plots drawn in this process: %s", e)
            self.close()

    def _clean(self) -> None:
        if self.path is not None:
            self.path.unlink(missing_ok=True)
            self.path = None

    def _from_child(self) -> list[str] | None:
        if self.process is None or self.process.returncode is not None or self.path is None:
            return None  # none started, closed, or never sent its calls
        try:
            out, err = self.process.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.communicate()
            log.debug("report plots: the child timed out after %g s", TIMEOUT)
            return None
        finally:
            self._clean()
        if self.process.returncode != 0:
            last = err.decode(errors="replace").strip().splitlines()[-1:] or [f"exit status {self.process.returncode}"]
            log.debug("report plots: the child failed (%s)", last[0])
            return None
        try:
            pngs = json.loads(out)
        except ValueError:
            pngs = None
        if not isinstance(pngs, list) or len(pngs) != len(self.figures) or not all(isinstance(p, str) for p in pngs):
            log.debug("report plots: the child printed no list of %d PNGs", len(self.figures))
            return None
        return pngs

    def close(self) -> None:
        """Stop the child and remove its input, where the run ends without its report."""
        if self.process is not None:
            if self.process.poll() is None:
                self.process.kill()
            # also where its exit status was collected already (a wait or poll elsewhere): its pipes
            # are closed only here; a second communicate() returns at once
            self.process.communicate()
        self._clean()

    def drawn(self) -> list[tuple]:
        """The report's figure entries, from the child, or drawn here where it failed."""
        pngs = self._from_child()
        if pngs is None:
            return draw(self.calls)
        it = iter(pngs)
        return [(c[0], c[1], next(it)) if c[0] == "figure" else c for c in self.calls]


def plots_ahead(directory: str | os.PathLike, ahead: PlotsAhead | None = None) -> PlotsAhead:
    """Start drawing the report plots of the run in ``directory`` (its solution.npz and
    hamiltonian.npz written) in a second process, or hand them to ``ahead``, a child started
    earlier (``PlotsAhead()``); pass ``.drawn()`` to write_report."""
    from .data import read_run
    from .run_report import figure_calls

    calls = figure_calls(read_run(Path(directory)))
    if ahead is None:
        return PlotsAhead(calls)
    ahead.send(calls)
    return ahead
