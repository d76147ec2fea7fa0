"""The discrete energy as an Ipopt problem, with structured exact derivatives.

Unknowns: the Euler parameters of the nodes that are not clamped (a clamped end is a
parameter, so no redundant constraint is ever posed). Constraints:
  - |q_k|^2 = 1 at every free node: with the clamps this is the discrete q.q' = 0
    (|q_k+1|^2 - |q_k|^2 = 2h q.q' exactly at the midpoint) and unit norm at one end;
  - "tangent-sum" rows  sum_{k<c} a.T_k + sum_k b.T_k = target: the chord components held
    at both ends (7.140-7.141) and, where a rigid rotation is free, a position gauge;
  - "frame" rows  v.q_k = 0: gauges fixing a free spin or rotation at one node.
Dead loads, at the ends and along the rod, enter the objective as sum_k w_k . T_k, one weight
per element (the load carried beyond it: rodopt.variational.loads), so positions stay eliminated.

CasADi would find the Hessian of this graph by colouring and repeated sweeps, which costs
more than the solve; the element Hessians (8x8, one SX function mapped over the elements)
are assembled here into the block-tridiagonal pattern directly. Construction is linear in N
and the problem is built once per layout and called with the scene's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..constitutive import Diagonal, Law
from .elements import TRIU4, element_functions

DIAG_IN_TRIU = [TRIU4.index((i, i)) for i in range(4)]


@dataclass(frozen=True)
class Layout:
    """What the problem's structure depends on; the numbers come in as parameters."""

    elements: int
    clamp_start: bool
    clamp_end: bool
    chord: tuple[int, ...]  # components j with sum T_j = target (held at both ends)
    position_gauge: int | None = None  # node c of the position gauge row, if any
    frame_gauges: tuple[int, ...] = ()  # nodes with a frame gauge row
    law: Law = Diagonal()  # the form of the strain energy (its numbers are the "material" parameters)

    @property
    def nodes(self) -> int:
        """N + 1, the number of nodes."""
        return self.elements + 1

    @cached_property
    def free_nodes(self) -> np.ndarray:
        lo = 1 if self.clamp_start else 0
        hi = self.elements if self.clamp_end else self.elements + 1
        return np.arange(lo, hi)

    @property
    def tangent_rows(self) -> int:
        """The constraint rows on the chord: one per held component, and the position gauge."""
        return len(self.chord) + (self.position_gauge is not None)

    @property
    def n_x(self) -> int:
        """The number of NLP unknowns: four Euler parameters per free node."""
        return 4 * len(self.free_nodes)

    @property
    def n_g(self) -> int:
        """The number of constraints: chord and gauge rows, one unit norm per free node, frame gauges."""
        return self.tangent_rows + len(self.free_nodes) + len(self.frame_gauges)

    def row_slices(self) -> dict[str, slice]:
        """The constraint rows of each kind: chord, position gauge, norm, frame gauge."""
        t, f = self.tangent_rows, len(self.free_nodes)
        c = len(self.chord)
        return {
            "chord": slice(0, c),
            "position_gauge": slice(c, t),
            "norm": slice(t, t + f),
            "frame_gauge": slice(t + f, t + f + len(self.frame_gauges)),
        }


@dataclass(frozen=True)
class ParameterLayout:
    """Offsets of the named parameters inside the flat parameter vector p."""

    sizes: tuple[tuple[str, int], ...]

    @cached_property
    def offsets(self) -> dict[str, slice]:
        out, pos = {}, 0
        for name, n in self.sizes:
            out[name] = slice(pos, pos + n)
            pos += n
        return out

    @property
    def size(self) -> int:
        """The length of the NLP parameter vector."""
        return sum(n for _, n in self.sizes)

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """The NLP parameter vector from {name: values}; ValueError naming a wrong-sized entry."""
        p = np.zeros(self.size)
        for name, sl in self.offsets.items():
            v = np.ravel(np.asarray(values[name], float), order="F")
            if v.size != sl.stop - sl.start:
                raise ValueError(f"parameter {name}: expected {sl.stop - sl.start} values, got {v.size}")
            p[sl] = v
        return p


