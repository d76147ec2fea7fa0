"""The Hamiltonian system (7.154-7.159) of a hyperelastic rod, written once in CasADi SX.

Phase variables x = (r, q, n, nu), 14 numbers. With m_i = nu.B_i q / 2 (7.155) and
u = u^ + phi(m) (7.156), phi = (dW/dw)^-1 the rod's constitutive law (rodopt.constitutive;
m_i / K_i for the quadratic, 7.157),
    H   = W*(m) + u^.m + n.d3(q)                                              (7.154)
    r'  = d3(q),   q' = 1/2 sum_i u_i B_i q,   n' = 0,
    nu' = 1/2 sum_i u_i B_i nu - (dd3/dq)^T n                                 (7.159)
A dead load per length f(s) adds f.r to H, so that n' = -f (rodopt.hamiltonian.loads derives it).
The law's material numbers k(s) and u^(s) come in as arguments, so the same expressions serve
uniform rods and piecewise-linear tables. The system is invariant under the scaling
s -> L s, r -> L r, n -> (K0/L^2) n, nu -> (K0/L) nu, W -> (K0/L^2) W, u^ -> u^/L (the law's
``scaled`` form): the shooting integrates it in these dimensionless numbers, so that one
absolute tolerance fits every component.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..constitutive import Diagonal, Law
from ..geometry import quaternion as quat
from ..geometry.symbolic import d3_jacobian_sx, d3_sx

STATE = 14
SLICES = {"r": slice(0, 3), "q": slice(3, 7), "n": slice(7, 10), "nu": slice(10, 14)}


def split(x: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """(r, q, n, nu) of a 14-vector of phase variables."""
    return tuple(x[SLICES[k]] for k in ("r", "q", "n", "nu"))


def body_moments_sx(q: ca.SX, nu: ca.SX) -> ca.SX:
    """m_i = nu.B_i q / 2 (7.155)."""
    return ca.vertcat(*[0.5 * ca.dot(nu, ca.mtimes(ca.DM(Bi), q)) for Bi in quat.B])


def fixed_moments_sx(q: ca.SX, nu: ca.SX) -> ca.SX:
    """mbar_i = nu.F_i q / 2 (7.160)."""
    return ca.vertcat(*[0.5 * ca.dot(nu, ca.mtimes(ca.DM(Fi), q)) for Fi in quat.F])


def vector_field_sx(x: ca.SX, K: ca.SX, uhat: ca.SX, f: ca.SX | None = None, law: Law = Diagonal()) -> ca.SX:
    """Right-hand side of (7.159) and the Hamiltonian (7.154) at one point; K holds the law's
    material numbers there, ``f`` a dead force per length (H + f.r, n' = -f), none by default."""
    r, q, n, nu = split(x)
    m = body_moments_sx(q, nu)
    u = uhat + law.strain_sx(m, K)
    Bq = [ca.mtimes(ca.DM(Bi), q) for Bi in quat.B]
    Bnu = [ca.mtimes(ca.DM(Bi), nu) for Bi in quat.B]
    dq = 0.5 * (u[0] * Bq[0] + u[1] * Bq[1] + u[2] * Bq[2])
    dnu = 0.5 * (u[0] * Bnu[0] + u[1] * Bnu[1] + u[2] * Bnu[2]) - ca.mtimes(d3_jacobian_sx(q).T, n)
    H = law.conjugate_sx(m, K) + ca.dot(uhat, m) + ca.dot(n, d3_sx(q))
    if f is None:
        return ca.vertcat(d3_sx(q), dq, ca.SX.zeros(3), dnu), H
    return ca.vertcat(d3_sx(q), dq, -f, dnu), H + ca.dot(f, r)


@lru_cache(maxsize=None)
def functions(law: Law = Diagonal()) -> dict[str, ca.Function]:
    """SX Functions: the vector field and H of (x, k, u^, f) (k the law's material numbers, f the
    dead force per length), and the integrals (7.160-7.162) of (x, k, u^), which hold where no
    load acts along the rod."""
    x = ca.SX.sym("x", STATE)
    K, uhat = ca.SX.sym("K", law.size), ca.SX.sym("uhat", 3)
    load = ca.SX.sym("f", 3)
    field, H_loaded = vector_field_sx(x, K, uhat, load, law)
    _, H = vector_field_sx(x, K, uhat, law=law)
    r, q, n, nu = split(x)
    m = body_moments_sx(q, nu)
    integrals = ca.vertcat(n, fixed_moments_sx(q, nu) + ca.cross(r, n), ca.dot(q, q), ca.dot(nu, q) + 2 * ca.dot(r, n), m[2], H)
    return {
        "vector_field": ca.Function("hamiltonian_vector_field", [x, K, uhat, load], [field], ["x", "K", "uhat", "f"], ["dx"]),
        "hamiltonian": ca.Function("hamiltonian", [x, K, uhat, load], [H_loaded], ["x", "K", "uhat", "f"], ["H"]),
        "integrals": ca.Function("hamiltonian_integrals", [x, K, uhat], [integrals], ["x", "K", "uhat"], ["I"]),
    }


# Names and row slices of the output of functions()["integrals"].
INTEGRALS = {"n": slice(0, 3), "moment": slice(3, 6), "q_norm": slice(6, 7), "gauge": slice(7, 8), "m3": slice(8, 9), "H": slice(9, 10)}


# -- numpy companions ----------------------------------------------------------------------


def body_moments(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """m_i = nu.B_i q / 2 along a sampled solution, (..., 3)."""
    return 0.5 * np.einsum("...j,ijl,...l->...i", nu, quat.B, q)


def fixed_moments(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """mbar_i = nu.F_i q / 2, the moment in the fixed frame, along a sampled solution, (..., 3)
    (7.160; the numpy companion of ``fixed_moments_sx``)."""
    return 0.5 * np.einsum("...j,ijl,...l->...i", nu, quat.F, q)


def conjugate_from_moments(q: np.ndarray, m: np.ndarray, r: np.ndarray, n: np.ndarray, gauge: float = 0.0) -> np.ndarray:
    """nu = 2 sum_i m_i B_i q + c q, with c fixed by nu.q + 2 r.n = gauge (7.162)."""
    q = np.asarray(q, float)
    qq = np.sum(q * q, -1, keepdims=True)
    c = (gauge - 2 * np.sum(np.asarray(r) * n, -1, keepdims=True)) / qq
    return 2 * np.einsum("...i,ijl,...l->...j", m, quat.B, q) + c * q


def state(r: np.ndarray, q: np.ndarray, n: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Phase-space points (..., 14) from their parts."""
    r, q, nu = (np.asarray(a, float) for a in (r, q, nu))
    n = np.broadcast_to(np.asarray(n, float), r.shape)
    return np.concatenate([r, q, n, nu], -1)
