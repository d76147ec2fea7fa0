"""A strain energy W(w, s) written as text (``rod.energy.expression``), parsed safely.

The text is read by Python's own parser (``ast.parse``, mode ``eval``) and the tree is walked
with an explicit whitelist: numbers, the names ``w1 w2 w3`` (the strain deviations
w = u - u^), ``s``, ``K1 K2 K3`` (the diagonal of ``rod.stiffness`` at s) and the scene's
named parameters, the operators ``+ - * / **`` and one-argument calls of ``sqrt exp log sin
cos tanh cosh sinh``. Nothing is ever evaluated by Python: the tree becomes nested tuples,
which ``evaluate`` turns into numbers with whichever arithmetic it is given (numpy here,
CasADi in rodopt.constitutive). ``jets`` evaluates W with its exact gradient and Hessian in w
(second-order forward differentiation in numpy), which the validation of (7.148) and of
strict convexity needs before any solve.
"""

from __future__ import annotations

import ast
import difflib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

STRAINS = ("w1", "w2", "w3")
MATERIAL = ("K1", "K2", "K3")
ARC = "s"
RESERVED = STRAINS + MATERIAL + (ARC,)
FUNCTIONS = ("sqrt", "exp", "log", "sin", "cos", "tanh", "cosh", "sinh")
MAX_LENGTH = 4000

_BINARY = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}
_HINT = "only numbers, names, + - * / ** and " + ", ".join(FUNCTIONS) + " of one argument are allowed"
_NOT_ALLOWED = {
    ast.Attribute: "attribute access ('.') is not allowed",
    ast.Subscript: "subscripts ('[...]') are not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.Compare: "comparisons are not allowed (W must be smooth)",
    ast.BoolOp: "'and'/'or' are not allowed",
    ast.IfExp: "conditional expressions are not allowed (W must be smooth)",
    ast.NamedExpr: "':=' is not allowed",
    ast.Starred: "'*' unpacking is not allowed",
    ast.JoinedStr: "strings are not allowed",
    ast.List: "lists are not allowed",
    ast.Tuple: "tuples are not allowed",
    ast.Dict: "dicts are not allowed",
    ast.Set: "sets are not allowed",
    ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed",
    ast.YieldFrom: "yield is not allowed",
}


class ExpressionError(ValueError):
    """The text is not an allowed expression; the message says why in one line."""


