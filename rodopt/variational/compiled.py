"""Generated C for a layout's problem, compiled once and cached on disk.

The NLP functions of a layout (objective and constraints, gradient, Jacobian, Hessian of the
Lagrangian; ``nlp.Problem``) are written out by CasADi's code generator, compiled with the
system C compiler into a shared library, and kept under ``$RODOPT_CACHE`` (default
``~/.cache/rodopt``), named by a hash of the layout, the CasADi version and the source of the
modules that define the functions. A later process loads the library in about a
millisecond instead of building the CasADi graph, and Ipopt then calls compiled code
instead of CasADi's virtual machine. The first solve of a layout pays the compilation
(about a second at small N), so this is opted into: ``solver.compiled: true`` or
``solve_variational(..., compiled=True)``.
"""

from __future__ import annotations

import hashlib
import logging
import os
from functools import lru_cache
from pathlib import Path

import casadi as ca

from .nlp import Layout, Problem, parameter_layout

log = logging.getLogger("rodopt.variational")

FUNCTIONS = ("nlp", "grad_f", "jac_g", "hess_lag")
MAX_ELEMENTS = 20000  # beyond this the sparsity index tables make compiling slower than it saves


def cache_dir() -> Path:
    return Path(os.environ.get("RODOPT_CACHE") or Path.home() / ".cache" / "rodopt")


@lru_cache(maxsize=None)
def _source_hash() -> str:
    here = Path(__file__).parent
    h = hashlib.sha256(ca.__version__.encode())
    for name in ("nlp.py", "elements.py", "compiled.py"):
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def library_path(layout: Layout) -> Path:
    key = hashlib.sha256(f"{_source_hash()}|{layout!r}".encode()).hexdigest()[:24]
    return cache_dir() / f"rod_{key}.so"


class CompiledProblem(Problem):
    """A Problem whose functions come from a compiled library (no CasADi graph is built)."""

    # An external function has no derivatives for CasADi to take: every one Ipopt needs is
    # given, and the multipliers of bounds (there are none) are not computed from a gradient.
    solver_options = {"no_nlp_grad": True, "calc_lam_x": False, "bound_consistency": False}

    def __init__(self, layout: Layout, library: Path):
        self.layout = layout
        self.params = parameter_layout(layout)
        self.library = library
        fns = {name: ca.external(name, str(library)) for name in FUNCTIONS}
        self.nlp = fns.pop("nlp")
        self.derivatives = fns
        self._solvers = {}


def _compile(problem: Problem, target: Path) -> None:
    import shutil
    import subprocess
    import tempfile

    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC)")
    nlp = ca.Function("nlp", [problem.x, problem.p], [problem.nlp["f"], problem.nlp["g"]], ["x", "p"], ["f", "g"])
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        gen = ca.CodeGenerator("rod.c", {"with_header": False})
        for fn in (nlp, *(problem.derivatives[n] for n in FUNCTIONS[1:])):
            gen.add(fn)
        gen.generate(tmp + os.sep)
        so = Path(tmp) / "rod.so"
        subprocess.run([compiler, "-O2", "-fPIC", "-shared", str(Path(tmp) / "rod.c"), "-o", str(so), "-lm"],
                       check=True, capture_output=True)
        os.replace(so, target)  # atomic: a concurrent process sees the whole library or none


def _called_process_error():
    import subprocess

    return subprocess.CalledProcessError


def compiled_problem(layout: Layout) -> Problem:
    """The layout's problem from the disk cache, compiling it first when it is not there.
    Falls back to the CasADi graph (with a warning) where compiling is not possible."""
    path = library_path(layout)
    if not path.exists():
        problem = Problem(layout)
        if layout.elements > MAX_ELEMENTS:
            log.info("not compiling %d elements (above %d): using the CasADi graph", layout.elements, MAX_ELEMENTS)
            return problem
        try:
            _compile(problem, path)
        except (OSError, RuntimeError, _called_process_error()) as e:
            log.warning("could not compile the problem (%s): using the CasADi graph", str(e).splitlines()[0])
            return problem
    return CompiledProblem(layout, path)
