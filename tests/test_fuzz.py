"""Random and mutated scenes: the loader and the command line answer with a solution or one
clear validation line (exit 2), never a traceback."""

import contextlib
import copy
import io
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rodopt.cli import main
from rodopt.scene import SceneError, build_scene
from rodopt.variational.solve import solve_variational

BASE = {
    "name": "fuzz",
    "rod": {"length": 1.0, "stiffness": [1.0, 2.0, 0.5], "intrinsic_strains": [0.0, 0.5, 0.0]},
    "ends": {
        "start": {"position": [0.0, 0.0, 0.0], "rotation": "identity"},
        "end": {"position": [0.1, None, 0.8], "rotation": {"axis": [0, 1, 1], "angle": 1.0}, "force": [0, 0.5, 0]},
    },
    "discretisation": {"elements": 12},
    "solver": {"max_iter": 60},
}

scalars = st.one_of(
    st.none(), st.booleans(), st.text(max_size=5),
    st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -1.0, 1e-300, 1e300, 3.0, 0.5, "identity", "1.0", float("nan")]),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                        st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=10)


def _paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


PATHS = list(_paths(BASE))


@st.composite
def mutated(draw):
    scene = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        node = scene
        try:
            for part in path[:-1]:
                node = node[part]
            action = draw(st.sampled_from(["replace", "perturb", "delete", "add"]))
            old = node[path[-1]]
            if action == "perturb" and isinstance(old, (int, float)) and not isinstance(old, bool):
                # a nearby number: mostly still a valid scene, so the solver is exercised too
                node[path[-1]] = old * draw(st.floats(-2.0, 2.0)) + draw(st.floats(-0.5, 0.5))
            elif action in ("replace", "perturb"):
                node[path[-1]] = draw(values)
            elif action == "delete" and isinstance(node, dict):
                node.pop(path[-1], None)
            elif isinstance(node, dict):
                node[draw(st.text(min_size=1, max_size=8))] = draw(values)
        except (KeyError, IndexError, TypeError):
            pass
    return scene


def _check_outcome(mapping):
    try:
        scene = build_scene(mapping)
    except SceneError as e:
        text = str(e)
        assert text and "\n" not in text
        return "refused"
    result = solve_variational(scene)
    assert isinstance(result.converged, bool)
    if result.converged:
        assert np.all(np.isfinite(result.equilibrium.r))
        assert math.isfinite(result.equilibrium.energy)
        return "converged"
    assert result.status != "Solve_Succeeded"
    return "not converged"


def test_mutated_scenes():
    """Mutations of a valid scene end in a solution, an honest failure or one validation
    line; they must reach the solver too, not only the validator."""
    outcomes = {"refused": 0, "converged": 0, "not converged": 0}

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(mutated())
    def check(mapping):
        outcomes[_check_outcome(mapping)] += 1

    check()
    assert outcomes["converged"] + outcomes["not converged"] >= 10, outcomes
    assert outcomes["refused"] >= 10, outcomes


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.sampled_from(["name", "rod", "ends", "discretisation", "solver", "initial_guess", "x"]),
                       values, max_size=5))
def test_random_scenes(mapping):
    _check_outcome(mapping)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutated())
def test_cli_on_mutated_yaml(tmp_path_factory, mapping):
    from ruamel.yaml import YAML

    d = tmp_path_factory.mktemp("fuzz")
    path = d / "scene.yaml"
    with open(path, "w") as f:
        YAML().dump(mapping, f)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", "--no-render", str(path), "--out", str(d / "out"), "--quiet"])
    assert code in (0, 2, 3, 5), code
    if code == 2:
        assert len(err.getvalue().strip().splitlines()) == 1, err.getvalue()
        assert not (d / "out").exists()
    else:
        assert (d / "out" / "result.json").exists()
