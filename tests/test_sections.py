"""rodopt.sections against independent values: textbook tables, exact forms, and a
finite-difference solution of Saint-Venant's torsion problem written here."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from rodopt import sections

# Timoshenko, Strength of Materials I (1955), table for torsion of rectangular bars:
# b/t, alpha (tau_max = T / (alpha b t^2)), beta (J = beta b t^3).
TIMOSHENKO = [(1.0, 0.208, 0.141), (1.5, 0.231, 0.196), (2.0, 0.246, 0.229), (2.5, 0.258, 0.249),
              (3.0, 0.267, 0.263), (4.0, 0.282, 0.281), (5.0, 0.291, 0.291), (6.0, 0.299, 0.299),
              (10.0, 0.312, 0.312)]


@pytest.mark.parametrize("ratio,alpha,beta", TIMOSHENKO)
def test_rectangle_torsion_matches_timoshenkos_table(ratio, alpha, beta):
    t = 0.003
    sec = sections.rectangle(width=ratio * t, thickness=t)
    # to one unit in the table's last digit (it gives 0.299 for b/t = 6, where the series is 0.2983)
    assert sec.J / (ratio * t * t**3) == pytest.approx(beta, abs=0.001)
    assert sec.torsion_modulus / (ratio * t * t**2) == pytest.approx(alpha, abs=0.001)
    # the same bar turned a quarter turn has the same J
    assert sections.rectangle(width=t, thickness=ratio * t).J == pytest.approx(sec.J, rel=1e-14)


def test_rectangle_torsion_matches_roarks_formula_and_leaves_the_thin_strip_limit():
    # Roark (7th ed., table 10.7 case 4): K = a b^3 (16/3 - 3.36 (b/a)(1 - b^4/(12 a^4))), 2a x 2b, a >= b
    for w, t in [(0.02, 0.0005), (0.01, 0.002), (0.05, 0.001)]:
        a, b = w / 2, t / 2
        roark = a * b**3 * (16 / 3 - 3.36 * (b / a) * (1 - b**4 / (12 * a**4)))
        sec = sections.rectangle(w, t)
        assert sec.J == pytest.approx(roark, rel=2e-4)
    strip = sections.rectangle(0.02, 0.0005)
    assert sections.thin_strip_limit(0.02, 0.0005) / strip.J - 1 == pytest.approx(0.016, abs=0.001)


def _prandtl(mask: np.ndarray, h: float) -> np.ndarray:
    """phi with laplacian(phi) = -2 inside the mask, 0 outside (five-point stencil)."""
    ny, nx = mask.shape
    idx = -np.ones(mask.shape, int)
    idx[mask] = np.arange(mask.sum())
    rows, cols, vals = [], [], []
    for (i, j), k in zip(np.argwhere(mask), idx[mask]):
        rows.append(k), cols.append(k), vals.append(-4.0)
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ii, jj = i + di, j + dj
            if 0 <= ii < ny and 0 <= jj < nx and mask[ii, jj]:
                rows.append(k), cols.append(idx[ii, jj]), vals.append(1.0)
    A = sp.csr_matrix((vals, (rows, cols)), shape=(mask.sum(),) * 2) / h**2
    phi = np.zeros(mask.shape)
    phi[mask] = spla.spsolve(A.tocsc(), -2.0 * np.ones(mask.sum()))
    return phi


def _rectangle_by_finite_differences(w: float, t: float, n: int) -> tuple[float, float]:
    """(J, tau_max / (G theta)) of a w x t rectangle, n interior nodes across the thickness."""
    h = t / (n + 1)
    nx = int(round(w / h)) - 1
    phi = _prandtl(np.ones((n, nx), bool), h)
    J = 2 * phi.sum() * h * h
    # largest |grad phi| is at the middle of the long sides: one-sided difference at the wall
    grad = np.max(np.abs(np.r_[phi[0, :], phi[-1, :]])) / h
    return J, grad


def test_rectangle_torsion_matches_an_independent_finite_difference_solution():
    w, t = 0.006, 0.002  # b/t = 3
    sec = sections.rectangle(w, t)
    Js = [_rectangle_by_finite_differences(w, t, n)[0] for n in (19, 39)]
    J_extrapolated = (4 * Js[1] - Js[0]) / 3  # the stencil's error is O(h^2)
    assert J_extrapolated == pytest.approx(sec.J, rel=2e-4)
    assert abs(Js[1] - sec.J) < abs(Js[0] - sec.J)
    # the wall gradient is first order: the largest stress within a few per cent, closing in
    grads = [_rectangle_by_finite_differences(w, t, n)[1] for n in (19, 39)]
    tau_over_G_theta = sec.J / sec.torsion_modulus  # tau = T/Z_t = G theta J/Z_t
    assert abs(grads[1] - tau_over_G_theta) < abs(grads[0] - tau_over_G_theta) < 0.1 * tau_over_G_theta


def test_round_and_elliptical_sections_exact():
    D, d = 0.01, 0.006
    c = sections.circle(D)
    assert c.I1 == c.I2 == pytest.approx(np.pi * D**4 / 64, rel=1e-15)
    assert c.J == pytest.approx(np.pi * D**4 / 32, rel=1e-15)
    assert c.torsion_modulus == pytest.approx(np.pi * D**3 / 16, rel=1e-15)  # tau = 16 T/(pi D^3)
    tb = sections.tube(D, d)
    assert tb.area == pytest.approx(np.pi * (D**2 - d**2) / 4, rel=1e-15)
    assert tb.J == pytest.approx(np.pi * (D**4 - d**4) / 32, rel=1e-15)
    assert tb.torsion_modulus == pytest.approx(np.pi * (D**4 - d**4) / (16 * D), rel=1e-15)
    w, t = 0.012, 0.004
    e = sections.ellipse(w, t)
    a, b = w / 2, t / 2
    assert e.J == pytest.approx(np.pi * a**3 * b**3 / (a**2 + b**2), rel=1e-15)
    assert e.torsion_modulus == pytest.approx(np.pi * a * b**2 / 2, rel=1e-15)  # tau = 2T/(pi a b^2)
    assert sections.ellipse(w, w).J == pytest.approx(sections.circle(w).J, rel=1e-15)
    # turned a quarter turn (thickness > width): the same J and largest shear, I1 and I2 swapped
    for make in (sections.ellipse, sections.rectangle):
        a_, b_ = make(w, t), make(t, w)
        assert (b_.J, b_.torsion_modulus, b_.I1, b_.I2, b_.c1) == pytest.approx(
            (a_.J, a_.torsion_modulus, a_.I2, a_.I1, a_.c2), rel=1e-14)


def test_second_moments_by_quadrature_over_the_section():
    """I1 = int x2^2 dA about d1 (width along d1), I2 = int x1^2 dA, by midpoint sums."""
    n = 2000
    w, t = 0.012, 0.004
    x1 = (np.arange(n) + 0.5) / n * w - w / 2
    x2 = (np.arange(n) + 0.5) / n * t - t / 2
    X1, X2 = np.meshgrid(x1, x2)
    dA = (w / n) * (t / n)
    for sec, inside in [(sections.rectangle(w, t), np.ones_like(X1, bool)),
                        (sections.ellipse(w, t), (X1 / (w / 2)) ** 2 + (X2 / (t / 2)) ** 2 <= 1)]:
        assert np.sum(inside) * dA == pytest.approx(sec.area, rel=2e-3)
        assert np.sum(X2[inside] ** 2) * dA == pytest.approx(sec.I1, rel=2e-3)
        assert np.sum(X1[inside] ** 2) * dA == pytest.approx(sec.I2, rel=2e-3)
    strip = sections.rectangle(0.02, 0.0005)
    assert strip.I1 < strip.I2  # a strip bends most easily through its thickness, along d2


def test_bending_stress_is_the_largest_over_the_section():
    rng = np.random.default_rng(3)
    w, t = 0.012, 0.004
    for sec, boundary in [
        (sections.rectangle(w, t), np.array([[sx * w / 2, sy * t / 2] for sx in (-1, 1) for sy in (-1, 1)])),
        (sections.ellipse(w, t), np.c_[w / 2 * np.cos(np.linspace(0, 2 * np.pi, 20001)),
                                        t / 2 * np.sin(np.linspace(0, 2 * np.pi, 20001))]),
        (sections.tube(w, t), np.c_[w / 2 * np.cos(np.linspace(0, 2 * np.pi, 20001)),
                                     w / 2 * np.sin(np.linspace(0, 2 * np.pi, 20001))]),
    ]:
        for m1, m2 in rng.normal(size=(5, 2)):
            sigma = m1 * boundary[:, 1] / sec.I1 - m2 * boundary[:, 0] / sec.I2  # plane sections
            assert sec.bending_stress(m1, m2) == pytest.approx(np.max(np.abs(sigma)), rel=1e-7)


def test_stiffness_and_material():
    steel = sections.material(youngs_modulus=2.0e11, poissons_ratio=0.25)
    assert steel.shear_modulus == pytest.approx(8.0e10)
    strip = sections.rectangle(0.02, 0.0005)
    K = strip.stiffness(steel)
    assert K == pytest.approx([2.0e11 * 0.02 * 0.0005**3 / 12, 2.0e11 * 0.0005 * 0.02**3 / 12, 8.0e10 * strip.J])
    tapered = sections.rectangle(np.array([0.02, 0.01]), 0.0005)
    assert tapered.stiffness(steel).shape == (2, 3)
    with pytest.raises(ValueError, match="exactly one"):
        sections.material(2e11)
    with pytest.raises(ValueError, match="poissons_ratio"):
        sections.material(2e11, poissons_ratio=0.6)
    with pytest.raises(ValueError, match="inner_diameter"):
        sections.tube(0.01, 0.02)


def test_tolerance_points_meet_their_tolerance_and_crowd_where_the_function_curves():
    f = lambda s: np.stack([(1 - 0.5 * s) ** 3, np.ones_like(s)], -1)  # noqa: E731  a halving thickness, cubed
    p, err = sections.tolerance_points(f, 0.0, 1.0, 1e-4)
    x = np.linspace(0, 1, 100001)
    line = np.stack([np.interp(x, p, f(p)[:, k]) for k in range(2)], -1)
    assert np.max(np.abs(line - f(x)) / f(x)) < 1.5e-4
    assert err <= 1e-4
    gaps = np.diff(p)
    assert gaps[-1] < gaps[0]  # denser at the thin end