def _suggest(name: str, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _tree(node: ast.AST, names: frozenset[str]):
    if isinstance(node, ast.Expression):
        return _tree(node.body, names)
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ExpressionError(f"{node.value!r} is not a number ({_HINT})")
        return ("num", float(node.value))
    if isinstance(node, ast.Name):
        if node.id not in names:
            if node.id in FUNCTIONS:
                raise ExpressionError(f"{node.id!r} is a function: call it with one argument, {node.id}(...)")
            raise ExpressionError(f"unknown name {node.id!r}{_suggest(node.id, names)}; known: {', '.join(sorted(names))}")
        return ("name", node.id)
    if isinstance(node, ast.BinOp):
        op = _BINARY.get(type(node.op))
        if op is None:
            if isinstance(node.op, ast.BitXor):
                raise ExpressionError("'^' is not a power: write ** (w1**2)")
            raise ExpressionError(f"the operator {type(node.op).__name__} is not allowed ({_HINT})")
        return (op, _tree(node.left, names), _tree(node.right, names))
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, ast.USub):
            return ("neg", _tree(node.operand, names))
        if isinstance(node.op, ast.UAdd):
            return _tree(node.operand, names)
        raise ExpressionError(f"the operator {type(node.op).__name__} is not allowed ({_HINT})")
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExpressionError(_NOT_ALLOWED.get(type(node.func), f"only the functions {', '.join(FUNCTIONS)} may be called"))
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise ExpressionError(f"unknown function {fname!r}{_suggest(fname, FUNCTIONS)}; known: {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ExpressionError(f"{fname} takes exactly one argument, {fname}(x)")
        return ("call", fname, _tree(node.args[0], names))
    why = _NOT_ALLOWED.get(type(node))
    raise ExpressionError(why or f"{type(node).__name__} is not allowed ({_HINT})")


@lru_cache(maxsize=256)
def parse(text: str, parameters: tuple[str, ...] = ()):
    """The expression tree of ``text`` (nested tuples), or ExpressionError naming what is wrong."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError("expected the strain energy W as text, e.g. '0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2)'")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the expression is {len(text)} characters long; at most {MAX_LENGTH}")
    try:
        node = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ExpressionError(f"not an expression: {e.msg} at column {e.offset}") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExpressionError("the expression is nested too deeply") from None
    try:
        return _tree(node, frozenset(RESERVED + tuple(parameters)))
    except RecursionError:
        raise ExpressionError("the expression is nested too deeply") from None


def names_in(tree: tuple) -> set[str]:
    """The names a tree reads."""
    if tree[0] == "name":
        return {tree[1]}
    if tree[0] == "num":
        return set()
    return set().union(*(names_in(t) for t in tree[1:] if isinstance(t, tuple)))


def check_parameter_name(name: str) -> None:
    """Raise ExpressionError where ``name`` cannot name a parameter of an energy expression (not
    an identifier, starting with _, or reserved: a strain, s, or a function)."""
    if not isinstance(name, str) or not name.isidentifier() or name.startswith("_"):
        raise ExpressionError(f"{name!r} is not a parameter name (letters, digits and _, not starting with a digit or _)")
    if name in RESERVED or name in FUNCTIONS:
        raise ExpressionError(f"{name!r} is reserved ({', '.join(RESERVED + FUNCTIONS)}); choose another parameter name")


def evaluate(tree: tuple, env: dict, functions: dict) -> object:
    """The value of a tree with the names of ``env`` and the functions of ``functions``, in
    whatever arithmetic those values carry (floats, numpy arrays, CasADi, jets)."""
    kind = tree[0]
    if kind == "num":
        return np.float64(tree[1])  # numpy arithmetic between numbers: overflow is inf, never an exception
    if kind == "name":
        return env[tree[1]]
    if kind == "neg":
        return -evaluate(tree[1], env, functions)
    if kind == "call":
        return functions[tree[1]](evaluate(tree[2], env, functions))
    a, b = evaluate(tree[1], env, functions), evaluate(tree[2], env, functions)
    if kind == "add":
        return a + b
    if kind == "sub":
        return a - b
    if kind == "mul":
        return a * b
    if kind == "div":
        return a / b
    return a**b


# -- second-order forward differentiation in numpy ----------------------------------------------


@dataclass(frozen=True)
class Jet:
    """A value f(w) with its gradient g (..., 3) and Hessian H (..., 3, 3) in the strains."""

    f: np.ndarray
    g: np.ndarray
    H: np.ndarray

    __array_ufunc__ = None  # numpy scalars and arrays defer to the operators below

    @staticmethod
    def variable(w: np.ndarray, i: int) -> "Jet":
        """The strain w_i as a Jet: its value, gradient e_i and zero Hessian."""
        w = np.asarray(w, float)
        g = np.zeros(w.shape[:-1] + (3,))
        g[..., i] = 1.0
        return Jet(w[..., i], g, np.zeros(w.shape[:-1] + (3, 3)))

    def _chain(self, f, d1, d2) -> "Jet":
        """phi(self) for a scalar function with values f, phi' = d1, phi'' = d2."""
        g = d1[..., None] * self.g
        H = d1[..., None, None] * self.H + d2[..., None, None] * (self.g[..., :, None] * self.g[..., None, :])
        return Jet(f, g, H)

    def __add__(self, o):
        if isinstance(o, Jet):
            return Jet(self.f + o.f, self.g + o.g, self.H + o.H)
        return Jet(self.f + o, self.g, self.H)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.f, -self.g, -self.H)

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if not isinstance(o, Jet):
            o = np.asarray(o, float)
            return Jet(self.f * o, o[..., None] * self.g, o[..., None, None] * self.H)
        outer = self.g[..., :, None] * o.g[..., None, :]
        return Jet(self.f * o.f, o.f[..., None] * self.g + self.f[..., None] * o.g,
                   o.f[..., None, None] * self.H + self.f[..., None, None] * o.H + outer + np.swapaxes(outer, -1, -2))

    __rmul__ = __mul__

    def reciprocal(self) -> "Jet":
        """1/f as a Jet (chain rule)."""
        r = 1.0 / self.f
        return self._chain(r, -r * r, 2 * r * r * r)

    def __truediv__(self, o):
        if isinstance(o, Jet):
            return self * o.reciprocal()
        return self * (1.0 / np.asarray(o, float))

    def __rtruediv__(self, o):
        return self.reciprocal() * o

    def __pow__(self, o):
        if isinstance(o, Jet):
            return exp(o * log(self))
        c = float(o)
        if c == 0:
            return Jet(np.ones_like(self.f), np.zeros_like(self.g), np.zeros_like(self.H))
        if c == 1:
            return self
        if c == 2:
            return self * self
        return self._chain(self.f**c, c * self.f ** (c - 1), c * (c - 1) * self.f ** (c - 2))

    def __rpow__(self, o):
        return exp(self * np.log(np.asarray(o, float)))


