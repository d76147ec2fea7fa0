"""The fine-mesh route (issue 17): numpy closed-form derivatives, the bordered banded KKT
solve and mesh sequencing (Ipopt on a coarse mesh, Newton on the fine one).

The route starts at SEQUENCE_FROM elements; the tests lower that threshold (monkeypatch) so
that small meshes take it, and compare with the Ipopt route on the same mesh."""

import logging

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

import rodopt
from analytic import bisshopp_drucker
from test_stability_ldlt import natural_growth
from rodopt.constitutive import Diagonal
from rodopt.constitutive.matrix import Coupled
from rodopt.variational import banded, compiled_elements, numeric, sequenced
from rodopt.variational import solve as vs
from rodopt.variational.banded import BandedSingular, bordered_solve, matvec
from rodopt.variational.elements import element_functions
from rodopt.variational.kkt import KKTSystem, NEAR_SOLUTION, augmented, newton, pad, polish
from rodopt.variational.nlp import Layout, Problem
from rodopt.variational.numeric import NumericProblem, element_functions_numeric
from rodopt.variational.sparsity import to_scipy

CONFIGS = "configs/"


def _scene(name, N):
    return rodopt.load_scene(CONFIGS + name).with_elements(N)


@pytest.fixture
def sequencing(monkeypatch):
    """Mesh sequencing from 300 elements, its coarse mesh 100 elements or more."""
    monkeypatch.setattr(sequenced, "SEQUENCE_FROM", 300)
    monkeypatch.setattr(sequenced, "COARSE_MIN", 100)
    vs._PROBLEMS.clear()
    yield
    vs._PROBLEMS.clear()


def _ipopt_route(scene, monkeypatch):
    """The solve as it was before mesh sequencing: Ipopt on the mesh itself, then the polish."""
    with monkeypatch.context() as m:
        m.setattr(sequenced, "SEQUENCE_FROM", 10**9)
        vs._PROBLEMS.clear()
        r = vs.solve_variational(scene)
        r = polish(scene, r) if r.status in NEAR_SOLUTION else r
    vs._PROBLEMS.clear()
    return r


# -- the derivatives --------------------------------------------------------------------


@pytest.mark.parametrize("law, rows", [(Diagonal(), lambda rng, N: rng.uniform(0.5, 2, (N, 3))),
                                       (Coupled(), lambda rng, N: np.c_[rng.uniform(2, 3, (N, 3)), rng.uniform(-0.3, 0.3, (N, 3))])])
def test_element_derivatives_in_numpy_match_casadi_to_1e13(law, rows):
    rng = np.random.default_rng(3)
    N = 11
    qa = rng.normal(size=(N, 4))
    qb = qa + 0.2 * rng.normal(size=(N, 4))
    h = rng.uniform(0.05, 0.2, N)
    k, uh, w, c = rows(rng, N), rng.normal(size=(N, 3)), rng.normal(size=(N, 3)), rng.normal(size=(N, 3))
    sigma = 0.7
    fns = {name: f.map(N) for name, f in element_functions(law).items()}
    ours = element_functions_numeric(law, qa, qb, h, k, uh, w, sigma, c)
    W, T = fns["value"](qa.T, qb.T, h[None], k.T, uh.T)
    ga, gb = fns["gradient"](qa.T, qb.T, h[None], k.T, uh.T, w.T)
    Ja, Jb = fns["tangent_jacobian"](qa.T, qb.T, h[None])
    Haa, Hab, Hbb = fns["hessian"](qa.T, qb.T, h[None], k.T, uh.T, sigma, c.T)
    triu = [(r, col) for col in range(4) for r in range(col + 1)]

    def close(a, b):
        a, b = np.asarray(a, float), np.asarray(b, float)
        assert np.max(np.abs(a - b)) <= 1e-13 * max(1.0, np.max(np.abs(b)))

    close(ours["W"], np.ravel(W))
    close(ours["T"], np.asarray(T).T)
    close(ours["grad_a"], np.asarray(ga).T)
    close(ours["grad_b"], np.asarray(gb).T)
    # CasADi's vec of the 3 x 4 Jacobian is column-major: entry (i, a) at 3 a + i
    close(ours["tangent_jacobian"].transpose(0, 2, 1).reshape(N, 12), np.asarray(Ja).T)
    close(ours["tangent_jacobian"].transpose(0, 2, 1).reshape(N, 12), np.asarray(Jb).T)
    close(np.stack([ours["Haa"][:, r, col] for r, col in triu], 1), np.asarray(Haa).T)
    close(np.stack([ours["Hbb"][:, r, col] for r, col in triu], 1), np.asarray(Hbb).T)
    close(ours["Hab"].transpose(0, 2, 1).reshape(N, 16), np.asarray(Hab).T)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("layout", [Layout(12, True, True, (0, 1, 2)), Layout(9, True, False, ()),
                                    Layout(8, False, False, (0, 2), position_gauge=3, frame_gauges=(0,)),
                                    Layout(7, True, True, (0, 1), law=Coupled())])
def test_numeric_problem_matches_the_casadi_problem(layout, compiled):
    """The closed forms in numpy and the generated C of the element functions (compiled=True,
    where a compiler exists) give the CasADi problem's derivatives."""
    rng = np.random.default_rng(5)
    P, Nm = Problem(layout), NumericProblem(layout, compiled=compiled)
    if compiled and Nm.compiled is None:
        pytest.skip("no C compiler")
    p = rng.uniform(0.5, 1.5, P.params.size)
    x, lam = rng.normal(size=layout.n_x), rng.normal(size=layout.n_g)
    tol = lambda a: 1e-13 * max(1.0, np.max(np.abs(a)))  # noqa: E731
    f, g = P.derivatives["grad_f"](x, p)
    f2, g2 = Nm.derivatives["grad_f"](x, p)
    assert abs(float(f) - f2) <= tol(float(f)) and np.max(np.abs(np.ravel(g) - g2)) <= tol(g)
    c, J = P.derivatives["jac_g"](x, p)
    c2, J2 = Nm.derivatives["jac_g"](x, p)
    assert np.max(np.abs(np.ravel(c) - c2)) <= tol(c)
    assert np.max(np.abs(to_scipy(J).toarray() - to_scipy(J2).toarray())) <= tol(to_scipy(J).toarray())
    H = to_scipy(P.derivatives["hess_lag"](x, p, 1.0, lam)).toarray()
    H2 = to_scipy(Nm.derivatives["hess_lag"](x, p, 1.0, lam)).toarray()
    assert np.max(np.abs(H - H2)) <= tol(H)
    F1, s1 = KKTSystem(P).residual(x, lam, p)
    F2, s2 = KKTSystem(Nm).residual(x, lam, p)
    assert np.max(np.abs(F1 - F2)) <= tol(F1) and abs(s1 - s2) <= tol(s1)


