"""The run report's plots drawn by a second process (rodopt.report.ahead): the same figures as
drawn in this process, this process's drawing where the child fails, and when it is used."""

import base64
import io

import numpy as np
import pytest

from rodopt import threads
from rodopt.cli import main
from rodopt.report import ahead
from rodopt.report.data import read_run
from rodopt.report.run_report import draw, figure_calls

SCENE = """rod: {length: 1.0, stiffness: [1.0, 1.0, 1.0]}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [2.0, 0, 0]}
discretisation: {elements: 30}
render: {enabled: false}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    base = tmp_path_factory.mktemp("ahead")
    (base / "tip.yaml").write_text(SCENE)
    assert main(["run", str(base / "tip.yaml"), "--out", str(base / "run"), "--quiet"]) == 0
    return base / "run"


def pixels(png: str) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(png))))


def same(a: list[tuple], b: list[tuple]) -> bool:
    if [e[:2] for e in a] != [e[:2] for e in b]:
        return False
    return all(x[0] == "heading" or np.array_equal(pixels(x[2]), pixels(y[2])) for x, y in zip(a, b))


def test_the_second_process_draws_the_figures_this_process_would(run_dir, monkeypatch):
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    calls = figure_calls(read_run(run_dir))
    assert sum(c[0] == "figure" for c in calls) >= 5  # shape, strains, moments, differences, balance, drifts
    pending = ahead.PlotsAhead(calls)
    assert pending.process is not None
    got = pending.drawn()
    assert pending.process.returncode == 0 and pending.path is None  # the child drew them; its input is gone
    here = draw(calls)
    assert same(got, here)
    assert not same(got, here[:1] + here[2:3] + here[1:2] + here[3:])  # the comparison sees two plots swapped


@pytest.mark.parametrize("child", ["import sys; sys.exit(3)", "print('[]')", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"])
def test_a_child_that_fails_leaves_the_drawing_to_this_process(run_dir, monkeypatch, child):
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    monkeypatch.setattr(ahead, "CHILD", child)
    calls = figure_calls(read_run(run_dir))
    pending = ahead.PlotsAhead(calls)
    assert pending._from_child() is None  # noticed: exit status, a wrong count, a crash
    assert same(ahead.PlotsAhead(calls).drawn(), draw(calls))


def test_the_second_process_is_used_when_asked_or_by_load(monkeypatch):
    monkeypatch.setattr(ahead.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setattr(threads, "runnable_others", lambda: None)  # the load average alone
    for load, expected in ((0.4, True), (1.0, True), (1.6, False), (9.0, False)):
        monkeypatch.setattr(ahead.os, "getloadavg", lambda load=load: (load, load, load))
        assert ahead.second_process({"RODOPT_PLOTS_PROCESS": "auto"}) is expected, load
    # with the runnable count: a free core now, unless the load is sustained above two per core (the
    # runs before this one count in the minute's average)
    for others, load, expected in ((0, 1.6, True), (0, 2.0, True), (1, 0.4, False), (0, 2.5, True), (0, 4.0, True),
                                   (0, 4.5, False), (1, 2.5, False), (3, 9.0, False)):
        monkeypatch.setattr(threads, "runnable_others", lambda others=others: others)
        monkeypatch.setattr(ahead.os, "getloadavg", lambda load=load: (load, load, load))
        assert ahead.second_process({"RODOPT_PLOTS_PROCESS": "auto"}) is expected, (others, load)
    assert ahead.second_process({"RODOPT_PLOTS_PROCESS": "1"}) is True
    monkeypatch.setattr(threads, "runnable_others", lambda: 0)
    monkeypatch.setattr(ahead.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert ahead.second_process({"RODOPT_PLOTS_PROCESS": "0"}) is False
    assert ahead.second_process({}) is True  # unset is auto: a free core here
    monkeypatch.setattr(threads, "runnable_others", lambda: 1)
    assert ahead.second_process({}) is False  # and none where the other core is busy
    monkeypatch.setattr(ahead.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    monkeypatch.setattr(threads, "runnable_others", lambda: 0)
    assert ahead.second_process({"RODOPT_PLOTS_PROCESS": "auto"}) is False  # one core: nothing to overlap


def test_a_run_that_stops_before_its_report_leaves_no_child(run_dir, monkeypatch):
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    monkeypatch.setattr(ahead, "CHILD", "import time; time.sleep(60)")
    pending = ahead.PlotsAhead(figure_calls(read_run(run_dir)))
    path = pending.path
    assert pending.process is not None and path is not None and path.exists()
    pending.close()
    assert pending.process.returncode is not None and not path.exists()


@pytest.mark.parametrize("value", ["yes", "true", "2"])
def test_a_bad_plots_process_value_is_refused_before_any_solve(monkeypatch, tmp_path, capsys, value):
    """Before, any value but 1 and auto meant never, silently: now one line naming the variable,
    exit status 2, no solve and nothing written."""
    import rodopt.run

    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", value)
    monkeypatch.setattr(rodopt.run, "_planar", lambda *a: pytest.fail("solved"))
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--no-render"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].count("RODOPT_PLOTS_PROCESS") == 1 and "not one of 1, 0, auto" in err[0], err
    assert not (tmp_path / "runs").exists()
    with pytest.raises(Exception, match="RODOPT_PLOTS_PROCESS"):
        ahead.second_process({"RODOPT_PLOTS_PROCESS": value})


def embedded_pngs(html: str) -> list[np.ndarray]:
    import re

    return [pixels(b) for b in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", html)]


@pytest.fixture
def started(monkeypatch):
    """Every PlotsAhead made in the test, with whether its child was alive when the solve began."""
    import rodopt.run

    made, at_solve = [], []

    class Recorded(ahead.PlotsAhead):
        def __init__(self, *a, **k):
            made.append(self)
            super().__init__(*a, **k)

    real = rodopt.run.solve

    def solve(*a, **k):
        at_solve.append([p.process is not None and p.process.poll() is None for p in made])
        return real(*a, **k)

    monkeypatch.setattr(ahead, "PlotsAhead", Recorded)
    monkeypatch.setattr(rodopt.run, "solve", solve)
    return made, at_solve


def test_rodopt_run_starts_the_plots_child_before_the_solve_and_reports_the_same(run_dir, tmp_path, monkeypatch, started):
    made, at_solve = started
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    assert main(["run", str(run_dir.parent / "tip.yaml"), "--out", str(tmp_path / "child"), "--quiet"]) == 0
    assert len(made) == 1 and at_solve == [[True]]  # importing matplotlib while this process solved
    assert made[0].process.returncode == 0 and made[0].path is None  # it drew the plots; its input is gone
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "0")
    assert main(["run", str(run_dir.parent / "tip.yaml"), "--out", str(tmp_path / "here"), "--quiet"]) == 0
    assert [p.process is not None for p in made] == [True, False, False]  # none started for 0 (early or late)
    here = embedded_pngs((tmp_path / "here" / "report.html").read_text())
    got = embedded_pngs((tmp_path / "child" / "report.html").read_text())
    assert len(got) == len(here) >= 5 and all(np.array_equal(a, b) for a, b in zip(got, here))


def test_bad_input_or_no_render_leaves_no_plots_child(tmp_path, monkeypatch, capsys, started):
    made, _ = started
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    assert main(["run", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "r")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert len(made) == 1 and made[0].process.returncode is not None  # started, then stopped
    assert not (tmp_path / "r").exists()
    (tmp_path / "tip.yaml").write_text(SCENE)
    assert main(["run", str(tmp_path / "tip.yaml"), "--out", str(tmp_path / "r"), "--quiet", "--no-render"]) == 0
    assert sum(p.process is not None for p in made) == 1  # --no-render draws no plots: no child


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError])
def test_a_report_that_fails_stops_the_child_started_at_its_report(tmp_path, monkeypatch, capsys, started, stop):
    """Where no child was started with the command (no core free then), write_artifacts starts one
    for the report; handle() stops only its own, so a report interrupted or failing before it reads
    the child's plots must stop that one itself: no child left drawing, no pickle left in /tmp."""
    import rodopt.cli.run
    import rodopt.report.write

    made, _ = started
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    monkeypatch.setattr(ahead, "CHILD", "import time; time.sleep(60)")
    monkeypatch.setattr(rodopt.cli.run, "plots_child", lambda args: None)  # none free as the command started

    def read_run(*a, **k):  # the report's own reading of the run, before it asks for the plots
        raise stop("the report stopped")

    monkeypatch.setattr(rodopt.report.write, "read_run", read_run)
    (tmp_path / "tip.yaml").write_text(SCENE)
    try:
        assert main(["run", str(tmp_path / "tip.yaml"), "--out", str(tmp_path / "r"), "--quiet"]) in (1, 130)
        assert len(made) == 1 and made[0].process is not None
        assert made[0].process.returncode is not None and made[0].path is None  # stopped, its input removed
    finally:
        for p in made:
            if p.process is not None and p.process.poll() is None:
                p.process.kill()
                p.process.wait()
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("stop, status", [(KeyboardInterrupt, 130), (RuntimeError, 1)])
def test_a_solve_interrupted_or_failing_leaves_no_plots_child(tmp_path, monkeypatch, capsys, started, stop, status):
    """The child started with the command is stopped and reaped where the solve is interrupted
    (exit 130) or fails (exit 1): no process left, no pickle, nothing written."""
    import rodopt.run

    made, _ = started
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")

    def solve(*a, **k):
        assert made and made[0].process.poll() is None  # the child is waiting for its calls
        raise stop("stopped in the solve")

    monkeypatch.setattr(rodopt.run, "solve", solve)
    (tmp_path / "tip.yaml").write_text(SCENE)
    assert main(["run", str(tmp_path / "tip.yaml"), "--out", str(tmp_path / "r"), "--quiet"]) == status
    assert len(made) == 1 and made[0].process.returncode is not None and made[0].path is None
    assert made[0].process.stdin.closed and made[0].process.stdout.closed  # its pipes closed too
    assert not (tmp_path / "r").exists()


def test_close_closes_the_pipes_of_a_child_whose_exit_was_collected_elsewhere(monkeypatch):
    """A child that died before its calls, reaped by a wait or poll outside PlotsAhead (a caller's,
    a test's): close() still closes its three pipes (before, it skipped a child with a returncode)."""
    monkeypatch.setenv("RODOPT_PLOTS_PROCESS", "1")
    monkeypatch.setattr(ahead, "CHILD", "import sys; sys.exit(3)")
    dead = ahead.PlotsAhead()
    dead.process.wait()
    dead.close()
    assert dead.process.stdin.closed and dead.process.stdout.closed and dead.process.stderr.closed
    dead.close()  # twice: nothing more to do
