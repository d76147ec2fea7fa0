"""Closed-form references for the tests. The shared ones are the library's
(rodopt.references: one copy); the ones only tests use are written here.

Conventions: clamp frames along +z; the buckled elastica lies in the x-z plane bending
toward +x; scipy's parameter m = k^2.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import jv

from rodopt.references import (  # noqa: F401
    bisshopp_drucker,
    elastica_clamped_clamped,
    elastica_parameter,
    elastica_pinned_pinned,
    helix_frames,
    incomplete_e,
    incomplete_f,
)


def tension_boundary_layer(T: float, beta: float, L: float = 1.0, K: float = 1.0) -> dict:
    """Cantilever clamped along +z with a dead tip force of size T at the angle beta from z in
    the x-z plane, in the limit of strong tension (lambda = sqrt(T/K), lambda L >> 1).

    The tangent angle theta(s) from z obeys K theta'' = -T sin(beta - theta); with phi =
    beta - theta the solution that aligns with the force is the pendulum's separatrix,
    tan(phi/4) = tan(beta/4) exp(-lambda s), so that m(0) = K theta'(0) = 2 sqrt(K T) sin(beta/2)
    and, integrating sin theta and cos theta with ds = -dphi / (2 lambda sin(phi/2)),
        x(L) = L sin(beta) - (2/lambda)(sin(beta) - sin(beta/2)),
        z(L) = L cos(beta) - (2/lambda)(cos(beta) - cos(beta/2)).
    The finite rod's m(L) = 0 differs from the separatrix by O(exp(-lambda L))."""
    lam = np.sqrt(T / K)

    def theta(s):
        return beta - 4 * np.arctan(np.tan(beta / 4) * np.exp(-lam * np.asarray(s)))

    return {
        "lambda": lam,
        "start_moment": 2 * np.sqrt(K * T) * np.sin(beta / 2),
        "tip": np.array([L * np.sin(beta) - 2 / lam * (np.sin(beta) - np.sin(beta / 2)), 0.0,
                         L * np.cos(beta) - 2 / lam * (np.cos(beta) - np.cos(beta / 2))]),
        "theta": theta,
        "force": T * np.array([np.sin(beta), 0.0, np.cos(beta)]),
    }


def _tan_root() -> float:
    """The first positive root of tan x = x (4.493409457909064)."""
    return brentq(lambda x: np.tan(x) - x, 4.4, 4.5, xtol=1e-15)


def euler_load(ends: str) -> float:
    """Critical compressive load P L^2/K of a straight rod (Euler): the lowest root of the
    linearised problem K w'''' + P w'' = 0 with the end conditions named."""
    return {
        "pinned-pinned": np.pi**2,
        "clamped-clamped": 4 * np.pi**2,
        "clamped-free": np.pi**2 / 4,
        "clamped-pinned": _tan_root() ** 2,  # 20.1907
    }[ends]


def _pinned_twist_determinant(kappa: float, follow: float) -> complex:
    """Linearised straight rod, L = K = 1, no tension, twisting moment M = kappa, lateral
    displacement w = x + i y held at both pins: i w'' + kappa w' + i s f = c0 (moment
    balance), with the end couple's lateral part m_perp = follow * kappa * w' at both ends
    (0: a dead axial couple, Greenhill; 1/2: semi-tangential; 1: tangential). Unknowns of
    v = w' = C e^{i kappa s} + alpha + beta s: (C, c0, f); returns det of the end conditions."""
    E = np.exp(1j * kappa)
    cols = []
    for C, a, b in np.eye(3):  # a = -i c0, b = -f (K = 1)
        beta = 1j * b / kappa
        alpha = -1j * (beta - a) / kappa
        v0, vL = C + alpha, C * E + alpha + beta
        integral = C * (E - 1) / (1j * kappa) + alpha + beta / 2  # w(L) - w(0) = 0
        cols.append([a + 1j * kappa * follow * v0, kappa * follow * (vL - v0) - 1j * b, integral])
    return np.linalg.det(np.array(cols).T)


def twisted_rod_critical_moment(ends: str) -> float:
    """M L/K at which a straight twisted rod without tension loses stability: clamped ends
    2x with tan x = x (8.98682); pins with a dead axial couple, Greenhill's 2 pi (a load with
    no potential); pins whose couple is semi-tangential (the reaction of an end whose twist
    is held and whose swing is free, as through a constant-velocity joint), the first root of
    the determinant of the linearised problem (4.91129)."""
    if ends == "clamped":
        return 2 * _tan_root()
    if ends == "ball-jointed":
        return 2 * np.pi
    if ends == "semi-tangential":
        from scipy.optimize import minimize_scalar

        r = minimize_scalar(lambda k: abs(_pinned_twist_determinant(k, 0.5)), bracket=(4.8, 4.9, 5.0), tol=1e-12)
        return float(r.x)
    raise KeyError(ends)


def heavy_cantilever_bvp(w, F, K=1.0, L=1.0):
    """The planar Kirchhoff equations of a cantilever clamped along z at s = 0, bending in the
    x-z plane, under f = (-w, 0, 0) and a tip force F = (Fx, 0, Fz): the force is known in
    closed form, n(s) = F + f (L - s) (``planar_cantilever_bvp``). Returns the tip and m(0)."""
    return planar_cantilever_bvp(lambda s: (F[0] - w * (L - s), F[2] + 0 * s), K, L)


def planar_cantilever_bvp(n, K=1.0, L=1.0):
    """A cantilever clamped along z at s = 0, free at s = L, bending in the x-z plane under
    loads in that plane whose force n(s) = (n_x(s), 0, n_z(s)) is known in closed form (n(L)
    the tip force, n' = -f); theta the angle of d3 from z (a rotation about y), m = K theta' e_y
    and m' + d3 x n = 0 give K theta'' = sin(theta) n_z - cos(theta) n_x, theta(0) = 0,
    theta'(L) = 0; x' = sin(theta), z' = cos(theta). Solved by scipy's solve_bvp to 1e-11.
    Returns the tip and m(0)."""
    def ode(s, y):
        nx, nz = n(s)
        return np.vstack([y[1], (np.sin(y[0]) * nz - np.cos(y[0]) * nx) / K, np.sin(y[0]), np.cos(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    s = np.linspace(0, L, 101)
    side = np.sign(n(np.array([0.0]))[0][0]) or 1.0  # the rod turns towards n_x(0), the load it carries
    guess = np.vstack([0.5 * side * s, 0.5 * side * np.ones_like(s), 0.25 * side * s**2, s])
    sol = solve_bvp(ode, bc, s, guess, tol=1e-11, max_nodes=100000)
    assert sol.success, sol.message
    end = sol.sol(L)
    return np.array([end[2], 0.0, end[3]]), np.array([0.0, K * sol.sol(0.0)[1], 0.0])


def greenhill_weight() -> float:
    """w L^3/K at which a column clamped at its foot buckles under its own weight: the first
    zero of J_{-1/3}(2/3 sqrt(w L^3/K)) (Greenhill 1881)."""
    x = brentq(lambda x: jv(-1.0 / 3.0, x), 1.0, 2.5)
    return (1.5 * x) ** 2
