"""The import rules of ARCHITECTURE.md: each layer imports only the layers below it.

Every ``import`` of every module under rodopt/ is read with ast, at module level and inside
functions and methods (a lazy import is still a dependency), relative imports resolved
against the importing module. Imports under ``if TYPE_CHECKING:`` are left out: they never
run, and under ``from __future__ import annotations`` a hint names a type without using it.
"""

from __future__ import annotations

import ast
import functools
import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "rodopt"

# Bottom to top. A unit (a subpackage, or a top-level module of rodopt) may import units of
# lower rank only; units of the same rank are peers and do not import each other.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundations", ("geometry", "references", "sections", "codegen", "cache", "threads", "reprs", "cluster", "block_ldlt", "band_inertia")),
    ("records", ("equilibrium",)),
    ("scene", ("scene",)),
    ("constitutive", ("constitutive",)),
    ("model", ("variational", "hamiltonian")),
    ("planar", ("planar",)),
    ("checks", ("checks", "stability", "summary")),
    ("procedures", ("continuation", "sensitivity", "study")),
    ("answer", ("answer",)),
    ("result", ("result",)),
    ("files", ("io",)),
    ("api", ("run", "fitting")),
    ("many", ("batch",)),
    ("edges", ("report", "render")),
    ("cli", ("cli",)),
    ("package", ("rodopt", "__main__")),
)
RANK = {unit: rank for rank, (_, units) in enumerate(LAYERS) for unit in units}

# The package root's version string is a constant defined before the root imports anything:
# the one name every layer may take from it.
ROOT_CONSTANTS = {"__version__"}

# Violations known and not fixed yet, as (importing module, imported module). Emptied as
# they are fixed; an entry that no longer occurs fails the test, so the list cannot go stale.
KNOWN: set[tuple[str, str]] = set()


@dataclass(frozen=True)
class Import:
    module: str  # the importing module, dotted
    target: str  # the imported module (or module.name for ``from pkg import name``)
    line: int
    lazy: bool  # inside a function


