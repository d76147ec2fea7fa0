"""Validation never builds a solver; a bad Ipopt option is still refused before any solve."""

from __future__ import annotations

import casadi as ca
import pytest
from test_cli import CANTILEVER, cli

import rodopt
from rodopt.scene.errors import SceneError
from rodopt.variational.solve import solve_variational

BAD = CANTILEVER + "solver: {ipopt: {no_such_option: 3}}\n"


def _scene(text: str):
    from ruamel.yaml import YAML

    return rodopt.load_scene(YAML(typ="safe").load(text))


def test_validation_builds_no_solver(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("validation built a solver")

    monkeypatch.setattr(ca, "nlpsol", refuse)
    scene = _scene(CANTILEVER + "solver: {ipopt: {mu_strategy: adaptive}}\n")
    assert scene.solver.ipopt == {"mu_strategy": "adaptive"}
    _scene(BAD)  # refused later, by the model layer


@pytest.mark.parametrize("ipopt, why", [({"no_such_option": 3}, "not an Ipopt option"),
                                        ({"max_iter": "many"}, "wrong type")])
def test_the_solve_refuses_a_bad_option_before_solving(ipopt, why, monkeypatch):
    scene = _scene(CANTILEVER).replace("solver.ipopt", ipopt)
    key = next(iter(ipopt))
    built = []
    real = ca.nlpsol
    monkeypatch.setattr(ca, "nlpsol", lambda name, *a, **k: built.append(name) or real(name, *a, **k))
    with pytest.raises(SceneError) as e:
        solve_variational(scene)
    assert e.value.path == f"solver.ipopt.{key}" and why in str(e.value)
    assert built and set(built) == {"probe"}  # no solver of the rod was made


@pytest.mark.parametrize("command", ["run", "check"])
def test_the_command_line_says_it_in_one_line(command, tmp_path):
    (tmp_path / "bad.yaml").write_text(BAD)
    p = cli(command, "bad.yaml", "--quiet", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [f"rodopt {command}: error: solver.ipopt.no_such_option: not an Ipopt option"]
    assert not (tmp_path / "runs").exists()
