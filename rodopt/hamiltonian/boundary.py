"""The unknown initial values of the shooting and the end conditions they must meet.

All numbers are dimensionless (``material.Scales``). Unknowns w0 at s = 0:
  - r(0)_j for the position components the start leaves free (the end holds them);
  - n_j(0) for the components held at both ends (the chord multipliers, 7.140-7.141); the
    other components of n(0) are set by the dead loads, n(0) = F(L) + all loads along the rod
    or -F(0) (rodopt.scene.loads.start_force): force balance holds by n' = -f and the jumps;
  - a clamped start: q(0) is the literal clamp and the body moments m(0) are unknown;
    a moment-free start: m(0) = 0 and q(0) = exp(psi) q_ref through the normalised
    q_ref + 1/2 sum_i psi_i F_i q_ref, psi restricted to the directions that no free
    symmetry moves (the slice).
nu(0) = 2 sum_i m_i B_i q + c q with c = -2 r(0).n/|q|^2: the gauge nu.q + 2 r.n = 0 (7.162).
|q(0)| = 1 by construction, so the integral |q|^2 needs no condition.

End conditions at s = L:
  - r(L)_j = held value;
  - a clamped end: B_i Q.q(L) = 0 (i = 1, 2, 3): q(L) parallel to the literal Q; with
    |q(L)| = |q(0)| = 1 (an integral) this is q(L) = +-Q, and the sign is checked afterwards;
  - a moment-free end: mbar(L) = 0, except along the directions an integral already settles:
    d3 for the isotropic spin (m3 is an integral and m3(0) = 0), the axis a of a free rigid
    rotation (the axial moment (mbar + r x n).a is an integral and vanishes at both ends).
An isotropic rod whose clamps point along an axis of rotational symmetry of the supports
has one more family of equilibria (``symmetry.counter_spin``): then the unknowns are kept
orthogonal to the orbit through the start, w0 = w_ref + E xi, and the end condition with the
largest coefficient in the linearised Noether identity J(L) = J(0) = 0 is left out.
The unknowns and conditions are equally many, and the Jacobian is nonsingular at an
isolated equilibrium (modulo the gauged families). The full set of end conditions, redundant rows included, is
checked after convergence (``full_residual``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..geometry import quaternion as quat
from ..geometry.symbolic import d3_sx
from ..scene.loads import LoadModel, start_force
from ..scene.supports import Supports
from . import system
from .material import Scales
from .symmetry import CounterSpin

SYMMETRY_TOLERANCE = 1e-6


def _complement(vectors: list[np.ndarray]) -> np.ndarray:
    """Orthonormal basis (3 x k) of the complement of span(vectors) in R^3."""
    if not vectors:
        return np.eye(3)
    A = np.array(vectors)
    _, sv, vt = np.linalg.svd(A)
    rank = int(np.sum(sv > SYMMETRY_TOLERANCE))
    return vt[rank:].T


@dataclass(frozen=True)
class Boundary:
    """What the ends fix and what stays unknown at s = 0; numbers scaled."""

    free_start: tuple[int, ...]  # components of r(0) that are unknown
    chord: tuple[int, ...]  # components of n that are unknown
    held_end: tuple[int, ...]  # components of r(L) that are conditions
    start_clamped: bool
    end_clamped: bool
    end_moment_rows: str  # "all", "spin", "rotation", "spin+rotation", or "none" (clamped end)
    slice_dim: int  # number of psi unknowns of a moment-free start
    values: dict = field(default_factory=dict, compare=False, hash=False)
    symmetries: tuple[str, ...] = ()
    dropped_row: int | None = None  # the end condition a counter-spin gauge leaves out

    @property
    def key(self) -> tuple:
        """What the boundary holds, as a hashable key: two scenes with one key share a compiled
        shooting structure."""
        return (self.free_start, self.chord, self.held_end, self.start_clamped, self.end_clamped,
                self.end_moment_rows, self.slice_dim, self.dropped_row)

    @property
    def counter_spin(self) -> bool:
        """True where one end condition is left out for the counter-spin gauge (an isotropic rod
        clamped on its axis)."""
        return self.dropped_row is not None

    @property
    def n_full(self) -> int:
        """Unknowns before the counter-spin gauge."""
        return len(self.free_start) + len(self.chord) + (3 if self.start_clamped else self.slice_dim)

    @property
    def n_unknowns(self) -> int:
        """The shooting unknowns at s = 0 (free start positions, the force components along the
        chord, three moments at a clamped start or the free frame's parameters), less one for the
        counter-spin gauge."""
        return self.n_full - self.counter_spin

    @property
    def n_conditions(self) -> int:
        """The end conditions at s = L: held positions, a clamp's three frame rows or the free end's
        moment rows, less one for the counter-spin gauge."""
        rows = {"all": 3, "spin": 2, "rotation": 2, "spin+rotation": 1, "none": 0}[self.end_moment_rows]
        return len(self.held_end) + (3 if self.end_clamped else 0) + rows - self.counter_spin

    def condition_kinds(self) -> list[str]:
        """What each end condition measures ("position", "frame" or "moment"), in row order."""
        rows = {"all": 3, "spin": 2, "rotation": 2, "spin+rotation": 1, "none": 0}[self.end_moment_rows]
        kinds = ["position"] * len(self.held_end) + (["frame"] * 3 if self.end_clamped else ["moment"] * rows)
        if self.counter_spin:
            del kinds[self.dropped_row]
        return kinds

    def unknown_kinds(self) -> list[str]:
        """What each unknown of w0 is ("position", "force", "moment" or "frame"); under the
        counter-spin gauge the unknowns mix them ("mixed")."""
        if self.counter_spin:
            return ["mixed"] * self.n_unknowns
        return (["position"] * len(self.free_start) + ["force"] * len(self.chord)
                + (["moment"] * 3 if self.start_clamped else ["frame"] * self.slice_dim))

    # -- parameters ----------------------------------------------------------------------
    MAX_W = 8
    PARAMS = (("r0", 3), ("n", 3), ("q0", 4), ("slice", 9), ("r_end", 3), ("q_end", 4), ("axis", 3), ("perp", 6),
              ("w_ref", MAX_W), ("w_basis", MAX_W * MAX_W))

    @classmethod
    def param_size(cls) -> int:
        """The length of the packed parameter vector (every entry of PARAMS)."""
        return sum(n for _, n in cls.PARAMS)

    def pack(self) -> np.ndarray:
        """The boundary's numbers as one parameter vector, in the order of PARAMS."""
        return np.concatenate([np.ravel(self.values[name], order="F") for name, _ in self.PARAMS])

    @classmethod
    def unpack(cls, p: np.ndarray | ca.MX | ca.SX) -> dict:
        """The parameter vector p split by the names of PARAMS (numpy or CasADi slices)."""
        out, pos = {}, 0
        for name, n in cls.PARAMS:
            out[name] = p[pos:pos + n]
            pos += n
        return out

    # -- symbolic pieces ---------------------------------------------------------------------
    def initial_state(self, w0: ca.MX | ca.SX, p: ca.MX | ca.SX) -> ca.MX | ca.SX:
        """x(0) (14) from the unknowns w0 and the parameters p (CasADi expressions)."""
        P = self.unpack(p)
        if self.counter_spin:
            d = self.n_full
            E = ca.reshape(P["w_basis"], self.MAX_W, self.MAX_W)[:d, : d - 1]
            w0 = P["w_ref"][:d] + ca.mtimes(E, w0)
        pos = 0
        r0 = [P["r0"][j] for j in range(3)]
        for j in self.free_start:
            r0[j] = w0[pos]
            pos += 1
        n = [P["n"][j] for j in range(3)]
        for j in self.chord:
            n[j] = w0[pos]
            pos += 1
        r0, n = ca.vertcat(*r0), ca.vertcat(*n)
        if self.start_clamped:
            q0 = P["q0"]
            m0 = w0[pos:pos + 3]
        else:
            qref = P["q0"]
            E = ca.reshape(P["slice"], 3, 3)[:, : self.slice_dim]
            psi = ca.mtimes(E, w0[pos:pos + self.slice_dim]) if self.slice_dim else ca.MX.zeros(3, 1)
            lifted = qref + 0.5 * sum(psi[i] * ca.mtimes(ca.DM(quat.F[i]), qref) for i in range(3))
            q0 = lifted / ca.sqrt(ca.dot(lifted, lifted))
            m0 = ca.MX.zeros(3, 1)
        Bq = [ca.mtimes(ca.DM(Bi), q0) for Bi in quat.B]
        c = -2 * ca.dot(r0, n) / ca.dot(q0, q0)
        nu0 = 2 * (m0[0] * Bq[0] + m0[1] * Bq[1] + m0[2] * Bq[2]) + c * q0
        return ca.vertcat(r0, q0, n, nu0)

    def conditions(self, xL: ca.MX | ca.SX, p: ca.MX | ca.SX) -> ca.MX | ca.SX:
        """The end conditions at s = L (CasADi expressions), n_conditions rows."""
        P = self.unpack(p)
        r, q, nu = xL[0:3], xL[3:7], xL[10:14]
        rows = [r[j] - P["r_end"][j] for j in self.held_end]
        if self.end_clamped:
            rows += [ca.dot(ca.mtimes(ca.DM(Bi), P["q_end"]), q) for Bi in quat.B]
        else:
            mbar = system.fixed_moments_sx(q, nu)
            kind = self.end_moment_rows
            if kind == "all":
                rows += [mbar[i] for i in range(3)]
            elif kind == "spin":
                mb = system.body_moments_sx(q, nu)
                rows += [mb[0], mb[1]]
            elif kind == "rotation":
                perp = ca.reshape(P["perp"], 3, 2)
                rows += [ca.dot(perp[:, 0], mbar), ca.dot(perp[:, 1], mbar)]
            elif kind == "spin+rotation":
                rows += [ca.dot(ca.cross(P["axis"], d3_sx(q)), mbar)]
        if self.counter_spin:
            del rows[self.dropped_row]
        return ca.vertcat(*rows) if rows else ca.MX(0, 1)

    # -- numbers ---------------------------------------------------------------------------
    def unknowns_from(self, x0: np.ndarray) -> np.ndarray:
        """w0 for a start state x(0) (scaled); psi = 0 because q_ref is the start's q(0)."""
        r0, q0, n, nu0 = x0[0:3], x0[3:7], x0[7:10], x0[10:14]
        parts = [r0[list(self.free_start)], n[list(self.chord)]]
        if self.start_clamped:
            parts.append(system.body_moments(q0, nu0))
        else:
            parts.append(np.zeros(self.slice_dim))
        w = np.concatenate(parts)
        if self.counter_spin:
            d = self.n_full
            E = self.values["w_basis"][:d, : d - 1]
            return E.T @ (w - self.values["w_ref"][:d])
        return w

    def dropped_row_allowance(self, X: np.ndarray) -> float:
        """How far the end condition the counter-spin gauge leaves out may miss: the drift of
        J = (mbar + (r - p) x n).a - m3 along the sampled trajectory X (scaled, (k, 14)) divided
        by the condition's weight in the linearised J(L) = J(0) (a force nearly along the
        axis weighs the held positions by |n x a| only). 0 without that gauge."""
        if not self.counter_spin:
            return 0.0
        a, p = self.values["counter_axis"], self.values["counter_point"]
        r, q, n, nu = X[:, 0:3], X[:, 3:7], X[:, 7:10], X[:, 10:14]
        mbar = system.fixed_moments(q, nu)
        m3 = system.body_moments(q, nu)[:, 2]
        J = (mbar + np.cross(r - p, n)) @ a - m3
        return float(np.max(np.abs(J - J[0]))) / max(self.values["dropped_weight"], 1e-300)

    def full_residual(self, xL: np.ndarray) -> dict[str, float]:
        """Every end condition of the scene at x(L), redundant ones included (scaled, max norms)."""
        v = self.values
        r, q, n, nu = xL[0:3], xL[3:7], xL[7:10], xL[10:14]
        out = {}
        if self.held_end:
            j = list(self.held_end)
            out["end_position"] = float(np.max(np.abs(r[j] - v["r_end"][j])))
        if self.end_clamped:
            out["end_quaternion"] = float(np.max(np.abs(q - v["q_end"])))
        else:
            mbar = system.fixed_moments(q, nu)
            out["end_moment"] = float(np.max(np.abs(mbar)))
        known = [j for j in range(3) if j not in self.chord]
        if known:
            expected = v.get("n_end", v["n"])  # n(L) = n(0) - all the loads along the rod
            out["force_balance"] = float(np.max(np.abs(n[known] - expected[known])))
        return out


def _counter_spin_gauge(b: Boundary, cs: CounterSpin, scales: Scales, x0: np.ndarray, xL: np.ndarray):
    """(w_ref, basis of the unknowns orthogonal to the orbit, dropped end row) or None where the
    orbit through the start is degenerate (e.g. a straight rod, which the motion leaves alone)."""
    a, p = cs.axis, cs.point / scales.length
    r0, q0, n, nu0 = x0[0:3], x0[3:7], x0[7:10], x0[10:14]
    # orbit tangent in the unknowns: r0 and n turn about a, m0 turns about e3 = a in the body
    # frame of the clamp, a free q0 turns about a and spins back about its own d3
    g = [np.cross(a, r0 - p)[list(b.free_start)], np.cross(a, n)[list(b.chord)]]
    if b.start_clamped:
        g.append(np.cross([0.0, 0.0, 1.0], system.body_moments(q0, nu0)))
    else:
        g.append(b.values["slice"][:, : b.slice_dim].T @ (a - quat.d3(q0)))
    g = np.concatenate(g)
    # linearised J(L) = J(0) = 0: (n x a).dr + (a x mbar).theta = 0 at a clamped end,
    # (a - d3).mbar = 0 at a moment-free one
    qL, nL, nuL = xL[3:7], xL[7:10], xL[10:14]
    mbar = system.fixed_moments(qL, nuL)
    y = [np.cross(nL, a)[list(b.held_end)]]
    if b.end_clamped:
        y.append(-2 * quat.directors(b.values["q_end"]).T @ np.cross(a, mbar))
    else:
        y.append(a - quat.d3(qL) / np.dot(qL, qL))
    y = np.concatenate(y)
    scale = max(1.0, np.max(np.abs(x0)))
    if np.linalg.norm(g) < 1e-8 * scale or np.max(np.abs(y)) < 1e-8 * scale:
        return None
    g = g / np.linalg.norm(g)
    d = len(g)
    basis = np.zeros((Boundary.MAX_W, Boundary.MAX_W))
    basis[:d, : d - 1] = _complement_n(g)
    w_ref = np.zeros(Boundary.MAX_W)
    w_ref[:d] = b.unknowns_from(x0)
    return w_ref, basis, int(np.argmax(np.abs(y))), float(np.max(np.abs(y)))


def _complement_n(g: np.ndarray) -> np.ndarray:
    """Orthonormal basis (d x d-1) of the complement of the unit vector g."""
    _, _, vt = np.linalg.svd(g[None, :])
    return vt[1:].T


def boundary_of(sup: Supports, scales: Scales, x0: np.ndarray, xL: np.ndarray | None = None,
                counter: CounterSpin | None = None, model: LoadModel | None = None) -> Boundary:
    """The boundary layout of a scene's supports. x0 (and xL) are the start's scaled states at
    s = 0 (and L); ``counter`` the counter-spin symmetry of the scene, if any; ``model`` its
    loads along the rod, if any."""
    q_ref = x0[3:7]
    L, Fs = scales.length, scales.force
    held_start = sup.held_start
    free_start = tuple(j for j in range(3) if not held_start[j])
    chord = sup.chord_components
    held_end = tuple(j for j in range(3) if sup.held_end[j])
    r0 = np.nan_to_num(sup.start_position) / L
    dead = sup.dead_force if model is None else start_force(sup, model)
    n = np.nan_to_num(dead) / Fs
    r_end = np.nan_to_num(sup.end_position) / L
    start_clamped = sup.start_clamp is not None
    end_clamped = sup.end_clamp is not None
    q_ref = np.asarray(q_ref, float) / np.linalg.norm(q_ref)

    excluded, symmetries = [], []
    axis = np.zeros(3)
    perp = np.zeros((3, 2))
    if sup.spin:
        excluded.append(quat.d3(q_ref))
        symmetries.append("spin")
    if sup.rotation_axis is not None:
        axis = np.asarray(sup.rotation_axis, float)
        perp = _complement([axis])
        if not (sup.spin and np.linalg.norm(np.cross(axis, quat.d3(q_ref))) < SYMMETRY_TOLERANCE):
            excluded.append(axis)
            symmetries.append("rotation")
    slice_basis = np.zeros((3, 3))
    E = _complement(excluded)
    slice_basis[:, : E.shape[1]] = E
    if end_clamped:
        rows = "none"
    else:
        rows = {(): "all", ("spin",): "spin", ("rotation",): "rotation", ("spin", "rotation"): "spin+rotation"}[tuple(symmetries)]
    values = {
        "r0": r0,
        "n": n,
        "q0": np.asarray(sup.start_clamp, float) if start_clamped else q_ref,
        "slice": slice_basis,
        "r_end": r_end,
        "q_end": np.asarray(sup.end_clamp, float) if end_clamped else np.zeros(4),
        "axis": axis,
        "perp": perp,
        "w_ref": np.zeros(Boundary.MAX_W),
        "w_basis": np.zeros((Boundary.MAX_W, Boundary.MAX_W)),
        "n_end": n - (0.0 if model is None else model.total() / Fs),  # checked, not a parameter
    }
    b = Boundary(
        free_start=free_start,
        chord=chord,
        held_end=held_end,
        start_clamped=start_clamped,
        end_clamped=end_clamped,
        end_moment_rows=rows,
        slice_dim=0 if start_clamped else E.shape[1],
        values=values,
        symmetries=tuple(symmetries),
    )
    if counter is None or xL is None:
        return b
    gauge = _counter_spin_gauge(b, counter, scales, np.asarray(x0, float), np.asarray(xL, float))
    if gauge is None:
        return b
    w_ref, basis, row, weight = gauge
    # the dropped row holds through J(L) = J(0): to the integral's drift divided by its weight
    values.update(w_ref=w_ref, w_basis=basis, dropped_weight=weight, counter_axis=np.asarray(counter.axis, float),
                  counter_point=np.asarray(counter.point, float) / scales.length)
    return replace(b, values=values, symmetries=b.symmetries + ("counter-spin",), dropped_row=row)
