"""The banded inertia count (Cholesky, cyclic reduction of the node blocks and Haynsworth's
formula for the constraint rows) and the banded shift-invert solves, against dense
eigendecompositions written here: on solved rods (stable, unstable, near a critical load) and
on random block tridiagonal matrices, with a mutation that the count must see."""

import numpy as np
import pytest
from conftest import clamped_clamped
from scipy.linalg import null_space

import rodopt
from rodopt.scene import build_scene
from rodopt.stability.blocks import BlockTridiagonal
from rodopt.stability.inertia import count_below, node_blocks, orthonormal_rows, upper_band
from rodopt.stability.reduced import reduced_hessian
from rodopt.stability.spectrum import nearest_eigenpairs
from rodopt.stability.symmetries import zero_modes
from rodopt.variational.solve import problem_for


def dense_count(A, C, shift):
    """Eigenvalues below ``shift`` of A on null(C), from numpy's eigh of Z^T A Z."""
    Z = null_space(C) if C.shape[0] else np.eye(A.shape[0])
    return int(np.count_nonzero(np.linalg.eigvalsh(Z.T @ A @ Z) < shift))


def operator(mode, elements=24):
    """(A, C with the symmetry rows) of a solved clamped-clamped rod."""
    mapping = clamped_clamped(0.5, elements=elements, initial_guess={"mode": mode}, solver={"method": "newton"},
                              hamiltonian={"enabled": False})
    r = rodopt.solve(build_scene(mapping)).variational
    assert r.converged
    problem, _ = problem_for(r.layout)
    red = reduced_hessian(problem, r.x, r.p, r.lam_g)
    _, Xi = zero_modes(r.gauges, red, problem, r.p)
    C = orthonormal_rows(np.vstack([red.C, Xi.T]) if Xi.shape[1] else red.C)
    return red.A, C


@pytest.mark.parametrize("mode", [1, 2])
def test_banded_count_equals_a_dense_eigh_on_buckled_rods(mode):
    """The first buckled mode of a clamped-clamped rod is stable, the second is not:
    at shifts below, between and above their lowest eigenvalues the count by the banded route
    is the dense one (and the route taken is the banded one)."""
    A, C = operator(mode)
    assert upper_band(A) is not None and node_blocks(upper_band(A)) is not None
    Z = null_space(C)
    vals = np.linalg.eigvalsh(Z.T @ A.toarray() @ Z)
    shifts = [-1e-6, *(0.5 * (vals[k] + vals[k + 1]) for k in range(4)), vals[0] - 1.0]
    counts = [count_below(A, C, s) for s in shifts]
    assert counts == [dense_count(A.toarray(), C, s) for s in shifts]
    assert (counts[0] == 0) if mode == 1 else (counts[0] >= 1)
    assert counts[1:5] == [1, 2, 3, 4]


def test_banded_shift_invert_eigenpairs_are_the_dense_ones():
    A, C = operator(2)
    Z = null_space(C)
    vals, vecs = np.linalg.eigh(Z.T @ A.toarray() @ Z)
    near = np.sort(vals[np.argsort(np.abs(vals - 3.0))[:4]])
    found, v = nearest_eigenpairs(A, C, 3.0, 4)
    assert np.allclose(found, near, rtol=1e-9, atol=1e-9)
    assert np.allclose(C @ v, 0, atol=1e-10)
    assert np.allclose(A @ v - (C.T @ (C @ (A @ v))), v * found, atol=1e-7 * np.abs(found).max())


def random_blocks(n, rng, indefinite=True):
    D = rng.normal(size=(n, 3, 3))
    D = D + D.transpose(0, 2, 1) + (0.0 if indefinite else 8.0) * np.eye(3)
    U = 0.7 * rng.normal(size=(n - 1, 3, 3))
    return D, U


def assemble(D, U):
    n = len(D)
    M = np.zeros((3 * n, 3 * n))
    for k in range(n):
        M[3 * k:3 * k + 3, 3 * k:3 * k + 3] = D[k]
    for k in range(n - 1):
        M[3 * k:3 * k + 3, 3 * k + 3:3 * k + 6] = U[k]
        M[3 * k + 3:3 * k + 6, 3 * k:3 * k + 3] = U[k].T
    return M


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13, 31])
def test_cyclic_reduction_inertia_and_solves_against_dense(n):
    """Every parity of the levels (n odd and even at each one): the negative count of
    tridiag(U^T, D, U) - s I is numpy's, and its solves are numpy's."""
    rng = np.random.default_rng(n)
    D, U = random_blocks(n, rng)
    M = assemble(D, U)
    for s in (-0.3, 0.4):
        F = BlockTridiagonal(D, U, s)
        assert F.negative == np.count_nonzero(np.linalg.eigvalsh(M - s * np.eye(3 * n)) < 0)
        b = rng.normal(size=(3 * n, 3))
        assert np.allclose(F.solve(b), np.linalg.solve(M - s * np.eye(3 * n), b), rtol=1e-8, atol=1e-10)
        assert np.allclose(F.solve(b[:, 0]), np.linalg.solve(M - s * np.eye(3 * n), b[:, 0]), rtol=1e-8, atol=1e-10)


