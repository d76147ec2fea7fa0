"""rod.energy and matrix stiffnesses are checked before any solve: one line naming the key and
its YAML line, exit status 2; non-convex and prestressed (7.148) energies, unknown names and
functions, unsafe expressions, and stiffness matrices that are not symmetric positive definite."""

import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

import rodopt
from rodopt.scene import SceneError

ROOT = Path(__file__).resolve().parents[1]

GOOD = """\
name: quartic
rod:
  length: 1.0
  stiffness: [1.0, 2.0, 0.8]
  energy:
    expression: "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*beta*(w1**4 + w2**4)"
    parameters: {beta: 2.0}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [0.5, 0, 0]}
discretisation:
  elements: 20
"""
EXPR = "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*beta*(w1**4 + w2**4)"

# (what, replacement of the expression (or of a line), key path, words the message must hold)
BAD = [
    ("non-convex", EXPR.replace("+ 0.25*beta", "- 0.25*beta"), "rod.energy.expression", ["not strictly convex", "w = ("]),
    ("non-convex away from the axes", "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) - 0.05*K1*w1**2*w2**2",
     "rod.energy.expression", ["not strictly convex", "the strains this scene can reach"]),
    ("flat at zero", "0.5*(K1*w1**2 + K2*w2**2) + 0.25*beta*w3**4", "rod.energy.expression",
     ["not strictly convex at w = 0"]),
    ("prestressed", "0.5*(K1*(w1 - 0.2)**2 + K2*w2**2 + K3*w3**2)", "rod.energy.expression",
     ["(7.148)", "rod.intrinsic_strains", "dW/dw(0) = (-0.2"]),
    ("prestressed by a linear term", EXPR + " + 0.1*w3", "rod.energy.expression", ["(7.148)"]),
    ("unknown name", EXPR.replace("beta*", "betta*"), "rod.energy.expression", ["unknown name 'betta'", "did you mean 'beta'"]),
    ("unknown function", EXPR + " + arctan(w1)**2", "rod.energy.expression", ["unknown function 'arctan'"]),
    ("__import__", "__import__('os') + w1**2 + w2**2 + w3**2", "rod.energy.expression", ["unknown function '__import__'"]),
    ("__import__ chained", "__import__('os').system('touch hacked') + w1**2", "rod.energy.expression", ["not allowed"]),
    ("eval", "eval('w1**2') + w2**2 + w3**2", "rod.energy.expression", ["unknown function 'eval'"]),
    ("attribute access", "w1.real**2 + w2**2 + w3**2", "rod.energy.expression", ["attribute access"]),
    ("dunder attribute", "(1).__class__.__bases__[0] + w1**2", "rod.energy.expression", ["not allowed"]),
    ("lambda", "(lambda x: x**2)(w1) + w2**2 + w3**2", "rod.energy.expression", ["lambda is not allowed"]),
    ("subscript", "w1**2 + w2**2 + w3**2 + K1[0]", "rod.energy.expression", ["subscripts"]),
    ("comprehension", "w1**2 + w2**2 + w3**2 + [w for w in (w1,)]", "rod.energy.expression", ["comprehensions are not allowed"]),
    ("caret for power", "w1^2 + w2**2 + w3**2", "rod.energy.expression", ["write **"]),
    ("string", "'w1**2'", "rod.energy.expression", ["not a number"]),
    ("syntax", "0.5*(K1*w1**2", "rod.energy.expression", ["not an expression"]),
    ("no strains", "K1*K2", "rod.energy.expression", ["does not depend on the strains"]),
    ("log of zero", "log(w1**2) + w2**2 + w3**2", "rod.energy.expression", ["not finite"]),
    ("overflow", "9.0**9**9*w1**2 + w2**2 + w3**2", "rod.energy.expression", ["not finite"]),
]


def _scene(expression=None, replace=None):
    text = GOOD if expression is None else GOOD.replace(EXPR, expression.replace('"', "'"))
    if replace:
        assert replace[0] in text
        text = text.replace(*replace)
    return text


