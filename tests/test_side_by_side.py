"""The stability label beside the Hamiltonian cross-check (rodopt.run.side_by_side): the same
result as one after the other, a failure of the label still raised, and the choice by
RODOPT_SIDE_BY_SIDE, the mesh and a free core."""

import json
import threading

import pytest
from conftest import clamped_clamped

import rodopt
import rodopt.run as run
from rodopt.scene import build_scene
from rodopt.variational.sequenced import SEQUENCE_FROM

# the fewest elements side by side (its label's problem is the numpy one: no CasADi in its thread)
FEWEST = SEQUENCE_FROM


def scene(elements=40):
    # the spatial model, so that the label and the cross-check are the general ones
    return build_scene(clamped_clamped(0.7, elements=elements, solver={"model": "spatial"}))


def numbers(result):
    return json.loads(json.dumps(result.to_dict(), default=str))


def without_seconds(d):
    if isinstance(d, dict):
        return {k: without_seconds(v) for k, v in d.items() if "seconds" not in k and k != "timing"}
    if isinstance(d, list):
        return [without_seconds(v) for v in d]
    return d


def test_the_label_beside_the_cross_check_gives_the_sequential_result(monkeypatch):
    sc = scene(FEWEST)
    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "0")
    alone = rodopt.solve(sc)
    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "1")
    threads = []
    original = run._label_beside_cross_check
    monkeypatch.setattr(run, "_label_beside_cross_check", lambda *a: threads.append(1) or original(*a))
    beside = rodopt.solve(sc)
    assert threads  # the side-by-side route ran
    assert alone.variational.stability.label == beside.variational.stability.label
    assert without_seconds(numbers(alone)) == without_seconds(numbers(beside))


def test_a_failing_label_is_raised_after_the_cross_check(monkeypatch):
    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "1")
    checked = []
    original = run._cross_check
    monkeypatch.setattr(run, "_cross_check", lambda result: checked.append(1) or original(result))

    def broken(variational):
        raise RuntimeError("the label broke")

    monkeypatch.setattr(run, "stability_of", broken)
    with pytest.raises(RuntimeError, match="the label broke"):
        rodopt.solve(scene(FEWEST))
    assert checked == [1]


def test_where_both_fail_the_labels_exception_is_raised_as_one_after_the_other(monkeypatch):
    """One after the other the label fails first and the cross-check never runs; beside it, the
    cross-check's exception (raised in this thread first) was the one raised before."""

    def broken(variational):
        raise RuntimeError("the label broke")

    def crossing(result):
        raise ValueError("the cross-check broke")

    monkeypatch.setattr(run, "stability_of", broken)
    monkeypatch.setattr(run, "_cross_check", crossing)
    for value in ("0", "1"):
        monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", value)
        with pytest.raises(RuntimeError, match="the label broke"):
            rodopt.solve(scene(FEWEST))


def test_side_by_side_only_where_asked_or_on_a_large_mesh_with_a_free_core(monkeypatch):
    small, fewest, large = scene(), scene(FEWEST), scene(run.SIDE_BY_SIDE_FROM)
    monkeypatch.setattr(run, "spare_core", lambda: True)
    assert not run.side_by_side(small, {}) and not run.side_by_side(fewest, {}) and run.side_by_side(large, {})
    assert run.side_by_side(large, {"RODOPT_SIDE_BY_SIDE": "auto"})
    assert not run.side_by_side(large, {"RODOPT_SIDE_BY_SIDE": "0"}) and run.side_by_side(fewest, {"RODOPT_SIDE_BY_SIDE": "1"})
    # below SEQUENCE_FROM the label's problem is CasADi's: never in a second thread, even when asked
    assert not run.side_by_side(small, {"RODOPT_SIDE_BY_SIDE": "1"})
    assert not run.side_by_side(scene(FEWEST - 1), {"RODOPT_SIDE_BY_SIDE": "1"})
    monkeypatch.setattr(run, "spare_core", lambda: False)  # a busy machine: one after the other
    assert not run.side_by_side(large, {})


