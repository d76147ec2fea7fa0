"""The derivatives of the discrete energy (7.137) in numpy closed forms, for every element at
once: what Newton on a fine mesh needs without a CasADi graph (rodopt.variational.sequenced).

On element [s_k, s_k+1] (rodopt.variational.elements: u_i = (2/h) qb.B_i qa, W_e = h W(u - u^; k),
T = h d3(qm)/|qm|^2, qm = (qa + qb)/2, d3_j(q) = q^T A_j q):
    dW_e/dqa = h sum_i m_i (2/h) B_i^T qb,   dW_e/dqb = h sum_i m_i (2/h) B_i qa    (m = dW/dw, 7.149)
    d2W_e    = h G^T C G + 2 sum_i m_i [[0, B_i^T], [B_i, 0]]        (G = du/dz, C = d2W/dw2)
and for c.T = h f/g, f = qm^T M qm, g = qm^T qm, M = sum_j c_j A_j:
    grad = h (2Mq/g - 2 f q/g^2) / 2 at either node,
    hess = h (2M/g - 4 (Mq q^T + q q^T M)/g^2 - 2 f I/g^2 + 8 f q q^T/g^3) / 4 in every node pair.
The law enters only through its numpy moment and Hessian (rodopt.constitutive), so every law
has these closed forms; a test compares them with CasADi's derivatives of the same SX
(rodopt.variational.elements) to 1e-13.

``NumericProblem`` stands for a layout's ``Problem`` wherever only its derivatives at a point
are read (Newton, the stability label): the Hessian and Jacobian come as triplets in numpy,
and anything else (Ipopt, forward derivatives in the parameters) is delegated to the CasADi
problem, built the first time it is asked for.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..constitutive import Law
from ..geometry import quaternion as quat
from . import compiled_elements
from .compiled_elements import CompiledElements, compiled_functions
from .elements import A_FLAT as _A_FLAT, B_FLAT as _B_FLAT, B_JL as _B_JL, B_LJ as _B_LJ
from .nlp import Layout, Problem, parameter_layout


def strain_gradients(qa: np.ndarray, qb: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """du_i/dqa and du_i/dqb, (N, 3, 4) each."""
    s = (2.0 / h)[:, None, None]
    N = len(h)
    return s * (qb @ _B_LJ).reshape(N, 3, 4), s * (qa @ _B_JL).reshape(N, 3, 4)


def tangent_hessian(qm: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The Hessian in qm (N, 4, 4) of f/g = qm^T M qm / qm^T qm, M = sum_j c_j A_j (c (N, 3))."""
    M = (c @ _A_FLAT).reshape(-1, 4, 4)
    Mq = np.einsum("kab,kb->ka", M, qm)
    g = np.sum(qm * qm, 1)[:, None]
    f = np.sum(qm * Mq, 1)[:, None]
    g3 = g[:, :, None]
    outer = Mq[:, :, None] * qm[:, None, :]
    hess = M * (2 / g3)
    hess -= (outer + outer.transpose(0, 2, 1)) * (4 / g3**2)
    hess += (8 * f / g**3)[:, :, None] * (qm[:, :, None] * qm[:, None, :])
    hess[:, range(4), range(4)] -= 2 * f / g**2
    return hess


def element_terms(law: Law, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray) -> dict:
    """Per element, what every derivative is made of: W_e (N,), T (N, 3), the strain gradients
    ga, gb (N, 3, 4), the moments m (N, 3), the gradients of W_e at qa and qb (N, 4 each) and
    the tangent Jacobian dT/dqa = dT/dqb (N, 3, 4); d(c.T)/dqa = c^T dT/dqa."""
    qm = 0.5 * (qa + qb)
    gm = np.sum(qm * qm, 1)[:, None]
    d3m = quat.d3(qm)
    T = h[:, None] * d3m / gm
    ga, gb = strain_gradients(qa, qb, h)
    w = np.einsum("kij,kj->ki", ga, qa) - uhat  # u_i = (2/h) qb.B_i qa = du_i/dqa . qa
    m = law.moment(w, k)
    hm = h[:, None] * m
    G = quat.d3_jacobian(qm)
    JT = (0.5 * h / gm[:, 0])[:, None, None] * (G - (2 / gm)[:, :, None] * d3m[:, :, None] * qm[:, None, :])
    return {"law": law, "k": k, "h": h, "qm": qm, "w": w, "m": m, "ga": ga, "gb": gb, "W": h * law.energy(w, k), "T": T,
            "dWa": np.einsum("ki,kij->kj", hm, ga), "dWb": np.einsum("ki,kij->kj", hm, gb), "JT": JT}