def test_good_hyperelastic_scene_is_valid_and_says_what_it_models(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(GOOD)
    scene = rodopt.load_scene(path)
    assert scene.rod.energy.parameters == {"beta": 2.0}
    p = _cli("check", str(path), cwd=tmp_path)
    assert p.returncode == 0 and "energy: expression: W = 0.5*(K1*w1**2" in p.stdout and "'beta': 2.0" in p.stdout


@pytest.mark.parametrize("what, expression, key, words", BAD, ids=[b[0] for b in BAD])
def test_bad_energy_is_refused_naming_the_key(tmp_path, what, expression, key, words):
    path = tmp_path / "bad.yaml"
    path.write_text(_scene(expression))
    with pytest.raises(SceneError) as info:
        rodopt.load_scene(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}:6: {key}: "), message
    for w in words:
        assert w in message, (w, message)
    assert not (tmp_path / "hacked").exists()


BAD_LINES = [
    ("parameter not a number", ("parameters: {beta: 2.0}", "parameters: {beta: two}"), "rod.energy.parameters.beta", "number"),
    ("reserved parameter", ("parameters: {beta: 2.0}", "parameters: {beta: 2.0, K1: 3}"), "rod.energy.parameters.K1", "reserved"),
    ("expression not text", ('expression: "' + EXPR + '"', "expression: 3"), "rod.energy.expression", "as text"),
    ("unknown energy key", ("parameters: {beta: 2.0}", "parameter: {beta: 2.0}"), "rod.energy.parameter", "did you mean"),
    ("matrix with an expression", ("stiffness: [1.0, 2.0, 0.8]", "stiffness: [[1.0, 0.1, 0], [0.1, 2.0, 0], [0, 0, 0.8]]"),
     "rod.energy", "write the coupling into the expression"),
    ("reference with a general W", ("discretisation:", "reference: {kind: bisshopp-drucker}\ndiscretisation:"),
     "reference", "quadratic energy (7.152)"),
]


@pytest.mark.parametrize("what, replace, key, word", BAD_LINES, ids=[b[0] for b in BAD_LINES])
def test_bad_energy_keys(tmp_path, what, replace, key, word):
    path = tmp_path / "bad.yaml"
    path.write_text(_scene(replace=replace))
    with pytest.raises(SceneError) as info:
        rodopt.load_scene(path)
    message = str(info.value)
    assert "\n" not in message and f": {key}: " in message and word in message, message


MATRIX = "[[1.0, 0.3, 0.2], [0.3, 2.0, 0.1], [0.2, 0.1, 0.8]]"
BAD_MATRICES = [
    ("not symmetric", "[[1.0, 0.3, 0.2], [0.4, 2.0, 0.1], [0.2, 0.1, 0.8]]", "rod.stiffness", "symmetric: K[0][1] = 0.3 but K[1][0] = 0.4"),
    ("indefinite", "[[1.0, 1.5, 0.0], [1.5, 2.0, 0.0], [0.0, 0.0, 0.8]]", "rod.stiffness", "symmetric positive definite"),
    ("negative diagonal", "[[1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 0.8]]", "rod.stiffness[1][1]", "positive"),
    ("row too short", "[[1.0, 0.3], [0.3, 2.0, 0.1], [0.2, 0.1, 0.8]]", "rod.stiffness", "row 0"),
    ("table row indefinite", "{s: [0, 1], values: [" + MATRIX + ", [[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1]]]}",
     "rod.stiffness.values[1]", "positive definite"),
    ("table row not symmetric", "{s: [0, 1], values: [" + MATRIX + ", [[1.0, 0.1, 0], [0.2, 1.0, 0], [0, 0, 1]]]}",
     "rod.stiffness", "values[1]: the stiffness matrix must be symmetric"),
]


@pytest.mark.parametrize("what, matrix, key, word", BAD_MATRICES, ids=[b[0] for b in BAD_MATRICES])
def test_bad_stiffness_matrix(tmp_path, what, matrix, key, word):
    text = GOOD.replace("stiffness: [1.0, 2.0, 0.8]", f"stiffness: {matrix}")
    text = text[:text.index("  energy:")] + text[text.index("ends:"):]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        rodopt.load_scene(path)
    message = str(info.value)
    assert "\n" not in message and f"{path}:4: {key}: " in message and word in message, message


def test_validation_builds_no_solver(monkeypatch):
    """The checks read the expression with numpy only: no Ipopt, integrator or rootfinder."""
    def refuse(*args, **kwargs):
        raise AssertionError("a solver was built during validation")

    for name in ("nlpsol", "integrator", "rootfinder"):
        monkeypatch.setattr(ca, name, refuse)
    rodopt.load_scene({"rod": {"length": 1.0, "stiffness": [1, 2, 0.8],
                               "energy": {"expression": EXPR, "parameters": {"beta": 2.0}}},
                       "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.5, 0, 0]}}})
    with pytest.raises(SceneError, match="not strictly convex"):
        rodopt.load_scene({"rod": {"length": 1.0, "stiffness": [1, 2, 0.8],
                                   "energy": {"expression": EXPR.replace("+ 0.25", "- 0.25"), "parameters": {"beta": 2.0}}},
                           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.5, 0, 0]}}})


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "rodopt", *args], capture_output=True, text=True, cwd=cwd, env=env)


@pytest.mark.parametrize("what", ["non-convex", "prestressed", "__import__"])
def test_cli_refuses_with_exit_2_and_one_line(tmp_path, what):
    expression = next(b[1] for b in BAD if b[0] == what)
    path = tmp_path / "bad.yaml"
    path.write_text(_scene(expression))
    p = _cli("run", str(path), "--out", str(tmp_path / "new"), cwd=tmp_path)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "rod.energy.expression" in p.stderr, p.stderr
    assert not (tmp_path / "new").exists() and not (tmp_path / "hacked").exists()