def module_name(path: Path, package: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports_of(path: Path, package: Path) -> list[Import]:
    """Every import made by the module at ``path`` (of the package or not), with where it is made."""
    name = module_name(path, package)
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    root = package.name
    found: list[Import] = []

    def visit(node: ast.AST, lazy: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking(child.test):
                for other in child.orelse:
                    visit_one(other, lazy)
                continue
            visit_one(child, lazy)

    def visit_one(node: ast.AST, lazy: bool) -> None:
        if isinstance(node, ast.Import):
            found.extend(Import(name, a.name, node.lineno, lazy) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == root:
                # ``from pkg import a, b``: a and b may be modules, so each counts as pkg.a
                found.extend(Import(name, target + "." + a.name, node.lineno, lazy) for a in node.names)
            else:
                found.append(Import(name, target, node.lineno, lazy))
        visit(node, lazy or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(path.read_text(), str(path)), False)
    return found


def unit_of(module: str) -> str:
    """The unit a dotted module belongs to: rodopt.scene.schema -> scene, rodopt.run -> run,
    rodopt (the package root) -> rodopt."""
    parts = module.split(".")
    return parts[0] if len(parts) == 1 else parts[1]


@functools.lru_cache(maxsize=8)
def all_imports(package: Path = PACKAGE) -> list[Import]:
    return [i for p in sorted(package.rglob("*.py")) for i in imports_of(p, package)]


def unit_graph(package: Path = PACKAGE) -> dict[str, dict[str, int]]:
    """unit -> {imported unit: number of import statements}, between different units."""
    graph: dict[str, dict[str, int]] = {}
    for imp in all_imports(package):
        a, b = unit_of(imp.module), unit_of(imp.target)
        constant = imp.target in {f"{package.name}.{c}" for c in ROOT_CONSTANTS}
        if imp.target.split(".")[0] == package.name and a != b and not constant:
            graph.setdefault(a, {}).setdefault(b, 0)
            graph[a][b] += 1
    return graph


def units_present(package: Path = PACKAGE) -> set[str]:
    out = {package.name}
    for p in package.iterdir():
        if p.is_dir() and (p / "__init__.py").exists():
            out.add(p.name)
        elif p.suffix == ".py" and p.stem != "__init__":
            out.add(p.stem)
    return out


def violations(package: Path = PACKAGE, rank: dict[str, int] = RANK) -> list[tuple[Import, str]]:
    """(import, why) for every import that goes up a layer or sideways to a peer."""
    out = []
    for imp in all_imports(package):
        if imp.target.split(".")[0] != package.name:
            continue
        a = unit_of(imp.module)
        b = unit_of(imp.target)
        if a == b:
            continue
        if imp.target in {f"{package.name}.{c}" for c in ROOT_CONSTANTS}:
            continue
        if a not in rank or b not in rank:
            out.append((imp, f"{a if a not in rank else b!r} is in no layer of ARCHITECTURE.md"))
        elif rank[b] > rank[a]:
            out.append((imp, f"{a} imports {b}, a higher layer"))
        elif rank[b] == rank[a]:
            out.append((imp, f"{a} imports its peer {b}"))
    return out


# Drawing, rendering and YAML belong to the edges: below ``io`` no module imports them, even
# lazily, except the scene loader reading YAML.
EDGE_LIBRARIES = ("matplotlib", "pyvista", "vtk", "vtkmodules", "ruamel", "yaml")
EDGE_EXCEPTIONS = {("rodopt.scene.loader", "ruamel")}


def edge_library_imports(package: Path = PACKAGE, rank: dict[str, int] = RANK) -> list[tuple[Import, str]]:
    """Imports of plotting, rendering or YAML libraries below the edges."""
    out = []
    for imp in all_imports(package):
        lib = imp.target.split(".")[0]
        if lib in EDGE_LIBRARIES and (imp.module, lib) not in EDGE_EXCEPTIONS:
            unit = unit_of(imp.module)
            if rank.get(unit, len(LAYERS)) < rank["io"]:
                out.append((imp, f"{unit} imports {lib}: drawing, rendering and YAML belong to io, report, render, cli"))
    return out


def broad_excepts(package: Path = PACKAGE, rank: dict[str, int] = RANK) -> list[tuple[str, int]]:
    """(module, line) of every ``except:``, ``except Exception`` or ``except BaseException``
    below the edges that does not raise again (cleaning up and re-raising is fine) and does
    not say why it must catch everything (``# noqa: BLE001 - <reason>`` on its line, as where
    one item's failure is that item's output): elsewhere it would turn a programming error
    into a result."""
    out = []
    for path in sorted(package.rglob("*.py")):
        module = module_name(path, package)
        if rank.get(unit_of(module), len(LAYERS)) >= rank["report"]:
            continue
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text, str(path))):
            if isinstance(node, ast.ExceptHandler):
                names = node.type.elts if isinstance(node.type, ast.Tuple) else [node.type]
                reraised = isinstance(node.body[-1], ast.Raise) and node.body[-1].exc is None
                justified = re.search(r"#\s*noqa: BLE001\s*-\s*\w", lines[node.lineno - 1]) is not None
                if not reraised and not justified and any(n is None or (isinstance(n, ast.Name) and n.id in ("Exception", "BaseException"))
                                        for n in names):
                    out.append((module, node.lineno))
    return out


def _describe(found: list[tuple[Import, str]]) -> str:
    return "\n".join(f"  {i.module}:{i.line} imports {i.target}{' (in a function)' if i.lazy else ''}: {why}"
                     for i, why in found)


def test_every_unit_is_in_a_layer():
    missing = units_present() - set(RANK)
    assert not missing, f"place these in a layer of ARCHITECTURE.md and tests/test_layers.py: {sorted(missing)}"


def test_architecture_names_every_unit():
    text = (ROOT / "ARCHITECTURE.md").read_text()
    unnamed = [u for u in RANK if u not in ("rodopt", "__main__") and not re.search(rf"`{u}(/|\.py)?`", text)]
    assert not unnamed, f"ARCHITECTURE.md does not place {unnamed}"


def test_no_layer_imports_a_higher_one():
    found = [(i, why) for i, why in violations() if (i.module, i.target) not in KNOWN]
    assert not found, "imports against ARCHITECTURE.md:\n" + _describe(found)


def test_no_drawing_or_yaml_below_the_edges():
    found = [(i, why) for i, why in edge_library_imports() if (i.module, i.target.split(".")[0]) not in KNOWN]
    assert not found, "imports against ARCHITECTURE.md:\n" + _describe(found)


def test_only_the_edges_catch_everything():
    """Below report, render and cli a handler names the exceptions it expects."""
    assert not broad_excepts()


def test_known_violations_still_occur():
    now = {(i.module, i.target) for i, _ in violations()}
    now |= {(i.module, i.target.split(".")[0]) for i, _ in edge_library_imports()}
    fixed = KNOWN - now
    assert not fixed, f"fixed: remove from KNOWN {sorted(fixed)}"


# -- the checker can fail ----------------------------------------------------------------


def _fake_package(tmp_path: Path, files: dict[str, str]) -> Path:
    pkg = tmp_path / "rodopt"
    for rel, text in files.items():
        p = pkg / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        for d in [p.parent, *p.parent.parents]:
            if d == pkg.parent:
                break
            (d / "__init__.py").touch()
        p.write_text(text)
    return pkg


def test_an_upward_import_is_caught(tmp_path):
    pkg = _fake_package(tmp_path, {
        "geometry/fake.py": "from ..report import html\n",
        "scene/fake.py": "def f():\n    from rodopt.cli import main\n    return main\n",
        "variational/fake.py": "class A:\n    def g(self):\n        import rodopt.continuation.sweep\n",
        "checks/fake.py": "from .. import study\n",
        "report/fine.py": "from ..scene import schema\nfrom . import html\n",
    })
    found = {(i.module, i.target, i.lazy) for i, _ in violations(pkg)}
    assert found == {
        ("rodopt.geometry.fake", "rodopt.report", False),
        ("rodopt.scene.fake", "rodopt.cli", True),
        ("rodopt.variational.fake", "rodopt.continuation.sweep", True),
        ("rodopt.checks.fake", "rodopt.study", False),
    }


def test_drawing_below_the_edges_is_caught(tmp_path):
    pkg = _fake_package(tmp_path, {
        "continuation/fake.py": "def plot():\n    import matplotlib.pyplot as plt\n    return plt\n",
        "scene/colour.py": "from matplotlib.colors import to_hex\n",
        "scene/loader.py": "from ruamel.yaml import YAML\n",
        "report/plots.py": "import matplotlib\n",
    })
    found = sorted((i.module, i.target) for i, _ in edge_library_imports(pkg))
    assert found == [("rodopt.continuation.fake", "matplotlib.pyplot"), ("rodopt.scene.colour", "matplotlib.colors")]


def test_a_broad_except_is_caught(tmp_path):
    pkg = _fake_package(tmp_path, {
        "study/fake.py": "try:\n    pass\nexcept Exception:\n    pass\n",
        "checks/fake.py": "def f():\n    try:\n        pass\n    except (ValueError, BaseException):\n        pass\n",
        "scene/fake.py": "try:\n    pass\nexcept:\n    pass\n",
        "variational/fine.py": "try:\n    pass\nexcept (RuntimeError, ValueError):\n    pass\n",
        "cli/fine.py": "try:\n    pass\nexcept Exception:\n    pass\n",
        "io/fine.py": "try:\n    pass\nexcept BaseException:\n    print('clean up')\n    raise\n",
        "study/said.py": "try:\n    pass\nexcept Exception:  # noqa: BLE001 - one item's failure is its output\n    pass\n",
        "study/unsaid.py": "try:\n    pass\nexcept Exception:  # noqa: BLE001\n    pass\n",
    })
    assert sorted(broad_excepts(pkg)) == [("rodopt.checks.fake", 4), ("rodopt.scene.fake", 3), ("rodopt.study.fake", 3),
                                          ("rodopt.study.unsaid", 3)]


def test_peers_and_unplaced_units_are_caught(tmp_path):
    pkg = _fake_package(tmp_path, {
        "hamiltonian/fake.py": "from ..variational import solve\n",
        "newthing/__init__.py": "from ..geometry import quaternion\n",
    })
    why = sorted(w for _, w in violations(pkg))
    assert why == ["'newthing' is in no layer of ARCHITECTURE.md", "hamiltonian imports its peer variational"]


def test_type_only_imports_and_the_version_are_not_dependencies(tmp_path):
    pkg = _fake_package(tmp_path, {
        "geometry/hinted.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..result import Result\n"
                               "else:\n    from ..cli import main\n"),
        "scene/versioned.py": "def v():\n    from .. import __version__\n    return __version__\n",
    })
    found = [(i.module, i.target) for i, _ in violations(pkg)]
    assert found == [("rodopt.geometry.hinted", "rodopt.cli")]


def test_each_unit_in_one_layer():
    flat = [u for _, units in LAYERS for u in units]
    assert sorted(flat) == sorted(set(flat))


if __name__ == "__main__":  # python tests/test_layers.py: the graph between units, bottom to top
    g = unit_graph()
    for unit in sorted(g, key=lambda u: (RANK.get(u, -1), u)):
        print(f"{unit:>13} -> " + ", ".join(f"{b} ({n})" for b, n in sorted(g[unit].items(), key=lambda x: (RANK.get(x[0], -1), x[0]))))