def test_the_kept_point_follows_x_and_p_even_where_p_is_changed_in_place():
    """NumericProblem.point keeps its last point and its own copy of p: a new x with the same p
    reuses the copy, and a p changed in place by the caller (the same array object) is seen as
    new; every F is the one a fresh problem computes."""
    rng = np.random.default_rng(8)
    layout = Layout(9, True, True, (0, 1, 2))
    Nm, P = NumericProblem(layout, compiled=False), Problem(layout)
    p = rng.uniform(0.5, 1.5, P.params.size)
    x, lam = rng.normal(size=layout.n_x), rng.normal(size=layout.n_g)

    def fresh(x_, p_):
        return NumericProblem(layout, compiled=False).residual(x_, lam, p_)[0]

    F0 = Nm.residual(x, lam, p)[0]
    x2 = x + 0.1 * rng.normal(size=x.size)
    assert np.array_equal(Nm.residual(x2, lam, p)[0], fresh(x2, p))
    before = p.copy()
    p[: p.size // 2] *= 1.1  # in place: the same object
    F3 = Nm.residual(x2, lam, p)[0]
    assert np.array_equal(F3, fresh(x2, p)) and np.max(np.abs(F3 - fresh(x2, before))) > 1e-3
    assert not np.array_equal(F0, F3)


# -- the bordered banded solve -----------------------------------------------------------


def _random_band(rng, nf):
    """Node blocks of an SPD band (D, U) and the norm columns 2 q."""
    U = 0.3 * rng.normal(size=(nf - 1, 4, 4))
    D = np.empty((nf, 4, 4))
    for k in range(nf):
        a = rng.normal(size=(4, 4))
        D[k] = a @ a.T + 6 * np.eye(4)
    q = rng.normal(size=(nf, 4))
    return D, U, 2 * q


def _dense(D, U, n2q, E, C=None):
    """The whole matrix [[B, E], [E^T, C]] in the node ordering, as scipy CSC."""
    nf, k = len(D), E.shape[1]
    n = 5 * nf
    B = np.zeros((n, n))
    for i in range(nf):
        B[5 * i:5 * i + 4, 5 * i:5 * i + 4] = D[i]
        B[5 * i:5 * i + 4, 5 * i + 4] = n2q[i]
        B[5 * i + 4, 5 * i:5 * i + 4] = n2q[i]
        if i < nf - 1:
            B[5 * i:5 * i + 4, 5 * i + 5:5 * i + 9] = U[i]
            B[5 * i + 5:5 * i + 9, 5 * i:5 * i + 4] = U[i].T
    M = np.block([[B, E], [E.T, np.zeros((k, k)) if C is None else C]])
    return sp.csc_matrix(M), B


def _random_bordered(rng, nf, k):
    """A random bordered system: the band (D, U, 2 q), a border E coupling to dq only (as the
    chord rows do), right-hand sides r, s, and splu's solution of the whole matrix."""
    D, U, n2q = _random_band(rng, nf)
    E = rng.normal(size=(5 * nf, k))
    E[4::5] = 0.0
    r, s = rng.normal(size=5 * nf), rng.normal(size=k)
    ref = splu(_dense(D, U, n2q, E)[0]).solve(np.r_[r, s])
    return D, U, n2q, E, r, s, ref


def _compiled_variants():
    fns = compiled_elements.compiled_functions(Diagonal())
    return [None] + ([fns] if fns is not None else [])


def _generated():
    """The generated library of the Diagonal law (its loops: the tangent band, the block LDL^T),
    or a skip where no C compiler exists (numpy then computes everything)."""
    fns = compiled_elements.compiled_functions(Diagonal())
    if fns is None:
        pytest.skip("no C compiler: numpy computes everything")
    return fns


@pytest.mark.parametrize("compiled", _compiled_variants(), ids=lambda g: "numpy" if g is None else "generated")
def test_bordered_banded_solve_agrees_with_splu_on_random_systems(compiled):
    """The tangent reduction in numpy and in the generated library's loops alike."""
    rng = np.random.default_rng(7)
    for nf, k in ((6, 0), (30, 3), (50, 5)):
        D, U, n2q, E, r, s, ref = _random_bordered(rng, nf, k)
        B = _dense(D, U, n2q, E)[1]
        z, t = bordered_solve(D, U, n2q, E, r, s, compiled=compiled)
        assert np.max(np.abs(np.r_[z, t] - ref)) <= 1e-10 * np.max(np.abs(ref))
        assert np.allclose(matvec(D, U, n2q, r), B @ r, rtol=0, atol=1e-12 * np.max(np.abs(B @ r)))


def _node_band(B, kl):
    """LAPACK's band storage (2 kl + 1 rows) of B, the old route's (the node ordering, 5 a node)."""
    n = len(B)
    ab = np.zeros((2 * kl + 1, n))
    for d in range(-kl, kl + 1):
        i = np.arange(max(0, -d), min(n, n - d))
        ab[kl - d, i + d] = B[i, i + d]
    return ab


@pytest.mark.parametrize("compiled", _compiled_variants(), ids=lambda g: "numpy" if g is None else "generated")
def test_the_tangent_band_solves_the_node_band_system(compiled):
    """B^-1 b through the tangent spaces (3 unknowns a node, half-bandwidth 5) is the solution of
    the whole node-ordered band (5 a node: the LU of the half-bandwidth-8 band that the solve
    used before, LAPACK gbsv) and of a dense solve, several right-hand sides at once; q_k are
    not unit (Newton's iterates are not), and B is indefinite (the norm rows)."""
    from scipy.linalg import solve_banded

    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(5)
    for nf, m in ((1, 1), (2, 3), (9, 1), (40, 4)):
        D, U, n2q = _random_band(rng, nf)
        D -= 7 * np.eye(4)  # indefinite node blocks as well
        B = _dense(D, U, n2q, np.zeros((5 * nf, 0)))[1]
        b = rng.normal(size=(5 * nf, m))
        dense = np.linalg.solve(B, b)
        old = solve_banded((8, 8), _node_band(B, 8), b)
        got = TangentBand(D, U, n2q, compiled).solve(b.copy())
        got1 = TangentBand(D, U, n2q, compiled).solve(b[:, 0].copy())
        scale = np.max(np.abs(dense))
        assert np.max(np.abs(got - dense)) <= 1e-11 * scale
        assert np.max(np.abs(got - old)) <= 1e-11 * scale
        assert np.max(np.abs(got1 - dense[:, 0])) <= 1e-11 * scale


@pytest.mark.parametrize("compiled", _compiled_variants(), ids=lambda g: "numpy" if g is None else "generated")
def test_tangent_bands_of_one_size_in_two_threads_keep_their_own_factors(compiled):
    """The factors live in a kept work array of their size; two solves in two threads on
    meshes of one size (a thread pool over a sweep) each keep theirs: a band made in one
    thread, then another of the same size in a second thread, and the first still solves its
    own system (the dense solve's answer)."""
    import threading

    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(11)
    nf = 12
    systems = [_random_band(rng, nf) for _ in range(2)]
    b = rng.normal(size=5 * nf)
    first = TangentBand(*systems[0], compiled)
    other = threading.Thread(target=lambda: (TangentBand(*systems[1], compiled), banded.release()))
    other.start()
    other.join(20)
    got = first.solve(b.copy())
    dense = np.linalg.solve(_dense(*systems[0], np.zeros((5 * nf, 0)))[1], b)
    assert np.max(np.abs(got - dense)) <= 1e-11 * np.max(np.abs(dense))
    banded.release()


def test_refinement_stops_at_the_rounding_floor(monkeypatch):
    """Asked for a residual below rounding (rtol = 0), iterative refinement stops once a step no
    longer halves the residual, with the answer splu gives, instead of running all its steps."""

    rng = np.random.default_rng(9)
    nf, k = 30, 3
    D, U, n2q, E, r, s, ref = _random_bordered(rng, nf, k)
    solves = []
    good = banded.TangentBand.solve
    monkeypatch.setattr(banded.TangentBand, "solve", lambda self, b, **kw: solves.append(1) or good(self, b, **kw))
    z, t = bordered_solve(D, U, n2q, E, r, s, rtol=0.0, refine=20)
    assert np.max(np.abs(np.r_[z, t] - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert len(solves) <= 5, len(solves)


@pytest.mark.parametrize("compiled", [True, False])
def test_refinement_stops_where_the_residual_is_rounding_noise(compiled, monkeypatch):
    """Iterative refinement stops where every row's residual is within the rounding error of
    computing it (gamma (|r| + |A| |x|), checked here on the dense matrix): on a well-conditioned
    system after the first solve, with the answer the halving rule alone reaches in more solves;
    on a nearly dependent border (the first solve's residual above that floor) it takes every
    refinement the halving rule takes (a floor declared too early would skip them)."""

    fns = compiled_elements.compiled_functions(Diagonal()) if compiled else None
    if compiled and fns is None:
        pytest.skip("no C compiler")
    solves = []
    good = banded.TangentBand.solve
    monkeypatch.setattr(banded.TangentBand, "solve", lambda self, b, **kw: solves.append(1) or good(self, b, **kw))
    gamma_of = banded.rounding_gamma
    for dependent in (False, True):
        rng = np.random.default_rng(4)
        nf, k = 120, 3
        D, U, n2q = _random_band(rng, nf)
        E = rng.normal(size=(5 * nf, k))
        E[4::5] = 0.0
        if dependent:
            E[:, 2] = E[:, 0] + 1e-3 * E[:, 2]
            D[::7] *= 1e3
        r, s = rng.normal(size=5 * nf), rng.normal(size=k)
        M = _dense(D, U, n2q, E)[0]
        b = np.r_[r, s]
        ref = splu(M).solve(b)
        got = {}
        for rule in (True, False):
            monkeypatch.setattr(banded, "rounding_gamma", gamma_of if rule else (lambda n: -1.0))  # off: the halving rule alone
            solves.clear()
            x = np.concatenate(bordered_solve(D, U, n2q, E, r, s, rtol=0.0, refine=20, compiled=fns))
            got[rule] = (len(solves), x)
        gamma = (14 + k) * np.finfo(float).eps / 2 / (1 - (14 + k) * np.finfo(float).eps / 2)
        berr = np.max(np.abs(b - M @ got[True][1]) / (np.abs(b) + abs(M) @ np.abs(got[True][1])))
        assert berr <= gamma, (dependent, berr)
        assert np.max(np.abs(got[True][1] - got[False][1])) <= 1e-12 * np.max(np.abs(ref))
        assert np.max(np.abs(got[True][1] - ref)) <= (1e-9 if dependent else 1e-13) * np.max(np.abs(ref))
        if dependent:
            assert got[True][0] == got[False][0] >= 3, (got[True][0], got[False][0])
        else:
            assert got[True][0] == 1 < got[False][0], (got[True][0], got[False][0])


@pytest.mark.parametrize("compiled", [True, False])
def test_refinement_stops_at_what_the_caller_needs(compiled, monkeypatch):
    """With an absolute target ``atol`` (a Newton step's: a fraction of its tolerance on F),
    refinement stops at the first solution whose residual is below it, and that solution's
    residual, measured on the dense matrix, is below atol; with none it refines on (the
    system's first solve leaves a residual well above rounding)."""
    fns = compiled_elements.compiled_functions(Diagonal()) if compiled else None
    if compiled and fns is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(4)
    nf, k = 120, 3
    D, U, n2q = _random_band(rng, nf)
    E = rng.normal(size=(5 * nf, k))
    E[4::5] = 0.0
    E[:, 2] = E[:, 0] + 1e-3 * E[:, 2]  # a nearly dependent border: the first solve is not at rounding
    D[::7] *= 1e3
    r, s = rng.normal(size=5 * nf), rng.normal(size=k)
    M = _dense(D, U, n2q, E)[0]
    b = np.r_[r, s]
    solves = []
    good = banded.TangentBand.solve
    monkeypatch.setattr(banded.TangentBand, "solve", lambda self, b, **kw: solves.append(1) or good(self, b, **kw))
    first = np.concatenate(bordered_solve(D, U, n2q, E, r, s, rtol=0.0, refine=0, compiled=fns))
    err0 = np.max(np.abs(b - M @ first))
    assert err0 > 1e-13  # above rounding: refinement has work to do
    for atol, most in ((2 * err0, 1), (0.0, None)):
        solves.clear()
        x = np.concatenate(bordered_solve(D, U, n2q, E, r, s, rtol=0.0, refine=20, atol=atol, compiled=fns))
        err = np.max(np.abs(b - M @ x))
        if most is None:
            assert len(solves) >= 3 and err < 0.1 * err0, (len(solves), err, err0)
        else:
            assert len(solves) == most and err <= atol, (len(solves), err, atol)


def test_the_band_residual_and_its_rounding_scale():
    """r - B z - E t, its max and its max against |r| + |B| |z| + |E t|, and E^T z (the generated
    pass and its numpy twin) against the dense matrices; a zero scale with a zero residual is 0."""
    from rodopt.variational.banded import residual

    rng = np.random.default_rng(5)
    nf, k = 25, 3
    D, U, n2q = _random_band(rng, nf)
    B = _dense(D, U, n2q, np.zeros((5 * nf, 0)))[0].toarray()
    z, r = rng.normal(size=5 * nf), rng.normal(size=5 * nf)
    E, t = rng.normal(size=(5 * nf, k)), rng.normal(size=k)
    ref = r - B @ z - E @ t
    ratio = np.max(np.abs(ref) / (np.abs(r) + np.abs(B) @ np.abs(z) + np.abs(E @ t)))
    fns = compiled_elements.compiled_functions(Diagonal())
    for c in ([fns.band_residual] if fns is not None else []) + [residual]:
        res, err, q, Ez, Eaz = c(D, U, n2q, z, r, E, t)
        assert np.max(np.abs(res - ref)) <= 1e-13 * np.max(np.abs(B @ z))
        assert abs(err - np.max(np.abs(ref))) <= 1e-13 * err and abs(q - ratio) <= 1e-12 * ratio
        assert np.max(np.abs(Ez - E.T @ z)) <= 1e-13 * np.max(np.abs(E.T @ z))
        assert np.max(np.abs(Eaz - np.abs(E).T @ np.abs(z))) <= 1e-13 * np.max(np.abs(E).T @ np.abs(z))
        zero = np.zeros_like(z)
        assert c(D, U, n2q, zero, zero, E, np.zeros(k))[1:3] == (0.0, 0.0)


def test_the_generated_tangent_band_is_the_numpy_one():
    """The generated library's band (T^T D T, T^T U T in LAPACK's storage), tangent bases and
    tangent solve against their numpy twins, and both refusing a zero q_k (the node
    blocks are held to CasADi's Hessian by the derivatives test above)."""
    fns = _generated()
    from rodopt.geometry.quaternion import B as QB
    from rodopt.variational.banded import KL, KU, TangentBand, tangent_band_storage

    rng = np.random.default_rng(3)
    nf = 25
    D, U, n2q = _random_band(rng, nf)
    ab = np.empty((nf, 3, 2 * KL + KU + 1))
    T, _ = fns.tangent_band(D, U, n2q, ab)
    Tn = np.einsum("ijl,kl->kji", QB, n2q) / np.linalg.norm(n2q, axis=1)[:, None, None]
    assert np.max(np.abs(T - Tn)) <= 1e-15
    Tt = Tn.transpose(0, 2, 1)
    ref = tangent_band_storage(Tt @ D @ Tn, Tt[:-1] @ U @ Tn[1:]).T.reshape(nf, 3, -1)
    assert np.max(np.abs(ab[:, :, KL:] - ref[:, :, KL:])) <= 1e-13 * np.max(np.abs(ref))
    b = rng.normal(size=(5 * nf, 3))
    band = TangentBand(D, U, n2q, fns)
    assert band.lu is None and band.growth <= banded.MAX_GROWTH  # the block LDL^T: no band, no dgbtrf
    want = natural_growth(Tt @ D @ Tn, Tt[:-1] @ U @ Tn[1:])  # of the tangent blocks, by its definition
    assert abs(band.growth - want) <= 1e-12 * want
    assert np.allclose(band.solve(b), TangentBand(D, U, n2q, None).solve(b), rtol=0, atol=1e-12)
    n2q[4] = 0.0
    for c in (fns, None):
        with pytest.raises(BandedSingular):
            TangentBand(D, U, n2q, c)


def test_a_band_whose_natural_pivots_grow_is_factorised_with_row_interchanges(monkeypatch):
    """A regular band whose first tangent block is near-singular (eigenvalue 1e-8 along a
    direction its neighbour couples to): the block LDL^T's pivots grow by 1e13, so the banded LU
    (dgbtrf, row interchanges) is taken, and it solves to rounding; the block LDL^T forced on it
    (the growth guard removed: the mutation) leaves an error above 1e-4."""
    fns = _generated()
    from rodopt.geometry.quaternion import B as QB
    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(7)
    nf = 30
    D, U, n2q = _random_band(rng, nf)
    tau = (np.einsum("ijl,l->ji", QB, n2q[0]) / np.linalg.norm(n2q[0])) @ np.array([1.0, 2.0, -1.0]) / np.sqrt(6)
    P = np.eye(4) - np.outer(tau, tau)  # tau: a unit tangent of node 0
    D[0] = P @ D[0] @ P + 1e-8 * np.outer(tau, tau)
    M = _dense(D, U, n2q, np.zeros((5 * nf, 0)))[1]
    assert np.linalg.cond(M) < 1e5  # the matrix itself is well conditioned: rounding errors of 1e-11 at most
    b = rng.normal(size=(5 * nf, 2))
    ref = np.linalg.solve(M, b)
    band = TangentBand(D, U, n2q, fns)
    assert band.lu is not None  # the pivoting route
    assert np.max(np.abs(band.solve(b.copy()) - ref)) <= 1e-11 * np.max(np.abs(ref))
    monkeypatch.setattr(banded, "MAX_GROWTH", np.inf)
    forced = TangentBand(D, U, n2q, fns)
    assert forced.lu is None and forced.growth > 1e12
    assert np.max(np.abs(forced.solve(b.copy()) - ref)) > 1e-4 * np.max(np.abs(ref))


@pytest.mark.parametrize("nf", [1, 2, 3])
def test_the_block_ldlt_route_on_one_two_and_three_nodes_and_one_right_hand_side(nf):
    """The tangent block LDL^T and its in-place solve (the tangent components through b's own
    rows) at the smallest sizes (one node: no coupling block; two: one), for one right-hand
    side (b of one dimension, as in each refinement step) and three, into b itself with
    overwrite_b and into a copy without: the dense solve's answer, b kept where asked."""
    fns = _generated()
    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(20 + nf)
    D, U, n2q = _random_band(rng, nf)
    B = _dense(D, U, n2q, np.zeros((5 * nf, 0)))[1]
    band = TangentBand(D, U, n2q, fns)
    assert band.lu is None
    for shape in ((5 * nf,), (5 * nf, 3)):
        b = rng.normal(size=shape)
        want = np.linalg.solve(B, b)
        kept = b.copy()
        got = band.solve(b)
        assert np.array_equal(b, kept) and np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want))
        inplace = band.solve(b, overwrite_b=True)
        assert inplace is b and np.array_equal(inplace, got)


def test_the_generated_tangent_solves_refuse_a_right_hand_side_of_other_rows():
    """The C loops of both tangent solves index b by the band's node count: a b of other rows
    (one node short, or one too many) is refused with a ValueError, as numpy's twin refuses it,
    before anything reads or writes past its end; b itself is left as it was."""
    fns = _generated()
    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(31)
    nf = 6
    D, U, n2q = _random_band(rng, nf)
    bands = [TangentBand(D, U, n2q, fns), TangentBand(D, U, n2q, None)]
    D0 = D.copy()
    D0[0] = 0.0  # an exact zero natural pivot: the banded LU
    bands.append(TangentBand(D0, U, n2q, fns))
    assert bands[0].lu is None and bands[2].lu is not None
    for band in bands:
        for rows in (5 * nf - 5, 5 * nf + 5):
            b = rng.normal(size=(rows, 2))
            kept = b.copy()
            with pytest.raises(ValueError):
                band.solve(b, overwrite_b=True)
            assert np.array_equal(b, kept)

def test_an_exact_zero_pivot_of_the_natural_order_takes_the_banded_lu_in_a_bordered_solve():
    """Node 0's block zero (a saddle: the band regular through its coupling to node 1) makes the
    natural order's first pivot exactly zero: the block LDL^T says so, TangentBand takes dgbtrf
    (row interchanges) instead of refusing the band, and the bordered solve through those factors
    (the border's k + 1 right-hand sides, then one a refinement step) with a local gauge row is
    splu's of the whole matrix. Refusing there would send such a Newton step to the whole KKT
    matrix's LU."""
    fns = _generated()
    from rodopt.variational.banded import TangentBand

    rng = np.random.default_rng(13)
    nf, node = 24, 9
    D, U, n2q = _random_band(rng, nf)
    D[0] = 0.0
    U[0] = 3.0 * rng.normal(size=(4, 4))
    B = _dense(D, U, n2q, np.zeros((5 * nf, 0)))[1]
    assert np.linalg.cond(B) < 1e4
    got = fns.tangent_ldl(D, U, n2q, np.empty((nf, 3, 3)), np.empty((nf - 1, 3, 3)))
    assert got == "a zero pivot of the block LDL^T at node 0"
    assert TangentBand(D, U, n2q, fns).lu is not None
    E = rng.normal(size=(5 * nf, 3))
    E[4::5] = 0.0
    E[:, 2] = 0.0
    E[5 * node:5 * node + 4, 2] = rng.normal(size=4)  # a gauge row at one node: rho e e^T into the band
    r, s = rng.normal(size=5 * nf), rng.normal(size=3)
    ref = splu(_dense(D, U, n2q, E)[0]).solve(np.r_[r, s])
    solves = []
    good = TangentBand.solve
    with pytest.MonkeyPatch.context() as m:
        m.setattr(TangentBand, "solve", lambda self, b, **kw: solves.append((self.lu is not None, b.ndim)) or good(self, b, **kw))
        z, t = bordered_solve(D, U, n2q, E, r, s, local=[(2, node)], rtol=0.0, compiled=fns)
    assert solves[0] == (True, 2) and all(lu for lu, _ in solves)
    assert np.max(np.abs(np.r_[z, t] - ref)) <= 1e-12 * np.max(np.abs(ref))


@pytest.mark.parametrize("compiled", [True, False])
def test_a_residual_refinement_cannot_lower_is_refused_unless_it_meets_atol(compiled):
    """A band singular to 1e-12 along one tangent direction of one node that neither its
    neighbours nor the border see (the whole system's condition number above 1e12): refinement
    stalls above 1e-8 of the right-hand side, which is refused (BandedSingular: the caller
    factorises the whole matrix); a caller whose atol that residual meets gets the solution, and
    its residual, measured on the dense matrix, is below atol."""
    from rodopt.geometry.quaternion import B as QB

    fns = _generated() if compiled else None
    rng = np.random.default_rng(5)
    nf, node = 30, 9
    D, U, n2q = _random_band(rng, nf)
    tau = (np.einsum("ijl,l->ji", QB, n2q[node]) / np.linalg.norm(n2q[node])) @ np.array([1.0, -1.0, 2.0]) / np.sqrt(6)
    P = np.eye(4) - np.outer(tau, tau)
    D[node] = P @ D[node] @ P + 1e-12 * np.outer(tau, tau)
    U[node - 1] = U[node - 1] @ P
    U[node] = P @ U[node]
    E = rng.normal(size=(5 * nf, 2))
    E[4::5] = 0.0
    E[5 * node:5 * node + 4] = P @ E[5 * node:5 * node + 4]
    r, s = rng.normal(size=5 * nf), rng.normal(size=2)
    M = _dense(D, U, n2q, E)[0]
    assert np.linalg.cond(M.toarray()) > 1e12
    with pytest.raises(BandedSingular):
        bordered_solve(D, U, n2q, E, r, s, compiled=fns)
    atol = 1e-2
    z, t = bordered_solve(D, U, n2q, E, r, s, compiled=fns, atol=atol)
    err = np.max(np.abs(np.r_[r, s] - M @ np.r_[z, t]))
    assert 1e-8 * np.max(np.abs(r)) < err <= atol, err


def test_a_singular_band_is_cured_by_a_local_gauge_or_deflation_and_refused_otherwise():
    """B with a null vector xi (a free symmetry): a local gauge row e.z = s or a deflation
    column along xi at one node gives the solution of the whole system; nothing local leaves
    a refusal (the caller then factorises the whole matrix), never a wrong answer."""
    rng = np.random.default_rng(11)
    nf = 20
    D, U, n2q = _random_band(rng, nf)
    node = 7
    v = rng.normal(size=4)
    v -= n2q[node] * (v @ n2q[node]) / (n2q[node] @ n2q[node])  # tangent to the norm row
    # node 7 uncoupled and its block singular along (v, 0): B z = r needs r.w = 0 and fixes no w.z
    D[node] = D[node] - (D[node] @ np.outer(v, v) @ D[node]) / (v @ D[node] @ v)
    U[node - 1] = 0.0
    U[node] = 0.0
    e = np.zeros(5 * nf)
    w = np.zeros(5 * nf)
    w[5 * node:5 * node + 4] = v
    e[5 * node:5 * node + 4] = v / np.linalg.norm(v)
    Ec = rng.normal(size=(5 * nf, 2))
    Ec[4::5] = 0.0
    E = np.column_stack([Ec, e])
    r, s = rng.normal(size=5 * nf), np.r_[rng.normal(size=2), 0.3]
    r -= w * (w @ r) / (w @ w)  # consistent with the null vector
    M = _dense(D, U, n2q, E)[0]
    ref = splu(M).solve(np.r_[r, s])
    z, t = bordered_solve(D, U, n2q, E, r, s, local=[(2, node)])
    assert np.max(np.abs(np.r_[z, t] - ref)) <= 1e-9 * np.max(np.abs(ref))
    with pytest.raises(BandedSingular):
        bordered_solve(D, U, n2q, E, r, s)  # the singular band itself


def _perturbed(scene):
    r = vs.solve_variational(scene)
    rng = np.random.default_rng(2)
    return r, r.x + 1e-3 * rng.normal(size=r.x.size), r.lam_g + 1e-3 * rng.normal(size=r.lam_g.size)


@pytest.mark.parametrize("name", ["hard/09-100k-elements.yaml", "cantilever.yaml", "euler-pinned-pinned.yaml",
                                  "coupled-helix.yaml"])
@pytest.mark.parametrize("route", ["ldl", "lu"])
def test_the_banded_newton_step_solves_the_real_kkt_system(name, route, monkeypatch):
    """On a real KKT matrix (its border: chord rows, the position gauge, frame gauges), the
    banded step is the splu one of the same system, by the block LDL^T of the tangent blocks
    and by the banded LU its growth guard falls back on (forced: MAX_GROWTH below every growth)."""
    if route == "lu":
        monkeypatch.setattr(banded, "MAX_GROWTH", -1.0)
    scene = _scene(name, 40)
    r, x, lam = _perturbed(scene)
    P = Problem(r.layout)
    k1, k2 = KKTSystem(P), KKTSystem(NumericProblem(r.layout))
    F, _ = k1.residual(x, lam, r.p)
    G = k1.generators(x, r.p, r.gauges)
    assert G.shape[1] == 0
    n = k1.n_x + k1.n_g
    ref = splu(augmented(k1.triplets(x, lam, r.p), n)).solve(-F)
    d = k2._banded_step(x, lam, r.p, F, G, r.gauges)
    assert np.max(np.abs(d - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_newton_asks_each_step_for_a_thousandth_of_its_tolerance_and_measures_where_it_lands(monkeypatch):
    """Newton's banded steps are inexact: each may stop refining at a linear residual of
    LINEAR_FRACTION of the tolerance on |F|_inf at its iterate, more than zero (the mutation:
    every step refined to rounding, the cost this saves at 10^5 elements) and no more than a
    thousandth (an inexact Newton keeps its local convergence with forcing terms below 1). What
    decides convergence is |F| measured at the point reached: below the tolerance here, computed
    afresh, and the point is the exact-step Newton's."""
    from rodopt.variational import kkt as kkt_module

    scene = _scene("cantilever.yaml", 40)
    r, x, lam = _perturbed(scene)
    kkt = KKTSystem(NumericProblem(r.layout))
    seen = []
    good = KKTSystem._banded_step

    def spy(self, x_, lam_, p_, F_, G_, gauges_, atol=0.0):
        seen.append((x_.copy(), atol))
        return good(self, x_, lam_, p_, F_, G_, gauges_, atol)

    tol = 1e-10
    monkeypatch.setattr(KKTSystem, "_banded_step", spy)
    nr = newton(kkt, x, lam, r.p, tol=tol, gauges=r.gauges)
    assert nr.converged and len(seen) == nr.iterations >= 2
    for xi, atol in seen:
        need = kkt_module.tolerance(tol, kkt.residual(xi, lam, r.p)[1])  # max |grad f|: x's alone
        assert 0.0 < atol <= 1e-3 * need, (atol, need)
    F, gscale = KKTSystem(NumericProblem(r.layout)).residual(nr.x, nr.lam, r.p)
    assert np.max(np.abs(F)) <= kkt_module.tolerance(tol, gscale)
    monkeypatch.setattr(kkt_module, "LINEAR_FRACTION", 0.0)
    exact = newton(kkt, x, lam, r.p, tol=tol, gauges=r.gauges)
    assert exact.converged and np.max(np.abs(exact.x - nr.x)) <= 1e-9

def test_the_banded_step_with_a_symmetry_gauge_solves_the_kkt_equations():
    """With an ungauged symmetry (the counter-spin of the twisted clamped rod) the step's gauge
    row is the generator xi at the node where it is largest: the banded step is splu's of the
    KKT system bordered by that row."""
    scene = _scene("twisted-clamped.yaml", 40)
    r, x, lam = _perturbed(scene)
    k1, k2 = KKTSystem(Problem(r.layout)), KKTSystem(NumericProblem(r.layout))
    F, _ = k1.residual(x, lam, r.p)
    G = k1.generators(x, r.p, r.gauges)
    assert G.shape[1] == 1
    d = k2._banded_step(x, lam, r.p, F, G, r.gauges)
    xi = G[:, 0].reshape(-1, 4)
    node = int(np.argmax(np.sum(xi * xi, 1)))
    e = np.zeros_like(xi)
    e[node] = xi[node] / np.linalg.norm(xi[node])
    n = k1.n_x + k1.n_g
    col = pad(e.ravel(), n)
    ref = splu(augmented(k1.triplets(x, lam, r.p), n, [col], [col])).solve(np.r_[-F, 0.0])[:n]
    assert np.max(np.abs(d - ref)) <= 1e-9 * np.max(np.abs(ref))


# -- mesh sequencing ---------------------------------------------------------------------


def _close(a, b, rtol):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) <= rtol * max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("name", ["cantilever.yaml", "anisotropic-tapered.yaml", "coupled-helix.yaml",
                                  "heavy-cantilever.yaml"])
def test_mesh_sequencing_gives_the_ipopt_route_answer(name, sequencing, monkeypatch):
    scene = _scene(name, 400)
    new = vs.solve_variational(scene)
    assert new.converged and new.status == sequenced.SEQUENCED and new.solver == "Newton", new.message
    assert new.guess["coarse_elements"] == 100 and "then" in new.message
    old = _ipopt_route(scene, monkeypatch)
    assert old.converged and old.status != sequenced.SEQUENCED
    a, b = new.equilibrium, old.equilibrium
    for u, v in ((a.r, b.r), (a.q, b.q), (a.force, b.force), (a.start_moment, b.start_moment), (a.n_along, b.n_along)):
        assert _close(u, v, 1e-9)
    assert abs(a.energy - b.energy) <= 1e-9 * abs(b.energy)


def test_mesh_sequencing_on_the_twisted_clamped_clamped_rod(sequencing, monkeypatch):
    """Hard case 9's scene (clamped-clamped, a half turn): the counter-spin about the clamp
    axis is gauged on each route's own start, so the answers agree up to that rotation: the
    force, the energy, each node's height and distance from the axis, the moments along it."""
    scene = _scene("hard/09-100k-elements.yaml", 400)
    new = vs.solve_variational(scene)
    assert new.converged and new.solver == "Newton", new.message
    old = _ipopt_route(scene, monkeypatch)
    a, b = new.equilibrium, old.equilibrium
    assert _close([np.linalg.norm(a.force), a.force[2]], [np.linalg.norm(b.force), b.force[2]], 1e-9)
    assert abs(a.energy - b.energy) <= 1e-9 * abs(b.energy)
    assert _close(a.r[:, 2], b.r[:, 2], 1e-9)
    assert _close(np.hypot(a.r[:, 0], a.r[:, 1]), np.hypot(b.r[:, 0], b.r[:, 1]), 1e-8)
    assert _close(a.m[:, 2], b.m[:, 2], 1e-8)


def test_the_cubic_spline_is_scipys_and_fourth_order():
    """The not-a-knot spline of the fine start against scipy's CubicSpline (an independent
    implementation) on an uneven mesh, and its error on a smooth function falling as H^4."""
    from scipy.interpolate import CubicSpline

    from rodopt.variational.guess import cubic_spline

    rng = np.random.default_rng(1)
    s = np.sort(np.r_[0.0, rng.uniform(0, 2, 28), 2.0])
    y = rng.normal(size=(30, 4))
    at = np.linspace(0, 2, 501)
    assert np.max(np.abs(cubic_spline(s, y, at) - CubicSpline(s, y)(at))) <= 1e-12
    f = lambda x: np.c_[np.sin(3 * x), np.exp(-x), np.cos(x) ** 2]  # noqa: E731
    Hs, errs = [], []
    for n in (41, 81, 161, 321):
        nodes = np.linspace(0, 2, n)
        mid = 0.5 * (nodes[1:] + nodes[:-1])  # where a cell's error is largest
        errs.append(np.max(np.abs(cubic_spline(nodes, f(nodes), mid) - f(mid))))
        Hs.append(2 / (n - 1))
    slope = np.polyfit(np.log(Hs), np.log(errs), 1)[0]
    assert abs(slope - 4) < 0.3, (slope, errs)


@pytest.mark.parametrize("name", ["hard/09-100k-elements.yaml", "hard/04-same-frame-a-plus-2pi.yaml"])
def test_the_spline_start_is_unit_and_literal_at_the_clamps(name):
    """The cubic fine start from a coarse solution: unit quaternions at every node (the spline
    overshoots |q| = 1 between the coarse nodes; normalised), the clamps' quaternions literally
    at both ends (the sheet of a + 2 pi included), and the coarse nodes' frames where the fine
    mesh has them."""
    from rodopt.scene.supports import supports_of
    from rodopt.variational.guess import interpolated_guess
    from rodopt.variational.mesh import scene_mesh

    coarse = vs.solve_variational(_scene(name, 40))
    assert coarse.converged, coarse.message
    fine = _scene(name, 400)
    sup, mesh = supports_of(fine), scene_mesh(fine)
    q, _ = interpolated_guess(sup, coarse.equilibrium.s, coarse.equilibrium.q, mesh, cubic=True)
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1)) <= 1e-15
    assert np.array_equal(q[0], sup.start_clamp) and np.array_equal(q[-1], sup.end_clamp)
    assert _close(q[::10], coarse.equilibrium.q, 1e-12)


