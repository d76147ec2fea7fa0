"""The compiled block LDL^T of the label (rodopt.stability.ldlt): its inertia and solves against
dense numpy written here, its growth measure as a checker that sees a near-singular leading block
(a mutation: the callers must then take the cyclic reduction or the banded LU), and the counts and
eigenvalues of solved rods by the compiled route against the numpy routes and a dense eigh."""

import numpy as np
import pytest
from scipy.linalg import null_space
from test_stability_blocks import assemble as dense
from test_stability_blocks import operator

from rodopt.stability import ldlt, spectrum
from rodopt.stability.blocks import BlockTridiagonal
from rodopt.stability.inertia import count_below

pytestmark = pytest.mark.skipif(not ldlt.available(), reason="no C compiler")


def random_blocks(n, seed, diagonal=4.0):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(n, 3, 3))
    return D + D.transpose(0, 2, 1) + diagonal * np.eye(3), rng.normal(size=(n - 1, 3, 3))


@pytest.mark.parametrize("n", [1, 2, 3, 8, 41])
def test_inertia_and_solves_are_dense_numpys(n):
    D, U = random_blocks(n, n)
    M = dense(D, U)
    for shift in (-3.0, 0.25, 2.5):
        F = ldlt.Factored(D, U, shift)
        Ms = M - shift * np.eye(3 * n)
        assert F.negative == np.count_nonzero(np.linalg.eigvalsh(Ms) < 0) == BlockTridiagonal(D, U, shift).negative
        b = np.random.default_rng(0).normal(size=(3 * n, 3))
        want = np.linalg.solve(Ms, b)
        cond = np.linalg.cond(Ms)
        assert np.abs(F.solve(b) - want).max() <= 1e-13 * cond * np.abs(want).max()
        assert np.abs(F.solve(b[:, 1]) - want[:, 1]).max() <= 1e-13 * cond * np.abs(want).max()


def natural_growth(D, U, shift=0.0):
    """The growth of tridiag(U^T, D, U) - shift I's block L Delta L^T in its natural order, written
    here from its definition: the pivots S_0 = D_0 - shift I, S_k+1 = D_k+1 - shift I - U_k^T S_k^-1 U_k,
    W_k = S_k^-1 U_k, and the largest entry of the diagonal blocks |S_k| + |W_k-1|^T |S_k-1| |W_k-1|
    of |L| |Delta| |L^T| (the backward error's bound, Higham ch. 9 and 11) over max |M|."""
    S = D[0] - shift * np.eye(3)
    big, norm = np.abs(S).max(), np.abs(S).max()
    for k in range(1, len(D)):
        W = np.linalg.solve(S, U[k - 1])
        big = max(big, (np.abs(W).T @ np.abs(S) @ np.abs(W)).max())
        S = D[k] - shift * np.eye(3) - U[k - 1].T @ W
        big, norm = max(big, np.abs(S).max()), max(norm, np.abs(D[k] - shift * np.eye(3)).max(), np.abs(U[k - 1]).max())
    return big / norm


@pytest.mark.parametrize("n", [1, 2, 8])
def test_the_growth_is_that_of_its_definition(n):
    """``Factored.growth`` is the measure the module states (natural_growth), on diagonally
    dominant blocks (growth near 1), an indefinite shift, coupling larger than the diagonal (the
    scale is max |M|, U's entries included) and a near-singular leading block (growth above 1e7):
    each term of it (|S_k|, |W|^T |S| |W|, max |U|) changes it on one of them (the mutations)."""
    D, U = random_blocks(n, 4 + n)
    cases = [(D, U, 0.0), (D, U, 3.5), (D, 6.0 * U, 0.0)]
    if n > 1:
        Ds = D.copy()
        Ds[0] = np.diag([1e-8, 1.0, 1.0])
        cases.append((Ds, U, 0.0))
    for D_, U_, shift in cases:
        F = ldlt.Factored(D_, U_, shift)
        want = natural_growth(D_, U_, shift)
        assert abs(F.growth - want) <= 1e-12 * want, (F.growth, want)


