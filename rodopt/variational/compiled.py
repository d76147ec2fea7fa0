"""Generated C for a layout's problem, compiled once and cached on disk.

The NLP functions of a layout (objective and constraints, gradient, Jacobian, Hessian of the
Lagrangian; ``nlp.Problem``) are written out by CasADi's code generator, compiled with the
system C compiler into a shared library, and kept under ``$RODOPT_CACHE`` (default
``~/.cache/rodopt``), named by a hash of the layout, the CasADi version and the source of the
modules that define the functions. A later process loads the library in about a
millisecond instead of building the CasADi graph, and Ipopt then calls compiled code
instead of CasADi's virtual machine. The first solve of a layout pays the compilation
(about a second at small N; rodopt.codegen), so this is opted into: ``solver.compiled: true`` or
``solve_variational(..., compiled=True)``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import casadi as ca

from .. import codegen, constitutive
from .nlp import Layout, Problem, parameter_layout

log = logging.getLogger("rodopt.variational")

FUNCTIONS = ("nlp", "grad_f", "jac_g", "hess_lag")
MAX_ELEMENTS = 20000  # beyond this the sparsity index tables make compiling slower than it saves


def library_path(layout: Layout) -> Path:
    """The cached library of a layout's NLP functions (named by the layout and the sources
    that generate them)."""
    here = Path(__file__).parent
    files = [here / n for n in ("nlp.py", "elements.py", "compiled.py")] + constitutive.sources()
    return codegen.library_path("rod", repr(layout), files)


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
    nlp = ca.Function("nlp", [problem.x, problem.p], [problem.nlp["f"], problem.nlp["g"]], ["x", "p"], ["f", "g"])
    codegen.compile_library([nlp, *(problem.derivatives[n] for n in FUNCTIONS[1:])], target,
                            what=f"the problem of {problem.layout.elements} elements")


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
        except (OSError, codegen.CompileError) as e:
            log.warning("could not compile the problem (%s): using the CasADi graph", str(e).splitlines()[0])
            return problem
    return CompiledProblem(layout, path)
