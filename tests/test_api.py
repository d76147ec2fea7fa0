"""The Python API in a notebook: short reprs, numpy values in replace, the package's type
marker, and docstrings that name only what can be imported."""

import importlib
import inspect
import pkgutil
import re
import tomllib

import numpy as np
import pytest
from conftest import ROOT, cantilever

import rodopt


@pytest.fixture(scope="module")
def result():
    return rodopt.solve(rodopt.load_scene(cantilever(2.0, elements=30)))


def test_reprs_fit_in_a_few_lines(result):
    """repr(result) was 208,353 characters: now a few lines with the status, N and the numbers."""
    for obj, must in [(result, ["converged", "'cantilever'", "30 elements", "Ipopt iterations", "force n = [2, 0, 0]",
                                "stable", "cross-check: agree", "answer: hamiltonian (r(L) +- "]),
                      (result.equilibrium, ["variational", "31 nodes", "energy", "end position"]),
                      (result.scene, ["'cantilever'", "length 1", "30 elements", "clamped", "force [2, 0, 0]"])]:
        text = repr(obj)
        assert len(text) < 400 and text.count("\n") <= 4, text
        for word in must:
            assert word in text, (word, text)
    assert str(result.scene) == repr(result.scene)
    failed = rodopt.solve(result.scene.replace("solver.max_iter", 1))
    assert not failed.converged and repr(failed).startswith("<Result failed:") and repr(failed).count("\n") == 1


def test_ipython_shows_the_short_repr(result):
    class Printer:
        def __init__(self):
            self.out = ""

        def text(self, t):
            self.out += t

    for obj in (result, result.equilibrium, result.scene):
        p = Printer()
        obj._repr_pretty_(p, False)
        assert p.out == repr(obj)


@pytest.mark.parametrize("value, expect", [
    (np.float64(1.5), 1.5), (np.float32(1.5), 1.5), (np.int64(2), 2.0), (np.array(2.5), 2.5),
])
def test_replace_takes_numpy_scalars(value, expect):
    scene = rodopt.load_scene(cantilever(elements=10))
    assert scene.replace("ends.end.force[0]", value).ends.end.force[0] == expect


def test_replace_takes_numpy_arrays_and_keeps_plain_values():
    scene = rodopt.load_scene(cantilever(elements=10))
    moved = scene.replace("ends.end.force", np.array([1.0, 0, 0]))
    assert moved.ends.end.force == (1.0, 0.0, 0.0)
    assert type(moved.raw["ends"]["end"]["force"]) is list and type(moved.raw["ends"]["end"]["force"][0]) is float
    assert scene.replace("rod.stiffness", np.array([1.0, 2.0, 3.0])).rod.stiffness.constant == (1.0, 2.0, 3.0)
    with pytest.raises(rodopt.SceneError, match=r"ends\.end\.force: expected a list of 3 numbers"):
        scene.replace("ends.end.force", np.array([1.0, 0.0]))
    with pytest.raises(rodopt.SceneError, match="expected a number, got True"):
        scene.replace("ends.end.force[0]", np.bool_(True))  # booleans are still no numbers


def test_the_package_ships_its_type_marker():
    assert (ROOT / "rodopt" / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in data["tool"]["setuptools"]["package-data"]["rodopt"]


def _public():
    """(dotted name, object) of every public module, class, function and method of rodopt."""
    seen = set()
    for info in pkgutil.walk_packages(rodopt.__path__, "rodopt."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        module = importlib.import_module(info.name)
        yield info.name, module
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__ or id(obj) in seen:
                continue
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            seen.add(id(obj))
            yield f"{info.name}.{name}", obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    # a property as itself (inspect.getdoc finds an overridden one's docstring in the
                    # base class, as help() shows it); a static or class method as its function
                    member = member if isinstance(member, property) else getattr(member, "__func__", member)
                    if not attr.startswith("_") and (inspect.isfunction(member) or isinstance(member, property)):
                        yield f"{info.name}.{name}.{attr}", member


REFERENCE = re.compile(r":(?:func|class|meth|mod|attr|data|exc):`~?([\w.]+)`|``(rodopt(?:\.\w+)+)")


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        try:
            for attr in parts[k:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


def test_docstrings_name_only_what_can_be_imported():
    """help(rodopt.solve) pointed to ``solve_variational``, which ``import rodopt`` does not
    give: every reference in a docstring is a full dotted name that imports."""
    bad = []
    for where, obj in _public():
        for match in REFERENCE.finditer(inspect.getdoc(obj) or ""):
            name = match.group(1) or match.group(2)
            if not name.startswith("rodopt.") or not _resolves(name):
                bad.append(f"{where}: {name}")
    assert not bad, "\n".join(bad)
    assert "rodopt.variational.solve_variational" in inspect.getdoc(rodopt.solve)
    assert _resolves("rodopt.variational.solve_variational") and not _resolves("rodopt.variational.no_such_thing")


def test_every_public_name_has_a_docstring():
    missing = [where for where, obj in _public() if not (inspect.getdoc(obj) or "").strip()
               or inspect.isclass(obj) and (obj.__doc__ or "").startswith(f"{obj.__name__}(")]  # a dataclass's signature
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_public_functions_have_type_hints():
    """Every parameter (but self, cls, *args and **kwargs) and every return is annotated."""
    unhinted = []
    variadic = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    for where, obj in _public():
        obj = obj.fget if isinstance(obj, property) else obj
        if inspect.isfunction(obj):
            sig = inspect.signature(obj)
            params = [p for name, p in sig.parameters.items() if name not in ("self", "cls") and p.kind not in variadic]
            if any(p.annotation is inspect.Parameter.empty for p in params):
                unhinted.append(f"{where}: parameters")
            if sig.return_annotation is inspect.Signature.empty and obj.__name__ != "__init__":
                unhinted.append(f"{where}: return")
    assert not unhinted, f"{len(unhinted)} public functions lacking hints:\n" + "\n".join(unhinted)


def test_the_readme_fast_loop_runs_and_matches_rodopt_solve():
    """The recipe as printed in the README, run as it is."""
    text = (ROOT / "README.md").read_text()
    block = text[text.index("**A fast loop.**"):]
    code = block[block.index("```python\n") + 10:block.index("```\n", block.index("```python\n") + 10)]
    space: dict = {}
    exec(compile(code, "README.md (fast loop)", "exec"), space)
    tips = np.array(space["tips"])
    assert len(tips) == 40
    last = space["s"]
    assert np.allclose(tips[-1], rodopt.solve(last).equilibrium.end_position, atol=1e-9)