def test_an_exact_zero_pivot_is_refused():
    D, U = random_blocks(4, 1)
    D[0] = np.diag([0.0, 1.0, 1.0])
    with pytest.raises(ldlt.PivotError):
        ldlt.Factored(D, U)
    assert ldlt.factored((D, U), 0.0) is None


def test_a_growing_pivot_is_seen_and_the_callers_take_the_pivoting_routes():
    """Mutation: a leading block that is singular to 1e-9 makes the natural order's next pivot
    grow by 1e9 (1e8 relative to M); the growth says so, ``factored`` refuses it, the shift-invert falls back on the
    banded LU and the count on the cyclic reduction, and both still agree with dense numpy."""
    D, U = random_blocks(30, 3)
    assert ldlt.Factored(D, U).stable
    D[0] = np.diag([1e-9, 1.0, 1.0])
    U[0] = np.eye(3)
    F = ldlt.Factored(D, U)
    assert F.growth > 1e7 and not F.stable and ldlt.factored((D, U), 0.0) is None
    from rodopt.stability.reduced import block_tridiagonal

    A = block_tridiagonal(D, U, {})
    assert isinstance(spectrum._factor(A, 0.0), spectrum._BandedLU)
    C = np.zeros((0, A.shape[0]))
    assert count_below(A, C, 0.0) == np.count_nonzero(np.linalg.eigvalsh(dense(D, U)) < 0)


@pytest.mark.parametrize("mode", [1, 2])
def test_solved_rods_counts_and_eigenvalues_by_the_compiled_route(mode, monkeypatch):
    """On buckled rods (stable, unstable) at 300 elements: the counts at shifts between the
    lowest eigenvalues are the dense eigh's, and the shift-invert eigenvalues by the LDL^T agree
    with the dense eigh's and with the banded LU's to the rounding floor eps ||A||."""
    A, C = operator(mode, elements=300)
    Ad = A.toarray()
    Z = null_space(C)
    vals = np.linalg.eigvalsh(Z.T @ Ad @ Z)
    floor = np.finfo(float).eps * np.abs(Ad).sum(axis=1).max()
    D, U = A._node_blocks
    shift = min(-0.5, vals[0] - 1.0)  # below the spectrum, as the label's shift
    assert ldlt.factored((D, U), shift) is not None  # the compiled route is the one taken
    shifts = [shift, -1e-6, *(0.5 * (vals[k] + vals[k + 1]) for k in range(4))]
    assert [count_below(A, C, s) for s in shifts] == [int(np.count_nonzero(vals < s)) for s in shifts]
    ours, vecs = spectrum.nearest_eigenpairs(A, C, shift, 4)
    assert isinstance(spectrum._factor(A, shift), ldlt.Factored)
    monkeypatch.setattr(ldlt, "available", lambda: False)
    assert isinstance(spectrum._factor(A, shift), spectrum._BandedLU)
    lu, lu_vecs = spectrum.nearest_eigenpairs(A, C, shift, 4)
    assert np.abs(ours - vals[:4]).max() <= 10 * floor
    assert np.abs(ours - lu).max() <= 10 * floor
    assert np.all(np.abs(np.sum(vecs * lu_vecs, axis=0)) > 1 - 1e-8)


def test_without_a_compiler_the_numpy_routes_give_the_same_label(monkeypatch):
    """Where nothing compiles (``_library`` None) the counts take the cyclic reduction and the
    shift-invert the banded LU: the same counts, the eigenvalues to the rounding floor."""
    A, C = operator(2, elements=60)
    shifts = [-1e-6, 1.0, 5.0]
    compiled = [count_below(A, C, s) for s in shifts]
    vals, _ = spectrum.nearest_eigenpairs(A, C, -10.0, 4)
    monkeypatch.setattr(ldlt, "_LIB", [None])
    assert not ldlt.available() and ldlt.factored(A._node_blocks, 0.0) is None
    assert [count_below(A, C, s) for s in shifts] == compiled
    again, _ = spectrum.nearest_eigenpairs(A, C, -10.0, 4)
    floor = np.finfo(float).eps * np.abs(A).sum(axis=1).max()
    assert np.abs(vals - again).max() <= 10 * floor
