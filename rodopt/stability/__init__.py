"""Stability of an equilibrium: the inertia of the second variation of the constrained energy.

``stability_of(result)`` for a converged :class:`~rodopt.variational.solve.VariationalResult`:
the number of negative eigenvalues of the reduced Hessian (the Morse index), its lowest
eigenvalues, and the zero modes of the scene's symmetries, which are identified by their
generators and not counted. See ``reduced`` (the operator), ``symmetries`` (zero modes),
``inertia`` (the count: Haynsworth's formula on the banded part, ``blocks``) and ``spectrum``
(shift-invert Lanczos).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..band_inertia import definite
from .inertia import InertiaError, orthonormal_rows, robust_count_below
from ..geometry import quaternion as quat
from .reduced import ReducedHessian, reduced_hessian
from .spectrum import nearest_eigenpairs
from .symmetries import zero_modes

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium
    from ..scene.schema import Scene
    from ..variational.nlp import Problem
    from ..variational.solve import VariationalResult

log = logging.getLogger("rodopt.stability")

METHOD = (
    "inertia of the Hessian of the Lagrangian on the tangent space of the constraints "
    "(Haynsworth: block LDL^T of the node blocks, or banded Cholesky or their cyclic reduction, plus the Schur "
    "complement of the constraint rows); lowest eigenvalues by shift-invert Lanczos on the block LDL^T or a banded LU; "
    "symmetry zero modes projected out"
)
UNITS = "eigenvalues of the second variation per unit rotation^2 in the L2 metric of the frame rotation (stiffness/length^2)"
# An eigenvalue (not a symmetry's zero mode) within this multiple of the zero tolerance is
# "marginal": neither its sign nor the label it would give can be trusted.
MARGINAL_MULTIPLE = 1e3
# Overlap with the derivative of the solution along s above which a marginal mode is the
# pattern sliding along the rod.
SLIDING_OVERLAP = 0.9


@dataclass
class Stability:
    """The second-variation test of an equilibrium: stable where the Hessian of (7.137) reduced to the
    constraints' tangent space, with the symmetries' zero modes taken out, has no negative
    eigenvalue; the count, the zero modes, the smallest eigenvalues and the tolerance, notes, and
    the conjugate-point test where it ran."""
    stable: bool
    negative_eigenvalues: int
    zero_modes: list[dict]
    smallest_eigenvalues: list[float]
    zero_tolerance: float
    seconds: float
    method: str = METHOD
    notes: list[str] = field(default_factory=list)
    vectors: np.ndarray | None = None  # theta~ eigenvectors (columns), for mode shapes
    reduced: ReducedHessian | None = None
    conjugate: dict | None = None  # the Hamiltonian side's second opinion (rodopt.stability.conjugate)
    scale: float = 0.0  # the material scale K_max/L^2 the eigenvalues are measured against
    marginal: dict | None = None  # the near-zero eigenvalue and its mode, where there is one

    @property
    def label(self) -> str:
        """``marginal``, ``stable`` or ``unstable``: the word to read (``stable`` alone counts
        the negative eigenvalues, which is what continuation follows)."""
        if self.marginal is not None:
            return "marginal"
        return "stable" if self.stable else "unstable"

    def to_dict(self) -> dict:
        """result.json's stability: stable, the negative eigenvalue count, zero modes, smallest
        eigenvalues (in the units stated), method, tolerance, notes and the conjugate points."""
        return {
            "label": self.label,
            "stable": self.stable,
            **({"marginal": self.marginal} if self.marginal is not None else {}),
            "negative_eigenvalues": self.negative_eigenvalues,
            "zero_modes": self.zero_modes,
            "smallest_eigenvalues": self.smallest_eigenvalues,
            "method": self.method,
            "units": UNITS,
            "zero_tolerance": self.zero_tolerance,
            "scale": self.scale,
            "seconds": self.seconds,
            "notes": self.notes,
            **({"conjugate_points": self.conjugate} if self.conjugate is not None else {}),
        }

    def in_units(self, unit: float, length: float = 1.0) -> "Stability":
        """The same labels with the eigenvalues of a scaled problem multiplied by ``unit`` and
        its arclengths (a marginal mode's extent) by ``length``."""
        self.smallest_eigenvalues = [v * unit for v in self.smallest_eigenvalues]
        self.zero_tolerance *= unit
        self.scale *= unit  # the material scale the eigenvalues are measured against, in their units
        for m in self.zero_modes:
            if "eigenvalue" in m:
                m["eigenvalue"] *= unit
        if self.marginal is not None:
            m = self.marginal
            m["eigenvalue"] *= unit
            m["zero_tolerance"] *= unit
            m["mode_extent"] = [a * length for a in m["mode_extent"]]
            m["explanation"] = marginal_explanation(m)
        return self

    def mode(self, j: int = 0) -> np.ndarray:
        """The eigenvector j as a change dx of the NLP variables (q of the free nodes)."""
        return np.asarray(self.reduced.basis @ self.vectors[:, j]).ravel()

    def describe(self) -> str:
        """One line in plain words."""
        zm = ""
        if self.zero_modes:
            names = ", ".join(m["symmetry"] for m in self.zero_modes)
            zm = f"; {len(self.zero_modes)} symmetry zero mode{'s' if len(self.zero_modes) > 1 else ''} ({names}) not counted"
        low = ", ".join(f"{v:.6g}" for v in self.smallest_eigenvalues[:3])
        if self.marginal is not None:
            head = f"MARGINAL: {self.marginal['explanation']}"
        elif self.stable:
            head = "stable: the second variation is positive"
        else:
            k = self.negative_eigenvalues
            head = f"UNSTABLE: {k} negative eigenvalue{'s' if k > 1 else ''} of the second variation (Morse index {k})"
        line = f"{head}{zm}; lowest eigenvalues {low}"
        c = self.conjugate
        if c is not None and c.get("applies"):
            verdict = "agrees" if c["agrees"] else "DISAGREES"
            line += (f"\n  conjugate-point test (Jacobi equations along the solution) {verdict}: "
                     f"{c['count']} conjugate point{'s' if c['count'] != 1 else ''} in (0, L)")
        return line


def _material_scale(problem, p: np.ndarray) -> float:
    """K0/L^2 (K0 the largest diagonal stiffness): the unit of the second variation."""
    off = problem.params.offsets
    law = problem.layout.law
    K = law.diagonal(np.asarray(p[off["material"]]).reshape(-1, law.size))
    L = float(np.sum(p[off["h"]]))
    return float(K.max()) / L**2


def stability_of(result: VariationalResult, *, count: int = 4) -> Stability:
    """Stability of a converged variational result (its x, lam_g, p, layout and gauges).
    A planar model's result is labelled on the full 3-D second variation, assembled in numpy
    at its frames (rodopt.planar.spatial): out-of-plane modes count."""
    if getattr(result, "model", "spatial") == "planar":
        st = planar_stability(result, count=count)
    else:
        from ..variational.solve import problem_for

        problem, _ = problem_for(result.layout)
        st = stability_at(problem, result.x, result.p, result.lam_g, result.gauges, count=count)
    # the NLP is solved in the scene's scales: its eigenvalues are in units of K0/L^2
    scales = getattr(result, "scales", None)
    return st.in_units(scales.force, scales.length) if scales is not None else st


def planar_stability(result: VariationalResult, *, count: int = 4) -> Stability:
    """The label of a planar solution on the spatial second variation, without a CasADi graph:
    by its in-plane and out-of-plane parts (``_split_stability``) where no constraint row or
    symmetry zero mode couples the nodes, else as any spatial second variation."""
    t0 = time.perf_counter()
    red, problem = _planar_reduced(result)
    plane = getattr(result, "plane", None)
    split = _split_stability(red, problem, result.p, result.gauges, plane.axis, count, t0) if plane is not None else None
    return split if split is not None else stability_from(red, problem, result.p, result.gauges, count=count, t0=t0)


PLANAR_METHOD = (
    "inertia of the Hessian of the Lagrangian on the tangent space of the constraints, at a planar solution by "
    "its uncoupled parts (the reflection through the plane): in-plane rotations a tridiagonal matrix (Sturm "
    "count, LAPACK's tridiagonal eigensolver), out-of-plane rotations and twist a banded one (LAPACK's banded "
    "Cholesky; its lowest eigenvalues by shift-invert Lanczos confirmed by an inertia count, else LAPACK's banded "
    "eigenvalues; eigenvectors by inverse iteration)"
)
# Largest coupling of in-plane and out-of-plane rotations (relative to the operator's scale) for
# which the planar second variation is taken as split: the reflection symmetry makes it zero
# to rounding.
SPLIT_COUPLING = 1e-12


def _split_stability(red, problem, p, gauges, axis: int, count: int, t0: float) -> Stability | None:
    """The label of a planar solution from the two parts of its second variation, or None where
    they are not separate (constraint rows or zero modes, which couple the nodes; a coupling
    beyond rounding), the out-of-plane part is not positive definite (lateral buckling: the
    general path counts it), an inverse iteration does not converge, or the mesh is tiny.

    At a planar critical point the reflection through the plane maps the in-plane rotations
    (about the normal, component ``axis`` of theta~) to themselves and the other two to minus
    themselves, so A = T (+) O: T tridiagonal (one angle per node), O of bandwidth 3 (two per
    node). Every eigenvalue of A is one of T or of O, with its multiplicity: T's by bisection,
    O's by shift-invert Lanczos (which sees a repeated one only through round-off) confirmed by
    an inertia count, else by bisection on LAPACK's banded reduction (``_out_of_plane_lowest``),
    so the lowest ones need no completion."""
    from ..band_inertia import tridiagonal_count_below
    from .spectrum import tridiagonal_lowest

    nf = len(red.q)
    if red.C.shape[0] or nf < 3:
        return None
    modes, Xi = zero_modes(gauges, red, problem, p)
    if Xi.shape[1]:
        return None
    scale = _material_scale(problem, p)
    blocks = red.node_blocks()  # the blocks A was assembled from; None where it carries none
    if blocks is None:
        return None
    Ad, Au = blocks
    others = [c for c in range(3) if c != axis]
    size = red.scale()  # from the node blocks: the general path's zero tolerance to the last bit
    tol = max(1e-9 * scale, 1e3 * np.finfo(float).eps * size)
    mixed = max(float(np.max(np.abs(Ad[:, axis, others]))), float(np.max(np.abs(Au[:, axis, others]), initial=0.0)),
                float(np.max(np.abs(Au[:, others, axis]), initial=0.0)))
    if mixed > SPLIT_COUPLING * size:
        return None
    d = Ad[:, axis, axis].copy()
    e = Au[:, axis, axis].copy()
    no = 2 * nf
    band = _out_of_plane_band(Ad, Au, axis)
    if not definite(band, -tol):  # O > -tol: nothing below
        return None
    negative = tridiagonal_count_below(d, e, -tol)
    k = negative + count
    wt, vt = tridiagonal_lowest(d, e, min(k, nf))
    wo, ritz = _out_of_plane_lowest(band, min(k, no), k, wt, blocks, axis, tol)
    picks = sorted([(w, "T", j) for j, w in enumerate(wt)] + [(w, "O", j) for j, w in enumerate(wo)])[:k]
    vals, vecs, found = [], np.zeros((3 * nf, len(picks))), []
    inplane = 3 * np.arange(nf) + axis
    outplane = (3 * np.arange(nf)[:, None] + np.array(others)[None, :]).ravel()
    for col, (w, part, j) in enumerate(picks):
        vals.append(float(w))
        if part == "T":
            vecs[inplane, col] = vt[:, j]
            continue
        x = _ritz_vector(band, float(w), scale, ritz[:, j]) if ritz is not None else None
        if x is None:
            x = _inverse_iteration(band, float(w), scale, found)
        if x is None:
            return None
        found.append((float(w), x))
        vecs[outplane, col] = x
    vals = np.asarray(vals)
    notes = []
    if len(vals) > negative and np.count_nonzero(vals < -tol) != negative:
        notes.append(f"the eigensolvers found {np.count_nonzero(vals < -tol)} negative eigenvalues, the inertia {negative}")
    C = np.zeros((0, red.size))
    marginal = marginal_mode(red, C, vals, vecs, tol, free_node_s(problem, p))
    return Stability(stable=negative == 0, negative_eigenvalues=int(negative), zero_modes=modes,
                     smallest_eigenvalues=[float(v) for v in vals], zero_tolerance=float(tol),
                     seconds=time.perf_counter() - t0, method=PLANAR_METHOD, notes=notes, vectors=vecs, reduced=red,
                     scale=scale, marginal=marginal)


def _out_of_plane_band(Ad: np.ndarray, Au: np.ndarray, axis: int) -> np.ndarray:
    """O, the out-of-plane part of the node blocks (diagonal Ad, upper Au) of a planar second
    variation (the two components other than ``axis`` at each node, in node order), in LAPACK's
    upper band form of bandwidth 3: band[3 + i - j, j] = O[i, j]."""
    kd, no = 3, 2 * len(Ad)
    band = np.zeros((kd + 1, no))
    a, b = [c for c in range(3) if c != axis]
    band[kd, 0::2], band[kd, 1::2], band[kd - 1, 1::2] = Ad[:, a, a], Ad[:, b, b], Ad[:, a, b]
    # node k to k + 1: O[2k + i, 2k + 2 + j] = Au[k, others[i], others[j]]
    band[kd - 2, 2::2], band[kd - 3, 3::2] = Au[:, a, a], Au[:, a, b]
    band[kd - 1, 2::2], band[kd - 2, 3::2] = Au[:, b, a], Au[:, b, b]
    return band


def _out_of_plane_blocks(Ad: np.ndarray, Au: np.ndarray, axis: int, x: float) -> tuple[np.ndarray, np.ndarray]:
    """The node blocks of O (+) c I: the out-of-plane part's blocks with the in-plane component
    uncoupled and at c = x + |O - x I|_max, so that O (+) c I - x I has O - x I's inertia (its
    pivot c - x > 0 adds no negative one) and the same largest entry (the factorisation's growth,
    measured against it, is O's own)."""
    others = [c for c in range(3) if c != axis]
    o = np.ix_(range(len(Ad)), others, others)
    size = max(float(np.abs(Ad[o] - x * np.eye(2)).max()), float(np.abs(Au[np.ix_(range(len(Au)), others, others)]).max(
        initial=0.0)))
    D, U = Ad.copy(), Au.copy()
    D[:, axis, :] = D[:, :, axis] = 0.0
    U[:, axis, :] = U[:, :, axis] = 0.0
    D[:, axis, axis] = x + (size if size > 0 else 1.0)
    return D, U


# The eigenvalues of tridiag(U^T, D, U) - x I move by at most this multiple of eps * growth * max |M|
# under the backward error of its unpivoted block LDL^T (gamma |L| |Delta| |L^T|, Higham ch. 9 and
# 11: gamma ~ 20 eps for 3 x 3 blocks; |L| |Delta| |L^T| of entries up to growth * max |M| on 9 block
# columns a row, the 2-norm of the error at most 9 times its largest entry), with a factor to spare
COUNT_ERROR = 256.0


def _count_error(F, blocks: tuple[np.ndarray, np.ndarray], x: float) -> float:
    """How far an eigenvalue of O - x I can lie from zero and still be counted on the wrong side
    of it by the block LDL^T ``F`` of the node blocks ``blocks`` (``_out_of_plane_blocks``: their
    largest entry is O - x I's): COUNT_ERROR eps growth max |M|."""
    D, U = blocks
    size = max(float(np.abs(D - x * np.eye(3)).max()), float(np.abs(U).max(initial=0.0)))
    return COUNT_ERROR * np.finfo(float).eps * F.growth * size


def _out_of_plane_lowest(band, k_o: int, k: int, wt: np.ndarray, blocks, axis: int, tol: float
                         ) -> tuple[np.ndarray, np.ndarray | None]:
    """The lowest eigenvalues of the out-of-plane part O (``band``) that the label needs: every one
    among the k lowest of T (+) O (``wt``: T's k lowest), with its multiplicity, and their Lanczos
    (Ritz) vectors where they are the Lanczos values (None where LAPACK's).

    Shift-invert Lanczos (spectrum.band_lowest_lanczos: O(n) flops a step) gives candidates,
    confirmed by an inertia count at x just above the k-th lowest of T's and the candidates
    (halfway to the next candidate): the negative pivots of the block LDL^T
    (rodopt.stability.ldlt) of O - x I, O's node blocks (``blocks`` with the in-plane component
    cut loose and put above x: it adds no negative pivot), are O's eigenvalues below x, which
    must be the candidates below x: none missed, none repeated unseen. Where the count differs
    or cannot be made (no compiled factorisation, a growing pivot), where x lies within the count's
    own error (``_count_error``) above a candidate (a cluster: the count could place that one above
    x and so hide a missed one) or Lanczos does not converge,
    LAPACK's banded eigenvalues (band_lowest: bisection on its banded reduction, O(n^2) flops, a
    millisecond at 400 unknowns)."""
    from .ldlt import factored
    from .spectrum import band_lowest, band_lowest_lanczos

    found = band_lowest_lanczos(band, k_o, -2.0 * tol)  # O > -tol (definite): the shift lies below it
    if found is not None:
        values, after, _ = found
        both = np.sort(np.concatenate([wt, values]))
        if len(both) >= k:
            kth = both[k - 1]
            above = [v for v in values if v > kth] + [after]
            x = kth + 0.5 * (min(above) - kth) if np.isfinite(min(above)) else kth + max(1.0, abs(kth))
            expected = int(np.count_nonzero(values < x))
            Ox = _out_of_plane_blocks(*blocks, axis, x)
            F = factored(Ox, x) if x > kth else None
            # the count is exact for a matrix within its backward error of O - x I: a candidate below x
            # within that of x could be counted above it and so make up for a copy Lanczos missed (one
            # above x counted below only refuses; one counted above, where its eigenvalue is below,
            # hides nothing: it is a candidate)
            if F is not None and F.negative == expected:
                below = values[values < x]
                if not len(below) or x - float(below.max()) > _count_error(F, Ox, x):
                    return values, found[2]
    return band_lowest(band, k_o), None


def _ritz_vector(band, w, scale, y) -> np.ndarray | None:
    """The Lanczos (Ritz) vector y of the banded O for its eigenvalue w where its residual
    |O y - w y| meets the inverse iteration's (1e-9 of the scale), else None (the inverse
    iteration then makes the vector). Converged Ritz values leave it at rounding (2e-11 on the
    alpha = 3 cantilever, whose |O| is 2e5): one banded LU and solve per eigenvalue saved."""
    x = y / np.linalg.norm(y)
    r = _band_times(band, band.shape[0] - 1, x) - w * x
    return x if np.linalg.norm(r) <= 1e-9 * max(scale, abs(w)) else None


def _inverse_iteration(band, w, scale, found, iterations=4):
    """The unit eigenvector of the banded O (``band``: LAPACK's upper symmetric form) for its
    eigenvalue w, by inverse iteration at w (the banded LU of O - w I with pivoting,
    rodopt.stability.spectrum's, factored once: the near-singular solve is what points along
    the vector), orthogonal to the vectors already found for eigenvalues within 1e-8 of it (a
    repeated eigenvalue); None where the residual |O x - w x| does not fall to 1e-9 of the
    scale."""
    from .spectrum import _BandedLU, start_vector

    kd, no = band.shape[0] - 1, band.shape[1]
    try:
        lu = _BandedLU(band, w)
    except np.linalg.LinAlgError:  # an exactly singular pivot: w is not resolved by this shift
        return None
    x = start_vector(no)
    close = [v for lam, v in found if abs(lam - w) <= 1e-8 * max(abs(w), scale)]
    for _ in range(iterations):
        for v in close:
            x = x - (v @ x) * v
        x = x / np.linalg.norm(x)
        y = lu.solve(x)
        for v in close:
            y = y - (v @ y) * v
        x = y / np.linalg.norm(y)
        r = _band_times(band, kd, x) - w * x
        if np.linalg.norm(r) <= 1e-9 * max(scale, abs(w)):
            return x
    return None


def _band_times(band: np.ndarray, kd: int, x: np.ndarray) -> np.ndarray:
    """O x for the symmetric O in LAPACK's upper band form."""
    y = band[kd] * x
    for off in range(1, kd + 1):
        a = band[kd - off, off:]
        y[:-off] += a * x[off:]
        y[off:] += a * x[:-off]
    return y


_PATTERNS: dict = {}  # the block tridiagonal patterns of planar reduced Hessians, by size


def _planar_reduced(result):
    """(reduced Hessian, what stands for the problem: its layout and parameter offsets) of a
    planar result, from the Hessian's node blocks assembled in numpy (rodopt.planar.spatial)."""
    from types import SimpleNamespace

    from ..planar.spatial import hessian_blocks
    from ..variational.nlp import parameter_layout
    from .reduced import node_weights, reduced_from_blocks

    lay = result.layout
    params = parameter_layout(lay)
    h = np.asarray(result.p[params.offsets["h"]])
    D, U, Jc = hessian_blocks(result)
    if len(_PATTERNS) > 32:  # a few mesh sizes at a time (a refinement, a sweep)
        _PATTERNS.clear()
    red = reduced_from_blocks(D, U, Jc, np.asarray(result.equilibrium.q)[lay.free_nodes], node_weights(h)[lay.free_nodes],
                              cache=_PATTERNS)
    return red, SimpleNamespace(layout=lay, params=params)


def morse_index(result: VariationalResult) -> int:
    """The Morse index alone of a converged variational result, spatial or planar (one
    factorisation, no eigenvalues): the label of rodopt.solve_many's ``checks: label``."""
    if getattr(result, "model", "spatial") == "planar":
        red, problem = _planar_reduced(result)
        return _count(red, problem, result.p, result.gauges)
    from ..variational.solve import problem_for

    problem, _ = problem_for(result.layout)
    return negative_count(problem, result.x, result.p, result.lam_g, result.gauges)


def _complete(A, C, shift, k, tol, scale):
    """The k lowest eigenpairs above ``shift``, with multiplicities: Lanczos from one start
    vector sees one copy of a degenerate eigenvalue only through round-off, so the inertia
    count up to the largest value found is checked, and missing copies are searched for with
    the vectors found added to the constraints (deflation)."""
    vals, vecs = nearest_eigenpairs(A, C, shift, k)
    for _ in range(3):
        if not len(vals):
            break
        top = vals[-1] + max(tol, 1e-9 * abs(vals[-1]))
        # the values found lie below top on null(C), so A - top I is not positive definite: no Cholesky test
        missing = robust_count_below(A, C, top, scale, cholesky=False) - len(vals)
        if missing <= 0:
            break
        more, more_vecs = nearest_eigenpairs(A, orthonormal_rows(np.vstack([C, vecs.T])), shift, missing)
        vals = np.concatenate([vals, more])
        vecs = np.column_stack([vecs, more_vecs])
        order = np.argsort(vals)[:k]
        vals, vecs = vals[order], vecs[:, order]
    return vals, vecs


def negative_count(problem: Problem, x: np.ndarray, p: np.ndarray, lam_g: np.ndarray, gauges: list[dict]) -> int:
    """The Morse index alone (one sparse factorisation): what bisection needs."""
    red = reduced_hessian(problem, np.asarray(x, float), np.asarray(p, float), np.asarray(lam_g, float))
    return _count(red, problem, p, gauges)


def _count(red: ReducedHessian, problem, p, gauges) -> int:
    """Eigenvalues below zero (beyond the zero tolerance) of the second variation ``red``,
    the symmetries' zero modes excluded."""
    _, C, scale, tol = _constrained(red, problem, p, gauges)
    return robust_count_below(red.A, C, -tol, scale)


def _constrained(red: ReducedHessian, problem, p, gauges):
    """(zero modes, orthonormal rows of the constraints and the zero modes, material scale,
    zero tolerance): what the count and the eigenvalues of ``red`` are taken against."""
    modes, Xi = zero_modes(gauges, red, problem, p)
    C = orthonormal_rows(np.vstack([red.C, Xi.T]) if Xi.shape[1] else red.C)
    scale = _material_scale(problem, p)
    tol = max(1e-9 * scale, 1e3 * np.finfo(float).eps * red.scale())
    return modes, C, scale, tol


def stability_at(problem: Problem, x: np.ndarray, p: np.ndarray, lam_g: np.ndarray, gauges: list[dict], *,
                 count: int = 4) -> Stability:
    """Stability at the point (x, lam_g) of ``problem`` with parameters p."""
    t0 = time.perf_counter()
    red = reduced_hessian(problem, np.asarray(x, float), np.asarray(p, float), np.asarray(lam_g, float))
    return stability_from(red, problem, p, gauges, count=count, t0=t0)


def stability_from(red: ReducedHessian, problem: Problem, p: np.ndarray, gauges: list[dict], *, count: int = 4, t0: float | None = None) -> Stability:
    """Stability from the reduced Hessian (``problem``: its layout and parameter offsets)."""
    t0 = time.perf_counter() if t0 is None else t0
    modes, C, scale, tol = _constrained(red, problem, p, gauges)
    notes: list[str] = []
    negative = robust_count_below(red.A, C, -tol, scale)

    shift = -0.5 * scale
    if negative:
        # a shift below the whole spectrum, so that the nearest eigenvalues are the lowest
        shift = -scale
        while robust_count_below(red.A, C, shift, scale) > 0:
            shift *= 4.0
    vals, vecs = _complete(red.A, C, shift, negative + count, tol, scale)
    if len(vals) > negative and np.count_nonzero(vals < -tol) != negative:
        notes.append(f"Lanczos found {np.count_nonzero(vals < -tol)} negative eigenvalues, the inertia {negative}")
    marginal = marginal_mode(red, C, vals, vecs, tol, free_node_s(problem, p))
    return Stability(
        stable=negative == 0,
        negative_eigenvalues=int(negative),
        zero_modes=modes,
        smallest_eigenvalues=[float(v) for v in vals],
        zero_tolerance=float(tol),
        seconds=time.perf_counter() - t0,
        notes=notes,
        vectors=vecs,
        reduced=red,
        scale=scale,
        marginal=marginal,
    )


def sliding_generator(red: ReducedHessian, s: np.ndarray) -> np.ndarray:
    """The derivative of the frames along s minus the background the ends impose, theta~
    coordinates: theta_k = u(s_k) - median(u) at the free nodes (q' = 1/2 sum u_i B_i q). A
    localized pattern (a helix, a loop) on a long rod moved along it changes the frames by
    this, to within the pattern's exponentially small tails at the ends."""
    q = red.q
    if len(q) < 3:
        return np.zeros(red.size)
    dq = np.gradient(q, s, axis=0)
    u = 2 * np.einsum("kj,ijl,kl->ki", dq, quat.B, q)
    theta = u - np.median(u, axis=0)
    return (np.sqrt(red.weights)[:, None] * theta).ravel()


def free_node_s(problem: Problem, p: np.ndarray) -> np.ndarray:
    """s at the free nodes of a problem with parameters p."""
    h = np.asarray(p[problem.params.offsets["h"]], float).ravel()
    return np.concatenate([[0.0], np.cumsum(h)])[list(problem.layout.free_nodes)]


def marginal_mode(red: ReducedHessian, C: np.ndarray, vals: np.ndarray, vecs: np.ndarray, tol: float, s: np.ndarray
                  ) -> dict | None:
    """The eigenvalue nearest zero where it lies within MARGINAL_MULTIPLE x tol, with what its
    mode is: the pattern sliding along the rod (a near-symmetry), else a fold or bifurcation."""
    vals = np.asarray(vals, float)
    if not len(vals):
        return None
    j = int(np.argmin(np.abs(vals)))
    value = float(vals[j])
    if abs(value) > MARGINAL_MULTIPLE * tol:
        return None
    v = np.asarray(vecs[:, j], float)
    g = sliding_generator(red, s)
    if C.shape[0]:
        g = g - C.T @ (C @ g)  # within the constraints, as the eigenvector is
    overlap = float(abs(v @ g) / (np.linalg.norm(v) * np.linalg.norm(g))) if np.linalg.norm(g) > 0 else 0.0
    energy = np.sum(v.reshape(-1, 3) ** 2, axis=1)
    cum = np.cumsum(energy) / max(float(np.sum(energy)), 1e-300)
    span = [float(s[min(np.searchsorted(cum, 0.05), len(s) - 1)]), float(s[min(np.searchsorted(cum, 0.95), len(s) - 1)])]
    out = {"eigenvalue": value, "zero_tolerance": float(tol), "multiple": MARGINAL_MULTIPLE,
           "sliding_overlap": overlap, "mode_extent": span,
           "mode": "sliding" if overlap >= SLIDING_OVERLAP else "near-zero"}
    out["explanation"] = marginal_explanation(out)
    return out


def marginal_explanation(m: dict) -> str:
    """The plain words of a marginal mode (``marginal_mode``'s dict), in its numbers' units."""
    value, tol, overlap, span = m["eigenvalue"], m["zero_tolerance"], m["sliding_overlap"], m["mode_extent"]
    head = (f"the eigenvalue {value:.3g} of the second variation is within {m['multiple']:g} x its zero tolerance "
            f"{tol:.2g}, so its sign, and the label, cannot be trusted")
    if m["mode"] == "sliding":
        return (f"{head}; its mode is the pattern sliding along the rod (overlap {overlap:.2f} with the "
                f"derivative of the solution along s, 90% of it between s = {span[0]:.3g} and {span[1]:.3g}): a near-symmetry of a long rod, whose energy changes only by the exponentially "
                "small interaction of the pattern's tails with the ends, so where the pattern sits is barely "
                "determined (and the shooting's Newton matrix is nearly singular)")
    return (f"{head}; its mode is not a sliding pattern (overlap {overlap:.2f}): a fold or "
            "bifurcation is near, or a near-symmetry the scene does not name")


# The inertia count can only be wrong where an eigenvalue of the second variation is within the
# discretisation's and the solve's error of zero; a lowest |eigenvalue| above this fraction of
# the material scale K/L^2 (a compressed column within 0.5 % of Euler's load has 0.1 pi^2/4
# ~ 0.25 at a clamped-free end, 0.4 pinned) is far from any such error (O((lambda h)^2) of
# it, 1e-4 at 200 elements), and the test would only repeat the label.
SECOND_OPINION_MARGIN = 0.05


def nearest_zero(stability: Stability) -> float:
    """The eigenvalue nearest zero among those computed (symmetry zero modes excluded)."""
    vals = np.asarray(stability.smallest_eigenvalues, float)
    return float(vals[np.argmin(np.abs(vals))]) if vals.size else float("nan")


def second_opinion_needed(stability: Stability, mode: str = "auto") -> tuple[bool, str]:
    """Whether the conjugate-point test adds information, and why not where it does not."""
    if mode == "always":
        return True, ""
    if mode == "never":
        return False, "not run: solver.second_opinion is never"
    lam = nearest_zero(stability)
    scale = stability.scale
    if not np.isfinite(lam) or not scale or abs(lam) < SECOND_OPINION_MARGIN * scale:
        return True, ""
    return False, (f"not run: the eigenvalue nearest zero, {lam:.4g} ({abs(lam) / scale:.3g} K/L^2), is far "
                   f"from zero (margin {SECOND_OPINION_MARGIN:g} K/L^2), so the inertia label stands on its own; "
                   "solver.second_opinion: always runs the test")


def second_opinion(stability: Stability, scene: Scene, equilibrium: Equilibrium, gauges: list[dict], *,
                   along: str = "the variational solution") -> dict:
    """Attach the conjugate-point test (where it applies and adds information: see
    ``second_opinion_needed`` and ``solver.second_opinion``) and whether it agrees with the inertia."""
    from .conjugate import conjugate_points_of, inapplicable, state_of

    run, reason = second_opinion_needed(stability, getattr(scene.solver, "second_opinion", "auto"))
    if not run and not inapplicable(scene, state_of(equilibrium, 0), gauges):
        stability.conjugate = {"applies": False, "skipped": True, "reason": reason}
        return stability.conjugate
    test = conjugate_points_of(scene, equilibrium, gauges=gauges).to_dict()
    test["along"] = f"integrated from the state at s = 0 of {along}"
    if test["applies"]:
        test["agrees"] = test["count"] == stability.negative_eigenvalues
        if not test["agrees"]:
            stability.notes.append(f"the conjugate-point test counts {test['count']} conjugate points, the inertia "
                                   f"{stability.negative_eigenvalues} negative eigenvalues")
    stability.conjugate = test
    return test


__all__ = ["Stability", "stability_of", "stability_at", "negative_count", "second_opinion", "marginal_mode", "InertiaError",
           "MARGINAL_MULTIPLE"]
