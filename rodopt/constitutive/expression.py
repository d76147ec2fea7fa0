"""A strain energy given as an expression (``rod.energy``), for any strictly convex W(w, s).

The expression tree (rodopt.scene.energy, parsed from a whitelist) becomes CasADi SX, so the
element energy, its gradient and Hessian are exact derivatives, as for the quadratic. k =
(K1, K2, K3, s, parameters...) per point; the dimensionless form (``scaled``) appends
(length, stiffness) and is W~(w~) = (l^2/K0) W(w~/l), which leaves every formula in (7.159)
as it is in the scaled shooting.

phi = (dW/dw)^-1 (7.150) has no closed form. Inside CasADi graphs it is Newton on
dW/dw(w) = v: a starting guess from a few damped Newton steps (Armijo on the convex potential
W(w) - v.w, steps capped to double |w| at most), written out in SX as its own function with
no derivatives, then CasADi's ``fast_newton`` rootfinder, which finishes with full Newton
steps, generates C (the compiled rk8 route) and is differentiated by the implicit function
theorem: dphi/dv = (d2W/dw2)^-1 at the root, exact. At a quadratic W the first step is the
root (by division where the Hessian is diagonal) and nothing moves it afterwards. In numpy,
phi is the same damped Newton run to convergence.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from ..scene import energy as expr
from ..scene.supports import ISOTROPY_RTOL
from .law import Law, solve3, solve3_sx

CASADI_FUNCTIONS = {name: getattr(ca, name) for name in expr.FUNCTIONS}
GUESS_ITERATIONS = 8  # damped Newton steps before the rootfinder's full ones
ROOT_ITERATIONS = 40
ROOT_TOL = 1e-13  # on (dW/dw - v) / |v|_1: relative to the moment
ARMIJO = 1e-4
ROUNDING = 64 * np.finfo(float).eps  # relative size of the rounding of W(w) - v.w
NUMPY_ITERATIONS = 200
EPS = np.finfo(float).eps


@dataclass(frozen=True)
class Expression(Law):
    """A strain energy W(w, s) given as an expression (rod.energy) and its parameters' names;
    k = (K1, K2, K3, s, parameters...) per point (with (length, stiffness) appended in the
    dimensionless form)."""
    text: str
    parameters: tuple[str, ...] = ()
    dimensionless: bool = False  # k ends with (length, stiffness)
    kind = "expression"
    explicit = False

    @property
    def size(self) -> int:
        return 4 + len(self.parameters) + (2 if self.dimensionless else 0)

    @cached_property
    def tree(self):
        return expr.parse(self.text, self.parameters)

    def scaled(self) -> "Expression":
        return replace(self, dimensionless=True)

    def rows(self, diagonal: np.ndarray, coupling: np.ndarray, s: np.ndarray, parameters: dict, scale: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
        diagonal = np.asarray(diagonal, float)
        n = len(diagonal)
        cols = [diagonal, np.reshape(np.asarray(s, float), (n, 1))]
        cols += [np.full((n, 1), float(parameters[name])) for name in self.parameters]
        if self.dimensionless:
            cols.append(np.tile(np.asarray(scale, float), (n, 1)))
        return np.hstack(cols)

    def diagonal(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k)
        return k[..., :3] / k[..., -1:] if self.dimensionless else k[..., :3]

    def env(self, k: np.ndarray) -> dict:
        """The expression's names bound to the columns of k (SX or numpy rows)."""
        out = {name: k[..., i] if isinstance(k, np.ndarray) else k[i] for i, name in enumerate(expr.MATERIAL + (expr.ARC,))}
        for j, name in enumerate(self.parameters):
            out[name] = k[..., 4 + j] if isinstance(k, np.ndarray) else k[4 + j]
        return out

    def _units(self, k):
        """(length, stiffness) of the dimensionless form; (1, 1) for the physical one."""
        if not self.dimensionless:
            return 1.0, 1.0
        n = self.size
        return (k[..., n - 2], k[..., n - 1]) if isinstance(k, np.ndarray) else (k[n - 2], k[n - 1])

    # -- symbolic ---------------------------------------------------------------------------
    def _energy_expr(self, w, k):
        length, stiffness = self._units(k)
        wp = w / length if self.dimensionless else w
        env = self.env(k)
        env.update({name: wp[i] for i, name in enumerate(expr.STRAINS)})
        W = expr.evaluate(self.tree, env, CASADI_FUNCTIONS)
        return (length * length / stiffness) * W if self.dimensionless else W

    def energy_sx(self, w: ca.SX, k: ca.SX, h: float | ca.SX = 1.0) -> ca.SX:
        return h * _functions(self)["W"](w, k)

    def moment_sx(self, w: ca.SX, k: ca.SX) -> ca.SX:
        return _functions(self)["dW"](w, k)

    def strain_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return _functions(self)["phi"](v, k)

    def conjugate_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        w = self.strain_sx(v, k)
        return ca.dot(v, w) - _functions(self)["W"](w, k)

    def energy_at_moment_sx(self, v: ca.SX, k: ca.SX) -> ca.SX:
        return _functions(self)["W"](self.strain_sx(v, k), k)

    # -- numpy ------------------------------------------------------------------------------
    def _jets(self, w, k):
        w, k = np.asarray(w, float), np.asarray(k, float)
        length, stiffness = self._units(k)
        if not self.dimensionless:
            return expr.jets(self.tree, w, self.env(k))
        length, stiffness = np.asarray(length)[..., None], np.asarray(stiffness)[..., None]
        W, g, H = expr.jets(self.tree, w / length, self.env(k))
        return (length[..., 0] ** 2 / stiffness[..., 0]) * W, (length / stiffness) * g, H / stiffness[..., None]

    def energy(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        w, k = np.asarray(w, float), np.asarray(k, float)
        if not self.dimensionless:
            return expr.values(self.tree, w, self.env(k))
        length, stiffness = self._units(k)
        return (length**2 / stiffness) * expr.values(self.tree, w / np.asarray(length)[..., None], self.env(k))

    def moment(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return self._jets(w, k)[1]

    def hessian(self, w: np.ndarray, k: np.ndarray) -> np.ndarray:
        return self._jets(w, k)[2]

    def strain(self, v: np.ndarray, k: np.ndarray) -> np.ndarray:
        """phi(v) by damped Newton (Armijo on W(w) - v.w), to rounding."""
        v = np.asarray(v, float)
        k = np.broadcast_to(np.asarray(k, float), v.shape[:-1] + (self.size,))
        x = np.zeros_like(v)
        W, g, H = self._jets(x, k)
        active = np.ones(v.shape[:-1], bool)
        with np.errstate(all="ignore"):
            for _ in range(NUMPY_ITERATIONS):
                r = g - v
                scale = np.maximum(np.max(np.abs(v), -1), np.max(np.abs(g), -1))
                active &= ~(np.max(np.abs(r), -1) <= 8 * EPS * scale)
                if not np.any(active):
                    break
                d = -solve3(H, r)
                d = np.where(active[..., None] & np.isfinite(d), d, 0.0)
                phi0 = W - np.sum(v * x, -1)
                slope = np.sum(r * d, -1)
                # where the decrease Newton promises is rounding, Phi cannot judge a step: take it
                noise = ROUNDING * (np.abs(W) + np.abs(np.sum(v * x, -1)))
                full = -slope <= noise
                t = np.ones(v.shape[:-1])
                for _ in range(60):
                    xt = x + t[..., None] * d
                    ok = full | (self.energy(xt, k) - np.sum(v * xt, -1) <= phi0 + ARMIJO * t * slope)
                    if np.all(ok | ~active):
                        break
                    t = np.where(ok, t, 0.5 * t)
                step = t[..., None] * d
                # a step below rounding: as close as this arithmetic gets
                active &= ~(np.max(np.abs(step), -1) <= 4 * EPS * np.max(np.abs(x), -1))
                x = x + step
                W, g, H = self._jets(x, k)
        return x

    def inverse_residual(self, v: np.ndarray, k: np.ndarray) -> float:
        v = np.atleast_2d(np.asarray(v, float))
        k = np.broadcast_to(np.asarray(k, float), v.shape[:-1] + (self.size,))
        w = np.asarray(_functions(self)["phi"].map(len(v))(v.T, k.T)).T
        with np.errstate(all="ignore"):
            res = np.max(np.abs(self.moment(w, k) - v), -1) / np.maximum(np.max(np.abs(v), -1), 1e-300)
        return float(np.max(np.where(np.isfinite(res), res, np.inf), initial=0.0))

    def isotropic(self, k: np.ndarray, radius: float = 1.0) -> bool:
        """At strains up to ``radius`` (in the rows' units: 1/L physical, 1 dimensionless)."""
        rows = np.unique(np.atleast_2d(np.asarray(k, float)), axis=0)[:, None, :]  # (n, 1, P)
        length = self._units(rows)[0]
        return expr.isotropic(self.tree, self.env(rows), radius / length, ISOTROPY_RTOL)

    def describe(self) -> str:
        return f"expression: W = {self.text}"


def _guess_function(law: Expression, F: dict) -> ca.Function:
    """A start for the rootfinder: GUESS_ITERATIONS damped Newton steps from w = 0, frozen once
    the residual is rounding. Never differentiated (the rootfinder's derivative is the IFT's)."""
    v, k = ca.SX.sym("v", 3), ca.SX.sym("k", law.size)
    x = ca.SX.zeros(3)

    def potential(z):
        return F["W"](z, k) - ca.dot(v, z)

    tol = 1e-14 * (ca.norm_inf(v) + 1e-300)
    for _ in range(GUESS_ITERATIONS):
        r = F["dW"](x, k) - v
        d = -solve3_sx(F["d2W"](x, k), r)
        cap = 1 + 2 * ca.norm_2(x)
        capped = d * ca.fmin(1, cap / (ca.norm_2(d) + 1e-300))
        base = potential(x)
        noise = ROUNDING * (ca.fabs(F["W"](x, k)) + ca.fabs(ca.dot(v, x)))
        step = capped / 16
        for cand in (capped / 4, capped, d / 2):  # the last that passes wins: full steps first
            step = ca.if_else(potential(x + cand) <= base + ARMIJO * ca.dot(r, cand), cand, step)
        full = ca.logic_or(potential(x + d) <= base + ARMIJO * ca.dot(r, d), -ca.dot(r, d) <= noise)
        step = ca.if_else(full, d, step)
        x = ca.if_else(ca.norm_inf(r) <= tol, x, x + step)
    return ca.Function(f"phi_guess", [v, k], [x], ["v", "k"], ["w"],
                       {"never_inline": True, "is_diff_in": [False, False], "is_diff_out": [False]})


@lru_cache(maxsize=None)
def _functions(law: Expression) -> dict[str, ca.Function]:
    w, k = ca.SX.sym("w", 3), ca.SX.sym("k", law.size)
    W = law._energy_expr(w, k)
    dW = ca.gradient(W, w)
    H, _ = ca.hessian(W, w)
    F = {"W": ca.Function("W", [w, k], [W]), "dW": ca.Function("dW", [w, k], [dW]),
         "d2W": ca.Function("d2W", [w, k], [H])}
    guess = _guess_function(law, F)
    v, p = ca.SX.sym("v", 3), ca.SX.sym("p", 3 + law.size)
    # relative to the moment (or to 1e-8 of the stiffness, near v = 0), by a power of two: the
    # implicit-function derivative is then H^-1 itself, without rounding
    K = p[3:6] / p[-1] if law.dimensionless else p[3:6]
    unit = 2 ** ca.floor(ca.log(ca.norm_1(p[:3]) + 1e-8 * ca.sum1(K)) / np.log(2))
    residual = ca.Function("moment_residual", [w, p], [(F["dW"](w, p[3:]) - p[:3]) / unit])
    root = ca.rootfinder("phi_newton", "fast_newton", residual,
                         {"abstol": ROOT_TOL, "abstolStep": 1e-15, "max_iter": ROOT_ITERATIONS})
    kk = ca.SX.sym("k", law.size)
    F["phi"] = ca.Function("phi", [v, kk], [root(guess(v, kk), ca.vertcat(v, kk))], ["v", "k"], ["w"])
    return F
