"""Closed-form references from ../shared/THEORY.md, derived and written as named functions.

Conventions: clamp frames along +z; the buckled elastica lies in the x-z plane bending
toward +x; scipy's parameter m = k^2.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipj, ellipk


_GL_X, _GL_W = np.polynomial.legendre.leggauss(80)


def _gauss(f, phi):
    """int_0^phi f(t) dt for |phi| <= pi/2 and an analytic integrand, to rounding."""
    phi = np.asarray(phi, float)
    t = 0.5 * phi[..., None] * (_GL_X + 1)
    return 0.5 * phi * np.sum(_GL_W * f(t), -1)


def incomplete_e(phi, m):
    """E(phi, m). Not scipy's ellipeinc: it returns wrong values at isolated amplitudes
    (scipy 1.17.1: ellipeinc(1.27714625532249, 0.6975955793907668) = 1.3873, the integral
    is 1.0765)."""
    phi = np.asarray(phi, float)
    n = np.round(phi / np.pi)
    return 2 * n * ellipe(m) + _gauss(lambda t: np.sqrt(1 - m * np.sin(t) ** 2), phi - n * np.pi)


def incomplete_f(phi, m):
    """F(phi, m) for |phi| <= pi/2, by the same quadrature."""
    return _gauss(lambda t: 1 / np.sqrt(1 - m * np.sin(t) ** 2), phi)


def elastica_parameter(D_over_L: float) -> float:
    """m with D/L = 2E(m)/K(m) - 1 (inflectional elastica, first mode)."""
    return brentq(lambda m: 2 * ellipe(m) / ellipk(m) - 1 - D_over_L, 1e-14, 1 - 1e-14, xtol=1e-15)


def elastica_clamped_clamped(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First clamped-clamped mode: P L^2/K = 16 K(m)^2, end moment 8 k K(m) K/L, and its shape."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    lam = 4 * ellipk(m) / L

    def shape(s):
        sn, cn, dn, ph = ellipj(lam * np.asarray(s), m)
        return np.stack([2 * k / lam * (1 - cn), np.zeros_like(s), -s + 2 / lam * incomplete_e(ph, m)], -1)

    return {"m": m, "P": 16 * ellipk(m) ** 2 * K / L**2, "end_moment": 8 * k * ellipk(m) * K / L, "shape": shape}


def elastica_pinned_pinned(D: float, L: float = 1.0, K: float = 1.0) -> dict:
    """First pinned-pinned mode: P L^2/K = 4 K(m)^2 and its shape (bulging toward +x or -x)."""
    m = elastica_parameter(D / L)
    k = np.sqrt(m)
    Km = ellipk(m)
    lam = 2 * Km / L

    def shape(s):
        s = np.asarray(s)
        sn, cn, dn, ph = ellipj(lam * s + Km, m)
        _, _, _, ph0 = ellipj(Km, m)
        return np.stack([-2 * k / lam * cn, np.zeros_like(s), -s + 2 / lam * (incomplete_e(ph, m) - incomplete_e(ph0, m))], -1)

    return {"m": m, "P": 4 * Km**2 * K / L**2, "shape": shape}


def bisshopp_drucker(alpha: float) -> dict:
    """Cantilever with a dead tip force P perpendicular to the clamp, alpha = P L^2/K:
    sqrt(alpha) = K(m) - F(phi1, m), sin(phi1) = 1/(k sqrt 2); tip deflection along the force
    delta/L = 1 - (2/sqrt(alpha)) (E(m) - E(phi1, m))."""

    def phi1(m):
        return np.arcsin(min(1.0, 1 / np.sqrt(2 * m)))

    f = lambda m: ellipk(m) - incomplete_f(phi1(m), m) - np.sqrt(alpha)  # noqa: E731
    m = brentq(f, 0.5 + 1e-15, 1 - 1e-15, xtol=1e-16)
    delta = 1 - 2 / np.sqrt(alpha) * (ellipe(m) - incomplete_e(phi1(m), m))
    return {"m": m, "delta_over_L": delta}


def helix_frames(s: np.ndarray, uhat: np.ndarray, q0=(0.0, 0.0, 0.0, 1.0)) -> dict:
    """Unloaded rod with constant unstressed strains: the frame turns at the constant body
    rate uhat, so R(s) = R0 exp(s [uhat]x) and r(s) = R0 int_0^s exp(t [uhat]x) e3 dt."""
    from scipy.linalg import expm

    from rodopt.geometry import quaternion as quat

    R0 = quat.directors(np.asarray(q0, float))
    W = np.array([[0, -uhat[2], uhat[1]], [uhat[2], 0, -uhat[0]], [-uhat[1], uhat[0], 0]])
    w = np.linalg.norm(uhat)
    # closed form of int exp(t W) dt e3 (Rodrigues), valid for w > 0
    e3 = np.array([0.0, 0.0, 1.0])
    a = uhat / w
    out = []
    for si in np.atleast_1d(s):
        along = np.dot(a, e3) * a * si
        perp = e3 - np.dot(a, e3) * a
        rot = (np.sin(w * si) / w) * perp + ((1 - np.cos(w * si)) / w) * np.cross(a, perp)
        out.append(R0 @ (along + rot))
    frames = [R0 @ expm(si * W) for si in np.atleast_1d(s)]
    return {"r": np.array(out), "R": np.array(frames)}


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
