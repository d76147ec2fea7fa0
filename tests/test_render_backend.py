"""The render backend's probe remembered per machine (rodopt.render.backend): a backend that drew
is not probed again while nothing it depends on changes; a failure is never remembered.
No OpenGL needed: the probe is replaced by a counter."""

import json

import pytest

from rodopt.render import backend as backends

EGL = "vtkEGLRenderWindow"


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """A process that has selected nothing yet, a private cache, and a probe that counts its calls
    (EGL draws unless the test says otherwise)."""
    monkeypatch.setattr(backends, "_selected", None)
    monkeypatch.setattr(backends, "_failure", None)
    monkeypatch.setenv("RODOPT_CACHE", str(tmp_path))
    for name in ("VTK_DEFAULT_OPENGL_WINDOW", "RODOPT_RENDER_BACKEND", "RODOPT_RENDER_PROBE", "DISPLAY"):
        monkeypatch.setenv(name, "x")  # recorded, so that the value select_backend sets is undone too
        monkeypatch.delenv(name)
    calls = []
    drawing = {EGL}

    def probe(window, *, timeout=backends.TIMEOUT, code=backends.PROBE):
        calls.append(window)
        return (window, "") if window in drawing else (None, "failed (no EGL here)")

    monkeypatch.setattr(backends, "probe", probe)

    def again():  # a new process on the same machine: nothing selected in memory
        monkeypatch.setattr(backends, "_selected", None)
        monkeypatch.setattr(backends, "_failure", None)
        monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
        return backends.select_backend()

    return calls, drawing, again, tmp_path / backends.VERDICTS


def test_a_backend_that_drew_is_remembered_and_not_probed_again(fresh):
    calls, _, again, path = fresh
    first = again()
    assert (first.window, first.remembered, calls) == (EGL, False, [EGL])
    assert list(json.loads(path.read_text()).values()) == [{"window": EGL, "probe_seconds": round(first.probe_seconds, 4)}]
    second = again()
    assert (second.window, second.remembered, calls) == (EGL, True, [EGL])  # no second probe
    assert backends.os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == EGL  # selected for this process as a probe would


def test_a_failure_is_not_remembered_and_a_changed_environment_probes_again(fresh, monkeypatch):
    calls, drawing, again, path = fresh
    drawing.clear()
    with pytest.raises(backends.RenderUnavailable, match="no OpenGL backend"):
        again()
    assert not path.exists() and len(calls) == 2  # EGL, then OSMesa
    drawing.add(EGL)
    again()
    assert len(calls) == 3
    monkeypatch.setenv("LIBGL_ALWAYS_SOFTWARE", "1")  # read by Mesa: another verdict
    assert again().remembered is False and len(calls) == 4
    monkeypatch.setenv("RODOPT_RENDER_PROBE", "always")
    assert again().remembered is False and len(calls) == 5


def test_the_key_follows_what_decides_the_backend(monkeypatch):
    base = backends.verdict_key([EGL], {})
    assert backends.verdict_key([EGL], {}) == base  # deterministic
    assert backends.verdict_key(["vtkOSOpenGLRenderWindow"], {}) != base
    assert backends.verdict_key([EGL], {"DISPLAY": ":0"}) != base
    assert backends.verdict_key([EGL], {"MESA_LOADER_DRIVER_OVERRIDE": "llvmpipe"}) != base
    assert backends.verdict_key([EGL], {"HOME": "/elsewhere"}) == base  # unrelated variables do not count
    stamps = []
    monkeypatch.setattr(backends, "_stamp", lambda path: stamps.append(str(path)) or "same")
    backends.verdict_key([EGL], {})
    assert "/etc/ld.so.cache" in stamps and any(s.endswith("__init__.py") for s in stamps)  # libraries and the vtk wheel


def test_an_unreadable_or_foreign_cache_file_means_a_probe(fresh):
    calls, _, again, path = fresh
    path.write_text("not json")
    assert again().remembered is False and len(calls) == 1
    key = next(iter(json.loads(path.read_text())))
    path.write_text(json.dumps({key: {"window": "vtkSomethingElse"}}))  # not a window this code selects
    assert again().remembered is False and len(calls) == 2
    assert again().remembered is True and len(calls) == 2
    backends.forget()  # a remembered backend failed to draw: the next run probes
    assert not path.exists() and again().remembered is False and len(calls) == 3