@pytest.mark.parametrize("name", ["cantilever.yaml", "hard/09-100k-elements.yaml", "heavy-cantilever.yaml"])
def test_the_fine_start_by_the_spline_has_no_kinks(name, sequencing, monkeypatch):
    """The fine start from the coarse solution: piecewise linear, each coarse node is a kink
    (a slope jump H q'') that the fine equilibrium equations see whole; by the spline the
    first-order residual at the start is 100 times smaller or more, and Newton needs no more
    iterations. (Measured: 3e-2 -> 4e-6 on the cantilever, 5e-1 -> 5e-4 on hard case 9.)"""
    from rodopt.variational import guess

    starts = {}
    orig = sequenced.start_multipliers

    def record(kkt, coarse, x0, p):
        lam, (F0, g0) = orig(kkt, coarse, x0, p)
        F, gscale = kkt.residual(x0, lam, p)
        # the residual it hands to Newton is the one at (x0, lam), to rounding
        assert g0 == gscale and np.max(np.abs(F0 - F)) <= 1e-15 * max(1.0, gscale)
        starts[cubic] = np.max(np.abs(F)) / max(1.0, gscale)
        return lam, (F0, g0)

    monkeypatch.setattr(sequenced, "start_multipliers", record)
    good = guess.interpolated_guess
    iterations = {}
    for cubic in (False, True):
        monkeypatch.setattr(guess, "interpolated_guess", lambda *a, cubic=None, _c=cubic, **k: good(*a, cubic=_c, **k))
        vs._PROBLEMS.clear()
        r = vs.solve_variational(_scene(name, 400))
        assert r.status == sequenced.SEQUENCED, r.message
        iterations[cubic] = r.iterations
    assert starts[True] <= 1e-2 * starts[False], starts
    assert iterations[True] <= iterations[False]


