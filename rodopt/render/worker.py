"""Pictures drawn by a second process while the run does its other work (``rodopt run``).

The pictures of a run cost more in imports (pyvista and vtk, with matplotlib under them:
about a second) and in probing the OpenGL backend (a subprocess, about half a second) than
in drawing. So ``rodopt run`` starts this worker before it solves: the worker imports,
probes (``backend.select_backend``, still in a subprocess of its own, so that a crashing
driver costs nothing but the pictures) and then waits for the shapes on its stdin. Once the
run has sent them, it writes its other files and draws the report's matplotlib figures
while the worker draws the pictures into the same staging directory; then it collects the
worker's ``RenderReport`` (``render_solution``'s, unchanged) and lists the pictures.

A worker that cannot start, dies or hangs costs the pictures only: ``Worker.result`` raises
``WorkerFailed`` with one line saying why, and the run keeps everything else. A worker whose
parent goes away reads an empty stdin and exits.
"""

from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
import threading
from pathlib import Path

log = logging.getLogger("rodopt.render")

TIMEOUT = 300.0  # seconds from submit to reply: far beyond any picture, short of a hang


class WorkerFailed(RuntimeError):
    """The picture process gave no report; the message says why."""


class Worker:
    """One picture process, started ahead of need."""

    def __init__(self, command: list[str] | None = None):
        package_root = str(Path(__file__).resolve().parents[2])  # the same rodopt in the child
        path = os.environ.get("PYTHONPATH")
        env = dict(os.environ, PYTHONPATH=package_root + (os.pathsep + path if path else ""))
        self.process = subprocess.Popen(command or [sys.executable, "-m", "rodopt.render.worker"], env=env,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self._submitted = False

    def submit(self, **kwargs) -> bool:
        """Hand ``render_solution``'s arguments to the worker; False if it is gone already."""
        if self.process.poll() is not None:
            return False
        data = pickle.dumps(kwargs)
        stdin, self.process.stdin = self.process.stdin, None  # communicate() must not flush it again

        def write() -> None:
            try:
                stdin.write(data)
                stdin.close()
            except OSError:  # a broken pipe: the worker died, which result() reports
                pass

        # the worker reads only once it has imported and probed: the pipe (64 KiB) must not
        # hold this process up until then
        self._writer = threading.Thread(target=write, daemon=True)
        self._writer.start()
        self._submitted = True
        return True

    def result(self, timeout: float = TIMEOUT):
        """The worker's RenderReport, or WorkerFailed."""
        if not self._submitted:
            raise WorkerFailed("nothing was submitted to the picture process")
        try:
            stdout, stderr = self.process.communicate(timeout=timeout)
            self._writer.join()
        except subprocess.TimeoutExpired:
            self.cancel()
            raise WorkerFailed(f"the picture process gave no answer in {timeout:g} s") from None
        code = self.process.returncode
        if code != 0 or not stdout:
            last = [ln for ln in stderr.decode(errors="replace").splitlines() if ln.strip()]
            how = f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
            raise WorkerFailed(f"the picture process {how}" + (f": {last[-1].strip()}" if last else ""))
        kind, value = pickle.loads(stdout)
        if kind != "ok":
            raise WorkerFailed(value)
        return value

    def cancel(self) -> None:
        """Stop the worker (whatever it is doing) and reap it."""
        if self.process.poll() is None:
            self.process.kill()
        self.process.communicate()


MODES = ("auto", "always", "never")


def free_core() -> bool:
    """Whether a core is idle (the 1-minute load average at most the cores less one): a second
    process helps only then; on a loaded machine it slows the run (measured 1.2x)."""
    try:
        return os.getloadavg()[0] <= (os.cpu_count() or 1) - 1
    except OSError:  # no load average here
        return False


def start(environ=os.environ) -> Worker | None:
    """A worker, when ``RODOPT_RENDER_WORKER`` (auto, always, never; default auto: where a core
    is free) asks for one, unless rendering is switched off here (RODOPT_RENDER_BACKEND=none or
    a bad value: the run then says so itself) or no process can be started."""
    from .backend import RenderUnavailable, candidates

    mode = environ.get("RODOPT_RENDER_WORKER", "auto").strip().lower() or "auto"
    if mode not in MODES:
        log.warning("RODOPT_RENDER_WORKER=%r: expected one of %s; taken as auto", mode, ", ".join(MODES))
        mode = "auto"
    if mode == "never" or (mode == "auto" and not free_core()):
        return None
    try:
        if not candidates(environ):
            return None
        return Worker()
    except (RenderUnavailable, OSError):
        return None


def main() -> int:
    reply = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever vtk or pyvista print goes to stderr, not into the reply
    from .backend import RenderUnavailable, select_backend
    from .outputs import render_solution

    try:  # the slow part, done while the run solves
        select_backend()
        from matplotlib.colors import to_rgb  # noqa: F401  (the canvas's ink)

        from .draw import pyvista

        pyvista().Plotter  # noqa: B018  (pyvista imports its plotting modules on first access)
    except RenderUnavailable:
        pass  # render_solution reports it
    data = sys.stdin.buffer.read()
    if not data:  # the run ended without pictures
        return 0
    try:
        out = ("ok", render_solution(**pickle.loads(data)))
    except Exception as e:  # noqa: BLE001  (handed to the run, which warns and keeps its files)
        out = ("error", f"{type(e).__name__}: {e}")
    reply.write(pickle.dumps(out))
    reply.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