def _unary(f, d1, d2):
    def apply(x: np.ndarray | float | Jet) -> np.ndarray | Jet:
        if not isinstance(x, Jet):
            return f(np.asarray(x, float))
        return x._chain(f(x.f), d1(x.f), d2(x.f))

    apply.__name__ = apply.__qualname__ = f.__name__
    apply.__doc__ = f"{f.__name__} of a number, an array or a Jet (its gradient and Hessian by the chain rule)."
    return apply


exp = _unary(np.exp, np.exp, np.exp)
log = _unary(np.log, lambda x: 1.0 / x, lambda x: -1.0 / (x * x))
JET_FUNCTIONS = {
    "sqrt": _unary(np.sqrt, lambda x: 0.5 / np.sqrt(x), lambda x: -0.25 / (x * np.sqrt(x))),
    "exp": exp,
    "log": log,
    "sin": _unary(np.sin, np.cos, lambda x: -np.sin(x)),
    "cos": _unary(np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)),
    "tanh": _unary(np.tanh, lambda x: 1.0 / np.cosh(x) ** 2, lambda x: -2 * np.tanh(x) / np.cosh(x) ** 2),
    "cosh": _unary(np.cosh, np.sinh, np.cosh),
    "sinh": _unary(np.sinh, np.cosh, np.sinh),
}
NUMPY_FUNCTIONS = {name: getattr(np, name) for name in FUNCTIONS}


def jets(tree: tuple, w: np.ndarray, env: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """W, dW/dw (..., 3) and d2W/dw2 (..., 3, 3) at strains w (..., 3); ``env`` holds s, K1..K3
    and the parameters (numbers or arrays broadcasting against w[..., 0])."""
    w = np.asarray(w, float)
    full = dict(env)
    for i, name in enumerate(STRAINS):
        full[name] = Jet.variable(w, i)
    with np.errstate(all="ignore"):
        out = evaluate(tree, full, JET_FUNCTIONS)
    if not isinstance(out, Jet):  # W does not depend on w at all
        shape = np.broadcast_shapes(w.shape[:-1], np.shape(out))
        return np.broadcast_to(np.asarray(out, float), shape), np.zeros(shape + (3,)), np.zeros(shape + (3, 3))
    shape = np.broadcast_shapes(w.shape[:-1], np.shape(out.f))
    return (np.broadcast_to(out.f, shape), np.broadcast_to(out.g, shape + (3,)),
            np.broadcast_to(out.H, shape + (3, 3)))


def values(tree: tuple, w: np.ndarray, env: dict) -> np.ndarray:
    """W alone at strains w (..., 3)."""
    w = np.asarray(w, float)
    full = dict(env)
    for i, name in enumerate(STRAINS):
        full[name] = w[..., i]
    with np.errstate(all="ignore"):
        out = np.asarray(evaluate(tree, full, NUMPY_FUNCTIONS), float)
    return np.broadcast_to(out, np.broadcast_shapes(w.shape[:-1], out.shape))


def rotated_about_d3(w: np.ndarray, angle: float) -> np.ndarray:
    """The strains w with (w1, w2) turned by ``angle`` about d3 (w3 unchanged): the isotropy test's rotation."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * w[..., 0] - s * w[..., 1], s * w[..., 0] + c * w[..., 1], w[..., 2]], -1)


def isotropic(tree: tuple, env: dict, radius: float | np.ndarray, rtol: float) -> bool:
    """Whether W is unchanged by rotations of (w1, w2) (the spin about d3 is then a symmetry):
    checked at fixed sample strains up to ``radius`` and several angles, to ``rtol`` relative
    (rodopt.scene.supports.ISOTROPY_RTOL).
    ``env`` may hold arrays (n, 1) of several material points at once."""
    w = np.random.default_rng(7).uniform(-1, 1, size=(24, 3)) * np.asarray(radius)[..., None]
    base = values(tree, w, env)
    scale = np.max(np.abs(base), -1, keepdims=True)
    for angle in (0.3, 1.1, 2.5, np.pi / 2):
        turned = values(tree, rotated_about_d3(w, angle), env)
        if not np.all(np.abs(turned - base) <= rtol * (np.abs(base) + scale)):
            return False
    return True
