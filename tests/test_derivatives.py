"""The NLP's structured derivatives against finite differences and CasADi's own AD."""

import casadi as ca
import numpy as np
import pytest

from rodopt.variational.nlp import Layout, Problem

LAYOUTS = [
    Layout(6, True, False, (0, 2), 3, (2,)),
    Layout(5, False, False, (0, 1, 2), None, (0,)),
    Layout(7, True, True, (1,)),
    Layout(4, False, True, (), 2, (1, 3)),
]


def _random_point(problem, rng):
    lay = problem.layout
    x = rng.normal(size=lay.n_x)
    p = rng.normal(size=problem.params.size)
    p[problem.params.offsets["h"]] = rng.uniform(0.1, 0.3, lay.elements)
    p[problem.params.offsets["material"]] = rng.uniform(0.5, 2.0, 3 * lay.elements)
    return x, p


@pytest.mark.parametrize("layout", LAYOUTS, ids=str)
def test_gradient_and_jacobian_against_finite_differences(layout):
    rng = np.random.default_rng(3)
    problem = Problem(layout)
    x, p = _random_point(problem, rng)
    f_of = lambda z: float(problem.evaluate(z, p)[0])  # noqa: E731
    g_of = lambda z: np.asarray(problem.evaluate(z, p)[1]).ravel()  # noqa: E731
    _, grad = problem.derivatives["grad_f"](x, p)
    _, jac = problem.derivatives["jac_g"](x, p)
    grad, jac = np.asarray(grad).ravel(), np.asarray(ca.densify(jac))
    eps = 1e-6
    fd_grad = np.array([(f_of(x + eps * e) - f_of(x - eps * e)) / (2 * eps) for e in np.eye(len(x))])
    fd_jac = np.stack([(g_of(x + eps * e) - g_of(x - eps * e)) / (2 * eps) for e in np.eye(len(x))], 1)
    scale = max(1.0, np.abs(fd_grad).max())
    assert np.max(np.abs(grad - fd_grad)) < 1e-6 * scale
    assert np.max(np.abs(jac - fd_jac)) < 1e-6 * max(1.0, np.abs(fd_jac).max())


@pytest.mark.parametrize("layout", LAYOUTS, ids=str)
def test_hessian_against_casadi_ad_and_finite_differences(layout):
    rng = np.random.default_rng(5)
    problem = Problem(layout)
    x, p = _random_point(problem, rng)
    lam_f, lam_g = rng.normal(), rng.normal(size=layout.n_g)
    X = problem.x
    lagrangian = lam_f * problem.nlp["f"] + ca.dot(ca.DM(lam_g), problem.nlp["g"])
    auto = ca.Function("h", [X, problem.p], [ca.triu(ca.hessian(lagrangian, X)[0])])(x, p)
    mine = problem.derivatives["hess_lag"](x, p, lam_f, lam_g)
    assert mine.sparsity().is_triu()
    assert np.max(np.abs(np.asarray(ca.densify(mine - auto)))) < 1e-12 * max(1.0, np.abs(np.asarray(ca.densify(auto))).max())
    # and the gradient of the Lagrangian differentiated numerically
    grad_l = ca.Function("gl", [X, problem.p], [ca.gradient(lagrangian, X)])
    eps = 1e-6
    fd = np.stack([np.asarray(grad_l(x + eps * e, p) - grad_l(x - eps * e, p)).ravel() / (2 * eps) for e in np.eye(len(x))], 1)
    full = np.asarray(ca.densify(mine))
    full = full + np.triu(full, 1).T
    assert np.max(np.abs(full - fd)) < 1e-5 * max(1.0, np.abs(fd).max())
