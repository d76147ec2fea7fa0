"""solver.compiled: generated C gives the same solution as the CasADi graph, and is cached."""

import shutil

import numpy as np
import pytest
from conftest import clamped_clamped

from rodopt.scene import SceneError, build_scene
from rodopt.variational import compiled, solve

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")


def test_compiled_problem_matches_the_graph_and_is_loaded_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RODOPT_CACHE", str(tmp_path))
    plain = build_scene(clamped_clamped(0.7, elements=30))
    fast = plain.replace("solver.compiled", True)
    a = solve.solve_variational(plain)
    b = solve.solve_variational(fast)
    assert a.converged and b.converged and a.iterations == b.iterations
    assert np.max(np.abs(a.equilibrium.q - b.equilibrium.q)) < 1e-12
    assert np.allclose(a.equilibrium.force, b.equilibrium.force, rtol=1e-12, atol=1e-12)
    libs = list(tmp_path.glob("rod_*.so"))
    assert len(libs) == 1
    solve._PROBLEMS.clear()  # as in a new process: the library is loaded, not rebuilt
    c = solve.solve_variational(fast)
    problem, _ = solve.problem_for(c.layout, True)
    assert isinstance(problem, compiled.CompiledProblem) and problem.library == libs[0]
    assert np.max(np.abs(c.equilibrium.q - b.equilibrium.q)) == 0.0


def test_compiled_must_be_a_boolean():
    with pytest.raises(SceneError) as e:
        build_scene(dict(clamped_clamped(0.7), solver={"compiled": "yes"}))
    assert e.value.path == "solver.compiled"


def test_a_compile_longer_than_a_second_says_so_while_it_runs_and_how_long_it_took(tmp_path, monkeypatch, caplog):
    """The compiler is slowed down (a wrapper that sleeps past codegen.SAY_AFTER): the first
    message comes while it still runs, the second with its duration; a fast one says nothing."""
    import logging
    import os
    import sys

    import casadi as ca

    from rodopt import codegen

    x = ca.SX.sym("x")
    fn = ca.Function("square", [x], [x * x])
    slow = tmp_path / "slowcc"
    real = shutil.which("cc") or shutil.which("gcc")
    slow.write_text(f"#!{sys.executable}\nimport subprocess, sys, time\ntime.sleep(0.6)\n"
                    f"sys.exit(subprocess.call([{real!r}] + sys.argv[1:]))\n")
    slow.chmod(0o755)
    monkeypatch.setattr(codegen, "SAY_AFTER", 0.3)
    monkeypatch.setenv("RODOPT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(slow))
    stamps = []
    real_log = codegen.log.log
    monkeypatch.setattr(codegen.log, "log", lambda *a, **k: (stamps.append(os.path.exists(tmp_path / "cache") and
                                                                      list((tmp_path / "cache").glob("*.so"))), real_log(*a, **k)))
    with caplog.at_level(logging.INFO, logger="rodopt.codegen"):
        fns = codegen.cached("test", "square", [], lambda: [fn], what="the square")
    assert float(fns["square"](3.0)) == 9.0
    messages = [r.getMessage() for r in caplog.records if r.name == "rodopt.codegen"]
    assert len(messages) == 2 and messages[0].startswith("compiling the square") and "cached in" in messages[0]
    assert messages[1].startswith("compiled the square in ") and messages[1].endswith(" s")
    assert stamps[0] == []  # the first message came before the library existed: while compiling
    caplog.clear()
    monkeypatch.setattr(codegen, "SAY_AFTER", 30.0)
    with caplog.at_level(logging.INFO, logger="rodopt.codegen"):
        codegen.cached("test", "square again", [], lambda: [fn])
    assert not [r for r in caplog.records if r.name == "rodopt.codegen"]


def test_a_library_whose_names_file_is_missing_is_compiled_again_by_cached_and_not_by_cached_source(tmp_path, monkeypatch):
    """codegen.cached loads the functions its ``.names`` file lists, so without that file it
    compiles again; codegen.cached_source hands the library to ctypes, which finds its functions
    by their C names, so the library alone will do. Both compile where the library is missing."""
    import ctypes

    import casadi as ca

    from rodopt import codegen

    monkeypatch.setenv("RODOPT_CACHE", str(tmp_path))
    x = ca.SX.sym("x")
    builds = []

    def functions():
        builds.append("cached")
        return [ca.Function("square", [x], [x * x])]

    def source():
        builds.append("cached_source")
        return [], "double rodopt_test_twice(double x) { return 2.0 * x; }\n"

    assert float(codegen.cached("test", "square", [], functions)["square"](3.0)) == 9.0
    names = codegen.library_path("test", "square", []).with_suffix(".names")
    names.unlink()
    assert float(codegen.cached("test", "square", [], functions)["square"](3.0)) == 9.0
    assert builds == ["cached", "cached"] and names.read_text() == "square"

    path = codegen.cached_source("test", "twice", [], source)
    path.with_suffix(".names").unlink()
    assert codegen.cached_source("test", "twice", [], source) == path and builds.count("cached_source") == 1
    assert not path.with_suffix(".names").exists()
    twice = ctypes.CDLL(str(path)).rodopt_test_twice
    twice.restype, twice.argtypes = ctypes.c_double, [ctypes.c_double]
    assert twice(3.0) == 6.0
    path.unlink()
    assert codegen.cached_source("test", "twice", [], source) == path and builds.count("cached_source") == 2
