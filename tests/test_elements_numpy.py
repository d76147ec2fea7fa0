"""The numpy element formulas used after a solve match the CasADi SX ones (AD) to rounding."""

import numpy as np

from rodopt.variational.elements import element_functions, legendre, strains, tangents


def test_numpy_strains_tangents_and_legendre_transforms_match_the_sx_functions():
    rng = np.random.default_rng(0)
    N = 9
    qa = rng.normal(size=(N, 4))
    qb = qa + 0.1 * rng.normal(size=(N, 4))
    h = rng.uniform(0.1, 0.3, N)
    K = rng.uniform(1, 2, (N, 3))
    uh = rng.normal(size=(N, 3))
    n = rng.normal(size=3)
    fns = element_functions()
    pa, pb = fns["legendre"].map(N)(qa.T, qb.T, h[None, :], K.T, uh.T, n)
    a, b = legendre(qa, qb, h, K * (strains(qa, qb, h) - uh), n)
    assert np.allclose(a, np.asarray(pa).T, rtol=0, atol=1e-12)
    assert np.allclose(b, np.asarray(pb).T, rtol=0, atol=1e-12)
    assert np.allclose(strains(qa, qb, h), np.asarray(fns["strains"].map(N)(qa.T, qb.T, h[None, :])).T, rtol=0, atol=1e-12)
    W, T = fns["value"].map(N)(qa.T, qb.T, h[None, :], K.T, uh.T)
    assert np.allclose(h[:, None] * tangents(qa, qb), np.asarray(T).T, rtol=0, atol=1e-12)