def parameter_layout(layout: Layout) -> ParameterLayout:
    """The NLP parameters of a layout: element lengths, K and û per element, the dead-load
    weights, the chord target, the clamps' quaternions and the gauges' numbers."""
    N = layout.elements
    sizes = [("h", N), ("material", layout.law.size * N), ("uhat", 3 * N), ("w", 3 * N), ("chord_target", len(layout.chord))]
    if layout.clamp_start:
        sizes.append(("q_start", 4))
    if layout.clamp_end:
        sizes.append(("q_end", 4))
    if layout.position_gauge is not None:
        sizes += [("gauge_before", 3), ("gauge_all", 3), ("gauge_target", 1)]
    sizes.append(("frame_gauge", 4 * len(layout.frame_gauges)))
    return ParameterLayout(tuple(sizes))


class Problem:
    """The NLP of one layout: build once, solve many times with different numbers."""

    solver_options: dict = {}  # further nlpsol options (see compiled.CompiledProblem)

    def __init__(self, layout: Layout, *, options: dict | None = None):
        self.layout = layout
        self.params = parameter_layout(layout)
        self._build()
        self._solvers: dict = {}

    # -- symbolic pieces ------------------------------------------------------------------
    def _split(self, p):
        off = self.params.offsets
        N = self.layout.elements
        get = lambda name: p[off[name]]  # noqa: E731
        out = {
            "h": ca.reshape(get("h"), 1, N),
            "material": ca.reshape(get("material"), self.layout.law.size, N),
            "uhat": ca.reshape(get("uhat"), 3, N),
            "w": ca.reshape(get("w"), 3, N),
            "chord_target": get("chord_target"),
        }
        for name in ("q_start", "q_end", "gauge_before", "gauge_all", "gauge_target"):
            if name in off:
                out[name] = get(name)
        out["frame_gauge"] = ca.reshape(get("frame_gauge"), 4, len(self.layout.frame_gauges))
        return out

    def _nodes(self, x, P):
        parts = []
        if self.layout.clamp_start:
            parts.append(P["q_start"])
        parts.append(ca.reshape(x, 4, len(self.layout.free_nodes)))
        if self.layout.clamp_end:
            parts.append(P["q_end"])
        return ca.horzcat(*parts)

    def _row_weights(self, P) -> list:
        """Per-element 3-vector weights (3 x N) of every tangent-sum row."""
        N = self.layout.elements
        rows = []
        for j in self.layout.chord:
            e = np.zeros((3, N))
            e[j] = 1.0
            rows.append(ca.DM(e))
        c = self.layout.position_gauge
        if c is not None:
            mask = ca.DM((np.arange(N) < c).astype(float)[None, :])
            rows.append(ca.mtimes(P["gauge_before"], mask) + ca.repmat(P["gauge_all"], 1, N))
        return rows

    def _free_columns(self, node_matrix):
        lo = 1 if self.layout.clamp_start else 0
        hi = self.layout.elements if self.layout.clamp_end else self.layout.elements + 1
        return node_matrix[:, lo:hi]

    @staticmethod
    def _scatter(a, b):
        """Node values from element contributions at their first (a) and second (b) node."""
        z = ca.MX(a.size1(), 1)
        return ca.horzcat(a, z) + ca.horzcat(z, b)

    def _build(self) -> None:
        lay = self.layout
        N, nf, nt = lay.elements, len(lay.free_nodes), lay.tangent_rows
        fns = element_functions(lay.law)
        value = fns["value"].map(N)
        grad = fns["gradient"].map(N)
        tjac = fns["tangent_jacobian"].map(N)
        hess = fns["hessian"].map(N)

        x = ca.MX.sym("x", lay.n_x)
        p = ca.MX.sym("p", self.params.size)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", lay.n_g)
        P = self._split(p)
        Q = self._nodes(x, P)
        QA, QB = Q[:, :-1], Q[:, 1:]
        Xm = ca.reshape(x, 4, nf)

        W, T = value(QA, QB, P["h"], P["material"], P["uhat"])
        Tsum = ca.sum2(T)
        f = ca.sum1(ca.sum2(W)) + ca.sum1(ca.sum2(P["w"] * T))

        weights = self._row_weights(P)
        tangent_rows = []
        for i, j in enumerate(lay.chord):
            tangent_rows.append(Tsum[j] - P["chord_target"][i])
        if lay.position_gauge is not None:
            c = lay.position_gauge
            before = ca.sum2(T[:, :c]) if c > 0 else ca.MX.zeros(3, 1)
            tangent_rows.append(ca.dot(P["gauge_before"], before) + ca.dot(P["gauge_all"], Tsum) - P["gauge_target"])
        frame_rows = [ca.dot(P["frame_gauge"][:, i], Q[:, k]) for i, k in enumerate(lay.frame_gauges)]
        g = ca.vertcat(*tangent_rows, ca.transpose(ca.sum1(Xm * Xm) - 1), *frame_rows)

        # gradient of f
        ga, gb = grad(QA, QB, P["h"], P["material"], P["uhat"], P["w"])
        grad_f = ca.vec(self._free_columns(self._scatter(ga, gb)))

        # Jacobian of g, compressed-column order
        Ja, Jb = tjac(QA, QB, P["h"])
        blocks = []
        for Wr in weights:
            node_a = ca.vertcat(*[ca.sum1(Wr * Ja[3 * c:3 * c + 3, :]) for c in range(4)])
            node_b = ca.vertcat(*[ca.sum1(Wr * Jb[3 * c:3 * c + 3, :]) for c in range(4)])
            blocks.append(ca.transpose(ca.vec(self._free_columns(self._scatter(node_a, node_b)))))
        blocks.append(ca.transpose(2 * x))
        M = ca.vertcat(*blocks)  # (nt + 1) x n_x: column i holds the entries of variable i
        src = ca.vertcat(ca.vec(M), ca.vec(P["frame_gauge"]))
        jac_sp, jac_idx = self._jacobian_pattern()
        J = ca.sparsity_cast(src[jac_idx], jac_sp)

        # Hessian of the Lagrangian, upper triangle
        lam_t = lam_g[0:nt]
        mu = lam_g[nt:nt + nf]
        C = lam_f * P["w"]
        for r, Wr in enumerate(weights):
            C = C + lam_t[r] * Wr
        Haa, Hab, Hbb = hess(QA, QB, P["h"], P["material"], P["uhat"], lam_f, C)
        diag = self._scatter(Haa, Hbb)
        mu_nodes = ca.horzcat(*(
            ([ca.MX.zeros(1, 1)] if lay.clamp_start else [])
            + [ca.transpose(mu)]
            + ([ca.MX.zeros(1, 1)] if lay.clamp_end else [])
        ))
        mu_rows = ca.MX(10, lay.nodes)
        for d in DIAG_IN_TRIU:
            mu_rows[d, :] = 2 * mu_nodes
        diag = diag + mu_rows
        hsrc = ca.vertcat(ca.vec(Hab), ca.vec(diag))
        hess_sp, hess_idx = self._hessian_pattern()
        H = ca.sparsity_cast(hsrc[hess_idx], hess_sp)

        self.x, self.p = x, p
        self.nlp = {"x": x, "p": p, "f": f, "g": g}
        self.derivatives = {
            "grad_f": ca.Function("grad_f", [x, p], [f, grad_f], ["x", "p"], ["f", "grad"]),
            "jac_g": ca.Function("jac_g", [x, p], [g, J], ["x", "p"], ["g", "jac"]),
            "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["hess"]),
        }
        self.evaluate = ca.Function("evaluate", [x, p], [f, g, Tsum, ca.sum1(ca.sum2(W))], ["x", "p"], ["f", "g", "chord", "elastic"])

    # -- sparsity patterns (numpy, linear in N) -------------------------------------------
    def _jacobian_pattern(self):
        lay = self.layout
        nf, nt, ng = len(lay.free_nodes), lay.tangent_rows, len(lay.frame_gauges)
        n_x = lay.n_x
        per = nt + 1
        var = np.arange(n_x)
        # Column of variable i: the tangent-sum rows, its node's norm row, then frame rows.
        R = np.full((n_x, per + ng), -1, dtype=np.int64)
        S = np.full((n_x, per + ng), -1, dtype=np.int64)
        R[:, :nt] = np.arange(nt)
        R[:, nt] = nt + var // 4
        S[:, :per] = var[:, None] * per + np.arange(per)
        free_index = {int(k): i for i, k in enumerate(lay.free_nodes)}
        for gi, k in enumerate(lay.frame_gauges):
            cols = 4 * free_index[int(k)] + np.arange(4)
            R[cols, per + gi] = nt + nf + gi
            S[cols, per + gi] = per * n_x + 4 * gi + np.arange(4)
        keep = R >= 0
        colind = np.concatenate([[0], np.cumsum(keep.sum(1))])
        sp = ca.Sparsity(lay.n_g, n_x, colind.tolist(), R[keep].tolist())
        return sp, S[keep].tolist()

    def _hessian_pattern(self):
        lay = self.layout
        free = lay.free_nodes
        nf = len(free)
        diag_base = 16 * lay.elements
        # Column 4i + c of free node i (mesh node k): first the coupling block with node k-1
        # (entry (a, c) of element k-1's Hab) when node k-1 is free, then its own diagonal block.
        has_prev = np.r_[False, np.diff(free) == 1][:, None]
        width = 4 + 4
        R = np.full((nf, 4, width), -1, dtype=np.int64)
        S = np.full((nf, 4, width), -1, dtype=np.int64)
        for c in range(4):
            entries = [t for t, (_, cc) in enumerate(TRIU4) if cc == c]
            own_rows = [TRIU4[t][0] for t in entries]
            R[:, c, :4] = np.where(has_prev, 4 * (np.arange(nf) - 1)[:, None] + np.arange(4), -1)
            S[:, c, :4] = 16 * (free - 1)[:, None] + 4 * c + np.arange(4)
            R[:, c, 4:4 + len(entries)] = 4 * np.arange(nf)[:, None] + np.array(own_rows)
            S[:, c, 4:4 + len(entries)] = diag_base + 10 * free[:, None] + np.array(entries)
        R = R.reshape(4 * nf, width)
        S = S.reshape(4 * nf, width)
        keep = R >= 0
        colind = np.concatenate([[0], np.cumsum(keep.sum(1))])
        sp = ca.Sparsity(lay.n_x, lay.n_x, colind.tolist(), R[keep].tolist())
        return sp, S[keep].tolist()

    # -- solver --------------------------------------------------------------------------
    def solver(self, ipopt_options: dict, *, callback: ca.Callback | None = None) -> ca.Function:
        """An Ipopt solver for these options and iteration callback (cached: reuse the same
        callback object across solves to keep the cache hit)."""
        key = (tuple(sorted(ipopt_options.items())), id(callback) if callback is not None else None)
        if key not in self._solvers:
            opts = {
                "print_time": False,
                "error_on_fail": False,
                # NaN at a trial point is Ipopt's to handle (it backtracks); the status says so
                "show_eval_warnings": False,
                # there are no bounds and no use for parameter sensitivities: skip that work
                "calc_lam_p": False,
                "ipopt": dict(ipopt_options),
                **self.derivatives,
                **self.solver_options,
            }
            if callback is not None:
                opts["iteration_callback"] = callback
            self._solvers[key] = ca.nlpsol("rod", "ipopt", self.nlp, opts)
        return self._solvers[key]