def element_hessian(e: dict, c: np.ndarray, sigma: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The node blocks (Haa, Hab, Hbb), (N, 4, 4) each, of the Hessian of sigma W_e + c.T per
    element, from ``element_terms``."""
    ga, gb, h = e["ga"], e["gb"], e["h"]
    N = len(h)
    C = e["law"].hessian(e["w"], e["k"]) * (sigma * h)[:, None, None]
    CGa, CGb = C @ ga, C @ gb
    gaT = np.swapaxes(ga, 1, 2)
    Haa, Hab, Hbb = gaT @ CGa, gaT @ CGb, np.swapaxes(gb, 1, 2) @ CGb
    Hab += 2 * sigma * (e["m"] @ _B_FLAT).reshape(N, 4, 4).transpose(0, 2, 1)  # 2 sum_i m_i B_i^T
    quarter = tangent_hessian(e["qm"], c) * (0.25 * h)[:, None, None]
    Haa += quarter
    Hab += quarter
    Hbb += quarter
    return Haa, Hab, Hbb


def element_functions_numeric(law: Law, qa: np.ndarray, qb: np.ndarray, h: np.ndarray, k: np.ndarray, uhat: np.ndarray,
                              w: np.ndarray, sigma: float, c: np.ndarray) -> dict:
    """The outputs of rodopt.variational.elements.element_functions(law) for all elements at
    once, in numpy: value (W, T), gradient of W + w.T, tangent Jacobian, Hessian blocks of
    sigma W + c.T (what a test compares with CasADi's)."""
    e = element_terms(law, qa, qb, h, k, uhat)
    dT = np.einsum("ki,kia->ka", w, e["JT"])
    Haa, Hab, Hbb = element_hessian(e, c, sigma)
    return {"W": e["W"], "T": e["T"], "grad_a": e["dWa"] + dT, "grad_b": e["dWb"] + dT, "tangent_jacobian": e["JT"],
            "Haa": Haa, "Hab": Hab, "Hbb": Hbb}


class NumericProblem:
    """A layout's problem whose derivatives at a point are computed in numpy (module doc)."""

    monitor = None  # the Ipopt monitor of rodopt.variational.solve, set where Ipopt is used

    def __init__(self, layout: Layout, *, compiled: bool = True):
        self.layout = layout
        self.params = parameter_layout(layout)
        self._full: Problem | None = None
        self._last = None
        self._use_compiled = compiled

    @cached_property
    def compiled(self) -> CompiledElements | None:
        """The law's element functions as generated C (compiled on first use), or None: numpy."""
        return compiled_functions(self.layout.law) if self._use_compiled else None

    # -- what is not computed here: the CasADi problem, built on first use ------------------
    @property
    def full(self) -> Problem:
        """The CasADi problem of the layout (Ipopt, forward derivatives in p), built on first use."""
        if self._full is None:
            self._full = Problem(self.layout)
        return self._full

    def __getattr__(self, name):
        if name.startswith("_") or name in ("layout", "params"):
            raise AttributeError(name)
        return getattr(self.full, name)

    # -- the numbers of p -----------------------------------------------------------------
    def unpack(self, p: np.ndarray) -> dict:
        """The parameters of p by name, element arrays (N, .)."""
        off, N = self.params.offsets, self.layout.elements
        p = np.asarray(p, float)
        out = {name: p[sl] for name, sl in off.items()}
        out["material"] = out["material"].reshape(N, self.layout.law.size)
        for name in ("uhat", "w"):
            out[name] = out[name].reshape(N, 3)
        out["frame_gauge"] = out["frame_gauge"].reshape(len(self.layout.frame_gauges), 4).T
        return out

    def nodes(self, x: np.ndarray, P: dict) -> np.ndarray:
        """q at every node (N+1, 4): the free nodes from x, the clamps from p."""
        lay = self.layout
        q = np.empty((lay.nodes, 4))
        q[lay.free_nodes] = np.reshape(x, (-1, 4))
        if lay.clamp_start:
            q[0] = P["q_start"]
        if lay.clamp_end:
            q[-1] = P["q_end"]
        return q

    def row_weights(self, P: dict) -> list[np.ndarray | None]:
        """The per-element 3-vector weights (N, 3) of every tangent-sum row (nlp.Problem._row_weights);
        None for a chord row, whose weight is one component everywhere (the row of dT/dq, and
        lam added to that component of c, are read directly)."""
        N, nc = self.layout.elements, len(self.layout.chord)
        rows: list[np.ndarray | None] = [None] * nc
        for a, b, cut in self._row_specs(P)[nc:]:  # w_r(e) = b + (e < cut) a
            rows.append((np.arange(N) < cut).astype(float)[:, None] * a[None, :] + b[None, :])
        return rows

    @cached_property
    def _lo(self) -> int:
        return 1 if self.layout.clamp_start else 0

    def _free(self, node_values: np.ndarray) -> np.ndarray:
        free = self.layout.free_nodes  # contiguous: a view
        return node_values[free[0]:free[-1] + 1]

    @staticmethod
    def node_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Node values from element contributions at their first (a) and second (b) node."""
        out = np.zeros((len(a) + 1,) + a.shape[1:])
        out[:-1] += a
        out[1:] += b
        return out

    # -- the pieces of the KKT system ------------------------------------------------------
    def point(self, x: np.ndarray, p: np.ndarray) -> dict:
        """Everything at (x, p) that does not depend on the multipliers: f, grad f (n_x), g (n_g),
        the tangent rows' node gradients Jt (nt, nf, 4), the element terms; the last point is
        kept (Newton asks for the residual and then the step at the same point)."""
        x = np.asarray(x, float).ravel()
        p = np.asarray(p, float)
        last = self._last
        same_p = last is not None and np.array_equal(last[1], p)
        if same_p and np.array_equal(last[0], x):
            return last[2]
        kept = last[1] if same_p else p.copy()  # p is the same at every Newton step: 8 MB at 10^5 elements
        P = self.unpack(kept)
        q = self.nodes(x, P)
        if self.compiled is not None:
            pt = self._point_compiled(q, P)
        else:
            pt = self._point_numpy(q, P)
        self._last = (x.copy(), kept, pt)
        return pt

    def _row_specs(self, P: dict) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """Each tangent row's weight w_r(e) = b + (e < cut) a as (a, b, cut) (the rows of row_weights)."""
        rows = []
        for j in self.layout.chord:
            b = np.zeros(3)
            b[j] = 1.0
            rows.append((np.zeros(3), b, 0))
        if self.layout.position_gauge is not None:
            rows.append((P["gauge_before"], P["gauge_all"], int(self.layout.position_gauge)))
        return rows

    def _constraints(self, q: np.ndarray, P: dict, Tsum: np.ndarray, gauge_value: float | None) -> np.ndarray:
        """g (n_g): the tangent rows from the sums of T, the unit norms, the frame gauges."""
        lay = self.layout
        rows = lay.row_slices()
        g = np.empty(lay.n_g)
        tr = [Tsum[j] - P["chord_target"][i] for i, j in enumerate(lay.chord)]
        if lay.position_gauge is not None:
            tr.append(gauge_value - P["gauge_target"][0])
        g[rows["chord"].start:rows["position_gauge"].stop] = tr
        qf = self._free(q)
        g[rows["norm"]] = np.einsum("ka,ka->k", qf, qf) - 1
        fg = P["frame_gauge"]
        g[rows["frame_gauge"]] = [fg[:, i] @ q[k] for i, k in enumerate(lay.frame_gauges)]
        return g

    def _point_compiled(self, q: np.ndarray, P: dict) -> dict:
        lay = self.layout
        free = lay.free_nodes
        loads = P["w"] if np.any(P["w"]) else None  # loads along the rod: their potential w.T
        qa, qb = q[:-1], q[1:]
        s = self.compiled.point_terms(qa, qb, P["h"], P["material"], P["uhat"], loads, int(free[0]), len(free),
                                      self._row_specs(P))
        gauge = s["rows"][len(lay.chord)] if lay.position_gauge is not None else None
        e = {"k": P["material"], "h": P["h"], "qa": qa, "qb": qb, "uhat": P["uhat"], "compiled": self.compiled}
        return {"f": s["W"] + s["wT"], "grad": s["grad"].ravel(), "g": self._constraints(q, P, s["T"], gauge),
                "Jt": s["Jt"], "q": q, "P": P, "weights": self.row_weights(P), "elements": e, "elastic": s["W"],
                "chord": s["T"], "frame_gauge": P["frame_gauge"]}

    def _point_numpy(self, q: np.ndarray, P: dict) -> dict:
        lay = self.layout
        e = element_terms(lay.law, q[:-1], q[1:], P["h"], P["material"], P["uhat"])
        weights = self.row_weights(P)
        W, T, JT = e["W"], e["T"], e["JT"]
        if np.any(P["w"]):  # loads along the rod: their potential w.T
            dT = np.einsum("ki,kia->ka", P["w"], JT)
            grad = self._free(self.node_sum(e["dWa"] + dT, e["dWb"] + dT)).ravel()
        else:
            grad = self._free(self.node_sum(e["dWa"], e["dWb"])).ravel()
        Tsum = T.sum(0)
        gauge = None
        if lay.position_gauge is not None:
            gauge = P["gauge_before"] @ T[:lay.position_gauge].sum(0) + P["gauge_all"] @ Tsum
        Jt = np.empty((lay.tangent_rows, len(lay.free_nodes), 4))
        for r, Wr in enumerate(weights):
            # a chord row's weight is one component everywhere: its row of dT/dq
            half = JT[:, lay.chord[r], :] if r < len(lay.chord) else np.einsum("ki,kia->ka", Wr, JT)
            Jt[r] = self._free(self.node_sum(half, half))
        return {"f": float(np.sum(W) + np.sum(P["w"] * T)), "grad": grad, "g": self._constraints(q, P, Tsum, gauge),
                "Jt": Jt, "q": q, "P": P, "weights": weights, "elements": e, "elastic": float(np.sum(W)), "chord": Tsum,
                "frame_gauge": P["frame_gauge"]}

    def hessian_blocks(self, pt: dict, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Hessian of the Lagrangian at a point by free-node blocks: D (nf, 4, 4), the 2 mu_k I
        of the norm rows included, and U (nf - 1, 4, 4), node k to k + 1."""
        lay = self.layout
        c = pt["P"]["w"].copy()
        for r, Wr in enumerate(pt["weights"]):
            if r < len(lay.chord):
                c[:, lay.chord[r]] += lam[r]
            else:
                c += lam[r] * Wr
        e = pt["elements"]
        free = lay.free_nodes
        if "compiled" in e:
            return compiled_elements.node_blocks_compiled(e, c, int(free[0]), len(free), lam[lay.row_slices()["norm"]])
        Haa, Hab, Hbb = element_hessian(e, c)
        D = self._free(self.node_sum(Haa, Hbb))
        D[:, range(4), range(4)] += 2 * lam[lay.row_slices()["norm"]][:, None]
        return D, Hab[free[0]:free[-1]].copy()

    def residual(self, x: np.ndarray, lam: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, float]:
        """F = [grad f + J^T lam; g] and max |grad f| (kkt.KKTSystem.residual)."""
        pt = self.point(x, p)
        return self.residual_from(pt, lam), (max_abs(pt["grad"]) if self.layout.n_x else 0.0)

    def residual_from(self, pt: dict, lam: np.ndarray) -> np.ndarray:
        """F at a point computed by ``point``."""
        lay = self.layout
        rows = lay.row_slices()
        nt = lay.tangent_rows
        F = np.empty(lay.n_x + lay.n_g)
        r = F[:lay.n_x]
        # into F itself, one temporary at most: at 10^5 nodes each is 3 MB of memory touched first
        np.multiply(self._free(pt["q"]), 2 * lam[rows["norm"]][:, None], out=r.reshape(-1, 4))
        r += pt["grad"]
        if nt:
            r += pt["Jt"].reshape(nt, -1).T @ lam[:nt]
        for i, k in enumerate(lay.frame_gauges):
            idx = self.free_index(k)
            r[4 * idx:4 * idx + 4] += lam[rows["frame_gauge"]][i] * pt["frame_gauge"][:, i]
        F[lay.n_x:] = pt["g"]
        return F

    def free_index(self, k: int) -> int:
        """The index among the free nodes of node k."""
        return int(k) - self._lo

    # -- CasADi-shaped outputs for what reads a Problem's derivatives (stability) -----------
    @cached_property
    def derivatives(self) -> dict:
        """``hess_lag``(x, p, 1, lam) and ``jac_g``(x, p) as in nlp.Problem, their matrices
        as ``Triplets`` (nonzeros, sparsity().get_triplet(), shape)."""
        return {"hess_lag": self._hess_lag, "jac_g": self._jac_g, "grad_f": self._grad_f}

    def _grad_f(self, x, p):
        pt = self.point(x, p)
        return pt["f"], pt["grad"]

    def hessian_triplets(self, D: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, values) of the upper triangle of the Hessian from its node blocks."""
        r, c, idx = self._hess_pattern
        v = np.concatenate([D.reshape(-1), U.reshape(-1)])[idx]
        return r, c, v

    @cached_property
    def _hess_pattern(self):
        nf = len(self.layout.free_nodes)
        a, b = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
        k = np.arange(nf)[:, None, None]
        dr, dc = (4 * k + a).ravel(), (4 * k + b).ravel()
        up = (a <= b).ravel()
        keep_d = np.broadcast_to(up, (nf, 16)).ravel()
        ku = np.arange(max(nf - 1, 0))[:, None, None]
        ur, uc = (4 * ku + a).ravel(), (4 * (ku + 1) + b).ravel()
        rows = np.concatenate([dr[keep_d], ur])
        cols = np.concatenate([dc[keep_d], uc])
        idx = np.concatenate([np.flatnonzero(keep_d), 16 * nf + np.arange(len(ur))])
        return rows, cols, idx

    def _hess_lag(self, x, p, lam_f, lam_g):
        if float(lam_f) != 1.0:
            raise ValueError("NumericProblem: the Hessian of the Lagrangian with lam_f = 1 only")
        D, U = self.hessian_blocks(self.point(x, p), np.asarray(lam_g, float).ravel())
        r, c, v = self.hessian_triplets(D, U)
        return Triplets(v, r, c, (self.layout.n_x, self.layout.n_x))

    def jacobian_triplets(self, pt: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, values) of the constraint Jacobian at a point computed by ``point``."""
        lay = self.layout
        nt = lay.tangent_rows
        rows = lay.row_slices()
        n_x = lay.n_x
        r = [np.repeat(np.arange(nt), n_x), rows["norm"].start + np.arange(n_x) // 4]
        c = [np.tile(np.arange(n_x), nt), np.arange(n_x)]
        v = [pt["Jt"].reshape(nt, n_x).ravel(), 2 * pt["q"][lay.free_nodes].ravel()]
        fg = pt["frame_gauge"]
        for i, k in enumerate(lay.frame_gauges):
            idx = self.free_index(k)
            r.append(np.full(4, rows["frame_gauge"].start + i))
            c.append(4 * idx + np.arange(4))
            v.append(fg[:, i])
        return np.concatenate(r), np.concatenate(c), np.concatenate(v)

    def _jac_g(self, x, p):
        pt = self.point(x, p)
        r, c, v = self.jacobian_triplets(pt)
        return pt["g"], Triplets(v, r, c, (self.layout.n_g, self.layout.n_x))


class Triplets:
    """A sparse matrix in the shape CasADi's DM is read by rodopt.variational.sparsity
    (``nonzeros()``, ``sparsity().get_triplet()``, ``shape``)."""

    def __init__(self, values: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]):
        self._v, self._r, self._c, self.shape = values, rows, cols, shape

    def nonzeros(self) -> np.ndarray:
        """The values, in the order of the triplets."""
        return self._v

    def sparsity(self) -> "Triplets":
        """Itself: get_triplet() gives the pattern."""
        return self

    def get_triplet(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the nonzeros."""
        return self._r, self._c


def max_abs(a: np.ndarray) -> float:
    """max |a_i| (0 for an empty array; NaN where a holds one) without the array |a|; abs() for
    an array of zeros, where max(-0.0, 0.0) is -0.0 (np.abs(a).max()'s 0.0, not a '-0.00e+00')."""
    return float(abs(max(a.max(), -a.min()))) if a.size else 0.0