@pytest.mark.parametrize("value", ["yes", "true", "2", "on"])
def test_a_bad_side_by_side_value_is_refused_before_any_solve(monkeypatch, value):
    """Before, any value but 1 and auto meant never (``yes`` too), silently."""
    from rodopt.scene.errors import SceneError

    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", value)
    monkeypatch.setattr(run, "_planar", lambda *a: pytest.fail("solved"))  # the first step of every route
    with pytest.raises(SceneError, match=f"RODOPT_SIDE_BY_SIDE: '{value}' is not one of 1, 0, auto"):
        rodopt.solve(scene())
    with pytest.raises(SceneError):
        run.side_by_side(scene(), {"RODOPT_SIDE_BY_SIDE": value})
    assert run.side_by_side(scene(FEWEST), {"RODOPT_SIDE_BY_SIDE": " 1 "})


def test_from_side_by_side_the_label_evaluates_no_casadi_function(monkeypatch, tmp_path):
    """The threads share no CasADi object: from SIDE_BY_SIDE_FROM elements the label's problem is
    the numpy one (rodopt.variational.numeric). Run here where that problem starts (SEQUENCE_FROM,
    below SIDE_BY_SIDE_FROM), the label thread traced: no Python frame or C call of casadi's,
    also where the block LDL^T is compiled in the thread (a cold cache: before, codegen made it
    through CasADi's CodeGenerator)."""
    import sys

    from rodopt.stability import ldlt
    from rodopt.variational import sequenced

    assert run.SIDE_BY_SIDE_FROM >= sequenced.SEQUENCE_FROM  # problem_for's numpy problem from there
    calls, threads = [], []

    def profile(frame, event, arg):
        if "casadi" in frame.f_code.co_filename or (event == "c_call" and "casadi" in str(getattr(arg, "__module__", ""))):
            calls.append(frame.f_code.co_name)

    original = run.stability_of

    def traced(variational):
        threads.append(threading.current_thread().name)
        monkeypatch.setenv("RODOPT_CACHE", str(tmp_path))  # the solve's libraries are loaded by now
        monkeypatch.setattr(ldlt, "_LIB", [])
        sys.setprofile(profile)  # this thread's alone
        try:
            return original(variational)
        finally:
            sys.setprofile(None)

    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "1")
    monkeypatch.setattr(run, "stability_of", traced)
    result = rodopt.solve(scene(FEWEST))
    assert threads == ["rodopt-label"] and result.variational.stability.label == "stable"
    assert ldlt.available() and list(tmp_path.glob("blockldl*"))  # compiled inside the thread
    assert calls == []


def test_what_the_label_builds_is_built_before_the_threads_split(monkeypatch):
    """Where the label's numpy problem or its element library is not built yet (a route that did
    not build them, an evicted cache), they are built in the calling thread before the label's
    starts: the library is generated from CasADi's SX on a cold disk cache. Before, the label
    thread built them."""
    from rodopt.variational import numeric, solve

    built = []
    original_functions = numeric.compiled_functions

    def recorded(law):
        built.append(threading.current_thread().name)
        return original_functions(law)

    original = run._label_beside_cross_check

    def emptied(*a):
        monkeypatch.setattr(solve, "_PROBLEMS", type(solve._PROBLEMS)(6))
        return original(*a)

    monkeypatch.setattr(numeric, "compiled_functions", recorded)
    monkeypatch.setattr(run, "_label_beside_cross_check", emptied)
    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "1")
    result = rodopt.solve(scene(FEWEST))
    assert result.variational.stability.label == "stable"
    assert built and set(built) == {threading.main_thread().name}


def test_a_keyboard_interrupt_in_the_label_thread_reaches_the_caller(monkeypatch):
    """A BaseException in the label thread (KeyboardInterrupt, SystemExit) is raised in the
    caller as itself; before, only Exception was handed over and the caller then failed with
    KeyError: 'stability'."""
    def interrupted(variational):
        raise KeyboardInterrupt

    monkeypatch.setattr(run, "stability_of", interrupted)
    monkeypatch.setenv("RODOPT_SIDE_BY_SIDE", "1")
    with pytest.raises(KeyboardInterrupt):
        rodopt.solve(scene(FEWEST))