def test_numpys_huge_page_hint_is_off_during_the_solve_and_restored(monkeypatch):
    """small_pages: numpy's madvise hint off inside, as it was afterwards (also after an
    exception); a NUMPY_MADVISE_HUGEPAGE the user set is left alone."""
    from numpy._core.multiarray import _set_madvise_hugepage as setter

    from rodopt.threads import small_pages

    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    before = setter(True)
    try:
        with small_pages():
            assert setter(False) is False
        assert setter(True) is True
        with pytest.raises(ZeroDivisionError), small_pages():
            1 / 0
        assert setter(True) is True
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
        with small_pages():
            assert setter(True) is True
    finally:
        setter(before)


def test_the_huge_page_hint_is_restored_after_overlapping_solves_in_two_threads(monkeypatch):
    """Two threads' small_pages blocks overlapping (A enters, B enters, A leaves, B leaves, as
    two rodopt.solve calls in a thread pool do): the hint stays off until the last block has
    left and is the user's again afterwards (each block restoring what it found left it off
    for good: B found it off, and restored that after A had put it back)."""
    import threading

    from numpy._core.multiarray import _set_madvise_hugepage as setter

    from rodopt.threads import small_pages

    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen = {}

    def first():
        with small_pages():
            a_in.set()
            b_in.wait(10)
        a_out.set()

    def second():
        a_in.wait(10)
        with small_pages():
            b_in.set()
            a_out.wait(10)
            seen["inside, after the other left"] = setter(False)

    before = setter(True)
    try:
        threads = [threading.Thread(target=first), threading.Thread(target=second)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(20)
        assert seen == {"inside, after the other left": False}
        assert setter(True) is True  # the user's hint, as before both blocks
    finally:
        setter(before)


def test_mesh_sequencing_without_a_c_compiler_gives_the_compiled_answer(sequencing, monkeypatch, caplog):
    """Where nothing compiles (compiled_functions None) the whole route runs on numpy's closed
    forms and numpy's tangent reduction: hard case 9's scene (clamped-clamped, the counter-spin
    deflated at one node) gives the generated library's answer, every step by the band (none
    falling back to the whole matrix's LU), and each banded step runs with numpy's huge-page
    hint off (small_pages around the solve)."""
    from numpy._core.multiarray import _set_madvise_hugepage as setter


    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    scene = _scene("hard/09-100k-elements.yaml", 400)
    seen = []
    init = banded.TangentBand.__init__

    def spy(self, D, U, n2q, compiled=None):
        hint = setter(False)
        setter(hint)
        seen.append((compiled is None, hint))
        init(self, D, U, n2q, compiled)

    monkeypatch.setattr(banded.TangentBand, "__init__", spy)
    if compiled_elements.compiled_functions(Diagonal()) is None:
        pytest.skip("no C compiler: the route below is the only one")
    ref = vs.solve_variational(scene)
    assert seen and all(not numpy_band and hint is False for numpy_band, hint in seen), seen
    seen.clear()
    monkeypatch.setattr(numeric, "compiled_functions", lambda law: None)
    vs._PROBLEMS.clear()
    with caplog.at_level(logging.INFO, logger="rodopt.variational"):
        r = vs.solve_variational(scene)
    assert "factorising the whole KKT matrix" not in caplog.text
    assert r.status == ref.status == sequenced.SEQUENCED, r.message
    assert seen and all(numpy_band and hint is False for numpy_band, hint in seen), seen
    assert r.iterations == ref.iterations
    a, b = r.equilibrium, ref.equilibrium
    assert abs(a.energy - b.energy) <= 1e-10 * abs(b.energy)
    for u, v in ((a.r, b.r), (a.q, b.q), (a.force, b.force), (a.m, b.m)):
        assert _close(u, v, 1e-10)


def test_mesh_sequencing_keeps_the_order_of_the_discretisation(sequencing):
    """The alpha = 3 cantilever's tip against Bisshopp-Drucker on meshes the route solves:
    the error falls as h^2 (rodopt.variational.elements.ORDER)."""
    exact = bisshopp_drucker(3.0)["delta_over_L"]
    Ns = [300, 600, 1200]
    errs = []
    for N in Ns:
        r = vs.solve_variational(_scene("cantilever-alpha3.yaml", N))
        assert r.converged and r.solver == "Newton"
        errs.append(abs(r.equilibrium.end_position[0] - exact))
    slope = np.polyfit(np.log(1.0 / np.array(Ns)), np.log(errs), 1)[0]
    assert abs(slope - 2) < 0.1, (slope, errs)


def test_a_wrong_hessian_is_caught_and_ipopt_takes_over(sequencing, monkeypatch, caplog):
    """Mutation: the closed-form Hessian at half its size (each Newton step twice too long, the
    error flipping sign instead of shrinking). Newton on the fine mesh then does not converge;
    that is reported (the note, the log) and the answer is Ipopt's on the fine mesh, not a
    point Newton left. (A smaller error in the Hessian only slows Newton down: convergence is
    judged on the residual, whose derivatives the tests above compare with CasADi's.)"""
    scene = _scene("cantilever.yaml", 400)
    good, good_c = numeric.element_hessian, compiled_elements.CompiledElements.node_blocks
    monkeypatch.setattr(numeric, "element_hessian", lambda e, c, sigma=1.0: tuple(0.5 * H for H in good(e, c, sigma)))
    monkeypatch.setattr(compiled_elements.CompiledElements, "node_blocks", lambda self, *a: tuple(0.5 * H for H in good_c(self, *a)))
    with caplog.at_level(logging.INFO, logger="rodopt.variational"):
        r = vs.solve_variational(scene)
    assert r.status != sequenced.SEQUENCED and r.solver == "Ipopt"
    assert any("mesh sequencing did not give the answer" in n and "Newton" in n for n in r.notes)
    assert "mesh sequencing" in caplog.text
    monkeypatch.setattr(numeric, "element_hessian", good)
    monkeypatch.setattr(compiled_elements.CompiledElements, "node_blocks", good_c)
    vs._PROBLEMS.clear()
    ref = vs.solve_variational(scene)
    assert ref.status == sequenced.SEQUENCED
    assert r.converged and _close(r.equilibrium.r, ref.equilibrium.r, 1e-8)


def test_newton_with_a_wrong_jacobian_reports_no_convergence(monkeypatch):
    scene = _scene("cantilever.yaml", 40)
    r = vs.solve_variational(scene)
    kkt = KKTSystem(NumericProblem(r.layout, compiled=False))
    x0 = r.x + 1e-2 * np.random.default_rng(0).normal(size=r.x.size)
    assert newton(kkt, x0, r.lam_g, r.p, tol=1e-10).converged
    good = numeric.element_hessian
    monkeypatch.setattr(numeric, "element_hessian", lambda e, c, sigma=1.0: tuple(0.5 * H for H in good(e, c, sigma)))
    kkt = KKTSystem(NumericProblem(r.layout, compiled=False))
    nr = newton(kkt, x0, r.lam_g, r.p, tol=1e-10, max_iter=8)
    assert not nr.converged and "no convergence" in nr.message


def test_the_route_is_not_taken_with_a_guess_options_or_a_coarse_start(sequencing):
    scene = _scene("cantilever.yaml", 400)
    r = vs.solve_variational(scene, guess=vs.solve_variational(scene.with_elements(100)).equilibrium.q)
    assert r.solver == "Ipopt"
    assert vs.solve_variational(scene, ipopt_overrides={"max_iter": 50}).solver == "Ipopt"
    assert vs.solve_variational(scene.replace("discretisation.coarse_to_fine", 50)).solver == "Ipopt"
    assert vs.solve_variational(scene.replace("solver.method", "newton")).solver == "Ipopt"


def test_the_stability_label_reads_the_numeric_problem(sequencing):
    """On a fine mesh the label takes the Hessian from numpy: the same label as from CasADi's."""
    from rodopt.stability import stability_of

    scene = _scene("hard/09-100k-elements.yaml", 400)
    r = vs.solve_variational(scene)
    assert isinstance(vs.problem_for(r.layout)[0], NumericProblem)
    st = stability_of(r)
    vs._PROBLEMS.clear()
    with pytest.MonkeyPatch.context() as m:
        m.setattr(sequenced, "SEQUENCE_FROM", 10**9)
        ref = stability_of(r)
    assert st.stable == ref.stable
    assert st.negative_eigenvalues == ref.negative_eigenvalues
    assert np.allclose(st.smallest_eigenvalues, ref.smallest_eigenvalues, rtol=1e-7, atol=1e-9)


def test_a_failed_coarse_solve_falls_back_to_ipopt_on_the_fine_mesh(sequencing):
    scene = _scene("cantilever.yaml", 400).replace("solver.max_iter", 1)
    r = vs.solve_variational(scene)
    assert not r.converged and r.status == "Maximum_Iterations_Exceeded"
    assert any("coarse solve on 100 elements" in n for n in r.notes)
    assert r.elements == 400


def test_a_refinement_step_gone_nan_keeps_the_solution_before_it(monkeypatch):
    """A refinement solve that returns NaN (an overflow in the correction) must not throw away
    the accurate solution it was refining: the earlier one is kept, not the NaN (which was then
    refused as singular and sent the Newton step to the whole matrix's LU)."""

    rng = np.random.default_rng(11)
    nf, k = 30, 3
    D, U, n2q, E, r, s, ref = _random_bordered(rng, nf, k)
    calls = []
    good = banded.TangentBand.solve

    def solve(self, b, **kw):
        calls.append(1)
        x = good(self, b, **kw)
        return x if len(calls) == 1 else np.full_like(x, np.nan)  # the first (with the border's columns) good

    monkeypatch.setattr(banded.TangentBand, "solve", solve)
    monkeypatch.setattr(banded, "_border_below", lambda *a: False)  # refine past the rounding floor
    z, t = bordered_solve(D, U, n2q, E, r, s, rtol=0.0, refine=20)
    assert len(calls) >= 2  # a refinement solve was taken (and went NaN)
    assert np.all(np.isfinite(z)) and np.max(np.abs(np.r_[z, t] - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_max_abs_is_numpys_max_of_abs_down_to_the_sign_of_zero():
    """numeric.max_abs (Newton's |F|_inf) against np.abs(a).max(), NaN and infinities included; an
    array of zeros gives +0.0 (max(-0.0, 0.0) is -0.0: a residual printed as '-0.00e+00')."""
    rng = np.random.default_rng(11)
    cases = [np.array(a) for a in ([-0.0], [0.0, -0.0], [-0.0, 0.0], [-3.0, 1.0], [np.nan, 1.0], [-np.inf, 2.0])]
    for a in cases + [rng.normal(size=40) for _ in range(5)]:
        want = float(np.abs(a).max())
        got = numeric.max_abs(a)
        assert (np.isnan(got) and np.isnan(want)) or (got == want and np.copysign(1.0, got) == np.copysign(1.0, want)), a
    assert numeric.max_abs(np.zeros(0)) == 0.0
