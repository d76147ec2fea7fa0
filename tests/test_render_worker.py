"""Pictures drawn by a second process (rodopt.render.worker) and on one shared canvas (issue 17).

The worker path must give the run exactly what drawing in the run's own process gives (the same
files, pixel for pixel, listed the same way); a worker that dies, hangs or fails costs the
pictures only, with one warning.
"""

import json
import logging
import sys

import numpy as np
import pytest
from conftest import cantilever
from test_render import image, scene_file

import rodopt
from rodopt.cli import main
from rodopt.render import backend as backends
from rodopt.render import worker as workers


@pytest.fixture(scope="module")
def backend():
    try:
        return backends.select_backend()
    except backends.RenderUnavailable as e:
        pytest.skip(f"no rendering here: {e}")


def test_the_worker_draws_what_the_run_draws_itself(tmp_path, backend, monkeypatch):
    submitted = []
    real_submit = workers.Worker.submit

    def spy(self, **kwargs):
        submitted.append(sorted(kwargs))
        return real_submit(self, **kwargs)

    monkeypatch.setattr(workers.Worker, "submit", spy)
    runs = {}
    for mode in ("never", "always"):
        monkeypatch.setenv("RODOPT_RENDER_WORKER", mode)
        out = tmp_path / mode
        assert main(["run", str(scene_file(tmp_path)), "--out", str(out), "--quiet"]) == 0
        runs[mode] = out
    assert len(submitted) == 1  # "always" drew in the worker, "never" here
    here, there = (json.loads((runs[m] / "result.json").read_text()) for m in ("never", "always"))
    assert there["pictures"] == here["pictures"] == ["rod_iso.png", "rod_xz.png", "rod_panel.png", "overlay_iso.png"]
    assert there["render"]["files"] == here["render"]["files"] and there["render"]["backend"] == backend.label
    for name in here["pictures"]:
        assert np.array_equal(image(runs["always"] / name), image(runs["never"] / name)), name
    # the report embeds the worker's pictures, and its own figures drawn meanwhile
    count = lambda m: (runs[m] / "report.html").read_text().count("data:image/png;base64,")  # noqa: E731
    assert count("always") == count("never") >= len(here["pictures"]) + 4


@pytest.fixture(scope="module")
def small_result():
    scene = rodopt.load_scene({**cantilever(1.0, elements=12), "render": {"size": [160, 120], "views": ["iso"]}})
    result = rodopt.solve(scene)
    assert result.converged
    return result


def stand_in(code: str) -> workers.Worker:
    """A worker process that does ``code`` instead of drawing."""
    return workers.Worker([sys.executable, "-c", code])


def test_a_worker_that_crashes_costs_the_pictures_only(tmp_path, small_result, caplog):
    from rodopt.io.rundir import write_result
    from rodopt.render.outputs import submit_render

    write_result(tmp_path, small_result)
    before = (tmp_path / "result.json").read_text()
    w = stand_in("import os, signal, sys; sys.stdin.buffer.read(); os.kill(os.getpid(), signal.SIGSEGV)")
    with caplog.at_level(logging.WARNING, logger="rodopt.render"):
        assert submit_render(tmp_path, small_result, worker=w)() == []
    assert "rendering failed, no pictures: WorkerFailed: the picture process was killed by signal 11" in caplog.text
    assert (tmp_path / "result.json").read_text() == before  # nothing listed that is not there


def test_a_worker_that_fails_or_hangs_says_so():
    w = stand_in("import pickle, sys; sys.stdin.buffer.read(); sys.stdout.buffer.write(pickle.dumps(('error', 'ValueError: bad')))")
    assert w.submit(x=1)
    with pytest.raises(workers.WorkerFailed, match="^ValueError: bad$"):
        w.result()
    w = stand_in("import sys; sys.stdin.buffer.read(); sys.exit(3)")
    assert w.submit(x=1)
    with pytest.raises(workers.WorkerFailed, match="exited with status 3"):
        w.result()
    w = stand_in("import time; time.sleep(60)")
    assert w.submit(x=np.zeros(100_000))  # more than a pipe holds: submit must not wait for the reader
    with pytest.raises(workers.WorkerFailed, match="no answer in 0.5 s"):
        w.result(timeout=0.5)
    assert w.process.returncode is not None  # killed and reaped
    with pytest.raises(workers.WorkerFailed, match="nothing was submitted"):
        stand_in("pass").result()


def test_when_a_worker_is_started(monkeypatch, caplog):
    assert workers.start({"RODOPT_RENDER_WORKER": "never"}) is None
    assert workers.start({"RODOPT_RENDER_WORKER": "always", "RODOPT_RENDER_BACKEND": "none"}) is None
    monkeypatch.setattr(workers, "free_core", lambda: False)
    with caplog.at_level(logging.WARNING, logger="rodopt.render"):
        assert workers.start({"RODOPT_RENDER_WORKER": "sometimes"}) is None  # auto, and no core is free
    assert "RODOPT_RENDER_WORKER='sometimes': expected one of auto, always, never; taken as auto" in caplog.text
    w = workers.start({"RODOPT_RENDER_WORKER": "always", "RODOPT_RENDER_BACKEND": "egl"})
    assert isinstance(w, workers.Worker)
    w.cancel()  # a run that ends before its pictures stops its worker
    assert w.process.returncode is not None


def test_pictures_on_a_shared_canvas_match_pictures_on_their_own(tmp_path, backend, small_result):
    from rodopt.render.draw import rod_picture
    from rodopt.render.overlay import overlay_picture
    from rodopt.render.views import Canvas, render_views

    eq = small_result.equilibrium
    other = rodopt.solve(small_result.scene.with_elements(30)).equilibrium
    first = rod_picture(eq, scene=small_result.scene)
    second, _ = overlay_picture(eq, other, amplify=1.0, labels=("a", "b"), scene=small_result.scene)
    size = (160, 120)
    alone = render_views(second, tmp_path, views=("iso", "xz"), size=size, panel_too=False, prefix="alone")
    canvas = Canvas(size)
    try:
        render_views(first, tmp_path, views=("iso",), size=size, panel_too=False, prefix="first", canvas=canvas)
        shared = render_views(second, tmp_path, views=("iso", "xz"), size=size, panel_too=False, prefix="shared", canvas=canvas)
        with pytest.raises(ValueError, match="canvas of"):
            render_views(second, tmp_path, views=("iso",), size=(80, 60), prefix="x", canvas=canvas)
    finally:
        canvas.close()
    for a, b in zip(alone.files, shared.files):
        assert np.array_equal(image(tmp_path / a), image(tmp_path / b)), (a, b)