def test_one_adjugate_gives_each_blocks_inertia_and_inverse():
    """The node blocks' leading minors (the inertia) and inverses come from one adjugate each:
    the count is numpy's eigvalsh count, the inverse numpy's to rounding; a block singular to
    the last bit (its determinant an exact zero, of either sign) raises before any division."""
    import warnings

    from rodopt.stability.blocks import PivotError, _pivot_blocks

    rng = np.random.default_rng(2)
    X = rng.normal(size=(50, 3, 3))
    D = X + X.transpose(0, 2, 1) + rng.uniform(-2, 2, size=(50, 1, 1)) * np.eye(3)
    negative, inverse = _pivot_blocks(D)
    assert negative == np.count_nonzero(np.linalg.eigvalsh(D) < 0)
    assert np.allclose(inverse, np.linalg.inv(D), rtol=1e-10, atol=1e-12)
    for singular in ([[1.0, 0, -1], [0, 0, 0], [-1, 0, -1]], [[-2.0, -3, -1], [-3, 0, 0], [-1, 0, 0]]):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no 1/0 was taken
            with pytest.raises(PivotError, match="zero pivot"):
                _pivot_blocks(np.concatenate([D, [singular]]))


def test_the_count_sees_one_flipped_block():
    """Mutation: with constraint rows, the count on null(C) equals the dense one, and turning one
    positive definite node block into a negative definite one raises both together."""
    import scipy.sparse as sp

    rng = np.random.default_rng(5)
    n = 20
    D, U = random_blocks(n, rng, indefinite=False)
    C = orthonormal_rows(rng.normal(size=(3, 3 * n)))
    base = count_below(sp.csc_matrix(assemble(D, U)), C, 0.0)
    assert base == dense_count(assemble(D, U), C, 0.0) == 0
    D[7] = -D[7] - 30.0 * np.eye(3)
    M = assemble(D, U)
    flipped = count_below(sp.csc_matrix(M), C, 0.0)
    assert flipped == dense_count(M, C, 0.0)
    assert flipped > base


def test_chord_rows_in_numpy_are_casadis_derivative():
    """The held chord rows of the reduced operator, differentiated in numpy, against CasADi's
    derivative of the NLP's constraints (clamped-clamped: all three components held)."""
    from rodopt.variational.solve import solve_variational
    from rodopt.variational.sparsity import patterns, to_scipy

    r = solve_variational(build_scene(clamped_clamped(0.6, elements=30, K=(1.0, 1.3, 0.8))))
    problem, _ = problem_for(r.layout)
    red = reduced_hessian(problem, r.x, r.p, r.lam_g)
    _, J = problem.derivatives["jac_g"](r.x, r.p)
    J = to_scipy(J, patterns(problem), "jac").tocsr()[r.layout.row_slices()["chord"]]
    assert red.C.shape == (3, red.size)
    assert np.allclose(red.C, (J @ red.basis).toarray(), rtol=0, atol=1e-14)


@pytest.mark.parametrize("n", [1, 2, 3, 7])
def test_block_tridiagonal_assembly_is_the_dense_matrix(n):
    """The reduced Hessian's CSC built from its node blocks by index arithmetic is the dense
    block tridiagonal matrix assembled here, and the band and blocks it carries for the count and
    the shift-invert factorisation are those read back from the sparse matrix alone."""
    import scipy.sparse as sp

    from rodopt.stability.reduced import block_tridiagonal

    rng = np.random.default_rng(10 + n)
    D, U = random_blocks(n, rng)
    A = block_tridiagonal(D, U, {})
    assert A.format == "csc" and A.nnz == 9 * n + 18 * (n - 1)
    assert np.array_equal(A.toarray(), assemble(D, U))
    plain = sp.csc_matrix((A.data.copy(), A.indices.copy(), A.indptr.copy()), shape=A.shape)
    plain.has_sorted_indices = False  # nothing carried over: the general reading of the band
    plain.sort_indices()
    assert np.array_equal(plain.indices, A.indices)  # the arithmetic pattern is sorted
    assert np.array_equal(upper_band(A), upper_band(plain))
    if n > 1:
        Db, Ub = node_blocks(upper_band(plain))
        Dc, Uc = A._node_blocks
        assert np.array_equal(Db, Dc) and np.array_equal(Ub, Uc)


