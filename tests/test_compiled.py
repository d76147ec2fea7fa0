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
