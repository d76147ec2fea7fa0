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


# -- magnitudes and sizes -------------------------------------------------------------------

from rodopt.scene.memory import BASE_BYTES, CHECK_FROM, available, estimate  # noqa: E402
from rodopt.scene.scales import MAX_SCALE, MIN_SCALE, scales_of  # noqa: E402
from rodopt.scene.schema import MAX_ELEMENTS  # noqa: E402

CANTILEVER = {"name": "units", "rod": {"length": 1.0, "stiffness": [1.0, 1.3, 0.7]},
              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [1.2, 0.5, -0.3]}},
              "discretisation": {"elements": 16}}


def _in_units(a: float, b: float) -> dict:
    """CANTILEVER with lengths times a and forces times b (stiffness times b a^2)."""
    m = copy.deepcopy(CANTILEVER)
    with np.errstate(over="ignore", under="ignore"):
        m["rod"]["length"] = float(np.float64(a))
        m["rod"]["stiffness"] = [float(np.float64(k) * b * a * a) for k in m["rod"]["stiffness"]]
        m["ends"]["end"]["force"] = [float(np.float64(f) * b) for f in m["ends"]["end"]["force"]]
    return m


def _dimensionless(scene, e) -> np.ndarray:
    sc = scales_of(scene.rod)
    return np.concatenate([e.force / sc.force, e.start_moment / sc.moment, e.end_position / sc.length,
                           e.end_quaternion, [e.energy / sc.energy]])


_REFERENCE = {}


def _reference():
    if not _REFERENCE:
        scene = build_scene(CANTILEVER)
        r = solve_variational(scene)
        _REFERENCE.update(iterations=r.iterations, answer=_dimensionless(scene, r.equilibrium))
    return _REFERENCE


def test_any_consistent_units_solve_alike_or_are_refused_in_one_line():
    """Units from 1e-300 to 1e300: the same iterations and dimensionless answer as in the
    scene's own units, or one validation line where a scale leaves double precision's range.
    Both outcomes must be drawn."""
    outcomes = {"refused": 0, "solved": 0}
    exponents = st.one_of(st.floats(-300, 300), st.floats(-60, 60))

    @settings(max_examples=40, deadline=None)
    @given(exponents, exponents)
    def check(length_exponent, force_exponent):
        a, b = 10.0 ** length_exponent, 10.0 ** force_exponent
        mapping = _in_units(a, b)
        try:
            scene = build_scene(mapping)
        except SceneError as e:
            assert "\n" not in str(e)
            K0 = min(mapping["rod"]["stiffness"])
            scales = [a, K0, K0 / a if a > 0 else math.inf, K0 / a / a if a > 0 else math.inf]
            assert not all(math.isfinite(x) and MIN_SCALE <= x <= MAX_SCALE for x in scales), (str(e), scales)
            outcomes["refused"] += 1
            return
        r = solve_variational(scene)
        ref = _reference()
        assert r.converged and r.iterations == ref["iterations"], r.message
        got = _dimensionless(scene, r.equilibrium)
        assert np.max(np.abs(got - ref["answer"]) / np.maximum(1.0, np.abs(ref["answer"]))) < 1e-9
        outcomes["solved"] += 1

    check()
    assert outcomes["refused"] >= 5 and outcomes["solved"] >= 5, outcomes


@settings(max_examples=60, deadline=None)
@given(st.integers(2, MAX_ELEMENTS))
def test_a_mesh_is_refused_before_it_is_built_exactly_when_it_will_not_fit(elements):
    """The estimate against a 2 GiB limit (RODOPT_MEMORY_LIMIT): nothing is built to decide."""
    import os

    before = os.environ.get("RODOPT_MEMORY_LIMIT")
    os.environ["RODOPT_MEMORY_LIMIT"] = str(2 * 1024**3)
    try:
        have = available().bytes
        fits = estimate(elements) - BASE_BYTES < CHECK_FROM or estimate(elements) <= have
        try:
            build_scene({**CANTILEVER, "discretisation": {"elements": elements}})
            assert fits
        except SceneError as e:
            assert not fits and str(e).startswith("discretisation.elements: ") and "GiB" in str(e)
    finally:
        if before is None:
            del os.environ["RODOPT_MEMORY_LIMIT"]
        else:
            os.environ["RODOPT_MEMORY_LIMIT"] = before