def test_reduced_hessian_from_a_numeric_problem_is_the_casadi_one():
    """The second variation read from the numpy problem's node blocks and tangent-row gradients
    (the fine-mesh route, rodopt.variational.numeric) against the one from CasADi's Hessian
    triplets and the chord rows differentiated separately, at the same solution."""
    import scipy.sparse as sp

    from rodopt.variational.numeric import NumericProblem
    from rodopt.variational.solve import solve_variational

    r = solve_variational(build_scene(clamped_clamped(0.6, elements=30, K=(1.0, 1.3, 0.8))))
    problem, _ = problem_for(r.layout)
    assert not hasattr(problem, "hessian_blocks")
    numeric = NumericProblem(r.layout, compiled=False)
    a = reduced_hessian(problem, r.x, r.p, r.lam_g)
    b = reduced_hessian(numeric, r.x, r.p, r.lam_g)
    scale = abs(a.A).max()
    assert abs(a.A - b.A).max() <= 1e-12 * scale
    assert a.C.shape == b.C.shape == (3, a.size)
    assert np.allclose(a.C, b.C, rtol=0, atol=1e-14)
    # the band and blocks attached to b.A (upper_band returns the attached one) are those of its
    # entries: read again from a copy that carries nothing
    plain = sp.csc_matrix((b.A.data.copy(), b.A.indices.copy(), b.A.indptr.copy()), shape=b.A.shape)
    assert np.array_equal(upper_band(b.A), upper_band(plain))
    Db, Ub = node_blocks(upper_band(plain))
    assert np.array_equal(Db, b.A._node_blocks[0]) and np.array_equal(Ub, b.A._node_blocks[1])


def test_scale_from_node_blocks_is_the_sparse_row_sum_to_the_bit():
    """ReducedHessian.scale reads the node blocks block_tridiagonal attaches; the split planar
    label's zero tolerance must be the general path's, so the two sums must agree exactly."""
    from rodopt.stability.reduced import ReducedHessian, block_tridiagonal

    rng = np.random.default_rng(1)
    for nf in (2, 3, 17, 40):
        Ad = rng.standard_normal((nf, 3, 3)) * 10.0 ** rng.uniform(-5, 5, (nf, 1, 1))
        Ad = Ad + Ad.transpose(0, 2, 1)
        Au = rng.standard_normal((nf - 1, 3, 3)) * 10.0 ** rng.uniform(-5, 5, (nf - 1, 1, 1))
        A = block_tridiagonal(Ad, Au, {})
        red = ReducedHessian(A=A, C=np.zeros((0, 3 * nf)), basis=None, weights=np.ones(nf), q=np.zeros((nf, 4)))
        assert red.scale() == float(abs(A).sum(axis=1).max())


def test_reduced_hessian_from_node_blocks_builds_its_sparse_a_and_basis_where_first_read():
    """reduced_from_blocks keeps A's node blocks and builds the sparse A and basis only where read
    (the planar split label reads the blocks alone): the lazily built A is block_tridiagonal's of
    the kept blocks to the bit, the basis maps theta~ to dx (S^T S = I / 4w, from B_i q orthonormal),
    the scale is the sparse row sum, and a pickled copy carries A and the basis, not the cache."""
    import pickle

    from rodopt.stability.reduced import block_tridiagonal, reduced_from_blocks

    rng = np.random.default_rng(3)
    nf = 9
    D, U = random_blocks(nf, rng)
    D4 = np.zeros((nf, 4, 4))
    D4[:, :3, :3] = D
    D4[:, 3, 3] = 1.0
    U4 = np.zeros((nf - 1, 4, 4))
    U4[:, :3, :3] = U
    q = rng.standard_normal((nf, 4))
    w = rng.uniform(0.5, 2.0, nf)
    red = reduced_from_blocks(D4, U4, np.zeros((0, nf, 4)), q, w)
    assert red._A is None and red._basis is None and red.size == 3 * nf
    Ad, Au = red.node_blocks()
    assert red._A is None  # the blocks and the size read without the sparse matrix
    A = red.A
    assert np.array_equal(A.toarray(), block_tridiagonal(Ad, Au, {}).toarray())
    assert A._node_blocks[0] is Ad and red.scale() == float(abs(A).sum(axis=1).max())
    S = red.basis.toarray()
    assert S.shape == (4 * nf, 3 * nf)
    assert np.allclose(S.T @ S, np.diag(np.repeat(0.25 / w, 3)), rtol=0, atol=1e-15)
    again = pickle.loads(pickle.dumps(reduced_from_blocks(D4, U4, np.zeros((0, nf, 4)), q, w, cache={"x": 1})))
    assert again._cache is None and again._A is not None and again._basis is not None
    assert np.array_equal(again.A.toarray(), A.toarray()) and np.array_equal(again.basis.toarray(), S)


def test_the_planar_label_of_the_cantilever_reads_no_sparse_matrix():
    """The split planar label (the default of a planar scene) decides from the node blocks: the
    sparse A and basis stay unbuilt, and building them later gives the matrix the label's numbers
    are of (its lowest eigenvalue is the label's, to the eigensolvers' agreement)."""
    from rodopt.stability import PLANAR_METHOD

    r = rodopt.solve(rodopt.load_scene("configs/cantilever-alpha3.yaml"))
    st = r.variational.stability
    assert st.method == PLANAR_METHOD
    red = st.reduced
    assert red._A is None and red._basis is None
    lowest = np.linalg.eigvalsh(red.A.toarray())[0] * r.variational.scales.force
    assert abs(lowest - st.smallest_eigenvalues[0]) <= 1e-9 * abs(st.smallest_eigenvalues[0])
