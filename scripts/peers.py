"""What a user would otherwise write: the same rod problems for scipy's solve_bvp (3-D
Kirchhoff and planar elastica) and for PyElastica (damped Cosserat dynamics run to rest).

Used by bench_peers.py and bench_sweep.py. Every function returns (value, info) where value
is the measured quantity (tip deflection along the load for the cantilever, compressive
force for the clamped-clamped rod) and info holds the solver's own verdict.
"""

from __future__ import annotations


import numpy as np
from scipy.integrate import solve_bvp

# -- the 3-D Kirchhoff rod, y = (r, q, m, n): r' = d3, q' = 1/2 sum u_i B_i q, body moment
#    balance (7.145-7.147), n' = 0; u = m / K (straight unstressed rod) -------------------

B = np.array([
    [[0, 0, 0, 1], [0, 0, 1, 0], [0, -1, 0, 0], [-1, 0, 0, 0]],
    [[0, 0, -1, 0], [0, 0, 0, 1], [1, 0, 0, 0], [0, -1, 0, 0]],
    [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0]],
], float)


def _directors(q):
    q1, q2, q3, q4 = q
    d1 = np.stack([q1**2 - q2**2 - q3**2 + q4**2, 2 * (q1 * q2 + q3 * q4), 2 * (q1 * q3 - q2 * q4)])
    d2 = np.stack([2 * (q1 * q2 - q3 * q4), -q1**2 + q2**2 - q3**2 + q4**2, 2 * (q2 * q3 + q1 * q4)])
    d3 = np.stack([2 * (q1 * q3 + q2 * q4), 2 * (q2 * q3 - q1 * q4), -q1**2 - q2**2 + q3**2 + q4**2])
    return d1, d2, d3


def kirchhoff_rhs(K):
    K = np.asarray(K, float)[:, None]

    def f(s, y):
        q, m, n = y[3:7], y[7:10], y[10:13]
        d1, d2, d3 = _directors(q)
        u = m / K
        dq = 0.5 * np.einsum("is,ijk,ks->js", u, B, q)
        dm = np.stack([
            -u[1] * m[2] + u[2] * m[1] + np.sum(d2 * n, 0),
            u[0] * m[2] - u[2] * m[0] - np.sum(d1 * n, 0),
            -u[0] * m[1] + u[1] * m[0],
        ])
        return np.vstack([d3, dq, dm, np.zeros_like(n)])

    return f


def _planar_guess_3d(s, theta, dtheta, n, K):
    """y on the nodes s for a planar shape with tangent angle theta(s) about +y."""
    q = np.stack([np.zeros_like(s), np.sin(theta / 2), np.zeros_like(s), np.cos(theta / 2)])
    x = np.concatenate([[0], np.cumsum(0.5 * (np.sin(theta[1:]) + np.sin(theta[:-1])) * np.diff(s))])
    z = np.concatenate([[0], np.cumsum(0.5 * (np.cos(theta[1:]) + np.cos(theta[:-1])) * np.diff(s))])
    m = np.stack([np.zeros_like(s), K[1] * dtheta, np.zeros_like(s)])
    return np.vstack([x, np.zeros_like(s), z, q, m, np.tile(np.asarray(n, float)[:, None], (1, len(s)))])


def bvp3d_cantilever(alpha, tol, *, nodes=11, guess=None, K=(1.0, 1.0, 1.0), L=1.0):
    """Clamped at s = 0 along +z, dead tip force alpha K/L^2 along +x; straight-rod guess."""
    P = alpha * K[0] / L**2

    def bc(ya, yb):
        return np.concatenate([ya[0:3], ya[3:7] - [0, 0, 0, 1], yb[7:10], yb[10:13] - [P, 0, 0]])

    if guess is None:
        s = np.linspace(0, L, nodes)
        y = _planar_guess_3d(s, np.zeros_like(s), np.zeros_like(s), [P, 0, 0], K)
    else:
        s, y = guess
    sol = solve_bvp(kirchhoff_rhs(K), bc, s, y, tol=tol, max_nodes=100000)
    return sol.sol(L)[0], sol


def bvp3d_clamped(D, tol, *, nodes=21, guess=None, K=(1.0, 1.0, 1.0), L=1.0):
    """Both ends clamped along +z at distance D: the first buckled mode from its linear shape.
    q(L) = identity is posed on q1, q2, q3 only (|q| = 1 is an integral of the flow)."""

    def bc(ya, yb):
        return np.concatenate([ya[0:3], ya[3:7] - [0, 0, 0, 1], yb[0:3] - [0, 0, D], yb[3:6]])

    if guess is None:
        from scipy.optimize import brentq
        from scipy.special import j0

        s = np.linspace(0, L, nodes)
        A = brentq(lambda a: j0(a) - D / L, 0.0, 2.4)  # int cos(A sin(2 pi s/L)) = J0(A) L
        w = 2 * np.pi / L
        theta = A * np.sin(w * s)
        y = _planar_guess_3d(s, theta, A * w * np.cos(w * s), [0, 0, -4 * np.pi**2 * K[0] / L**2], K)
    else:
        s, y = guess
    sol = solve_bvp(kirchhoff_rhs(K), bc, s, y, tol=tol, max_nodes=100000)
    return -sol.sol(0)[12], sol


# -- the planar elastica, y = (x, z, theta, kappa), n = (n_x, n_z) ----------------------------


def _planar_rhs(K):
    def f(s, y, p=None):
        nx, nz = (p if p is not None else (0.0, 0.0))
        th, ka = y[2], y[3]
        return np.vstack([np.sin(th), np.cos(th), ka, -(nx * np.cos(th) - nz * np.sin(th)) / K])

    return f


def planar_cantilever(alpha, tol, *, nodes=11, guess=None, K=1.0, L=1.0):
    P = alpha * K / L**2

    def f(s, y):
        th, ka = y[2], y[3]
        return np.vstack([np.sin(th), np.cos(th), ka, -P * np.cos(th) / K])

    def bc(ya, yb):
        return np.array([ya[0], ya[1], ya[2], yb[3]])

    if guess is None:
        s = np.linspace(0, L, nodes)
        y = np.vstack([np.zeros_like(s), s, np.zeros_like(s), np.zeros_like(s)])
    else:
        s, y = guess
    sol = solve_bvp(f, bc, s, y, tol=tol, max_nodes=100000)
    return sol.sol(L)[0], sol


def planar_clamped(D, tol, *, nodes=21, K=1.0, L=1.0):
    from scipy.optimize import brentq
    from scipy.special import j0

    def f(s, y, p):
        th, ka = y[2], y[3]
        return np.vstack([np.sin(th), np.cos(th), ka, -(p[0] * np.cos(th) - p[1] * np.sin(th)) / K])

    def bc(ya, yb, p):
        return np.array([ya[0], ya[1], ya[2], yb[0], yb[1] - D, yb[2]])

    s = np.linspace(0, L, nodes)
    A = brentq(lambda a: j0(a) - D / L, 0.0, 2.4)
    w = 2 * np.pi / L
    th = A * np.sin(w * s)
    x = np.concatenate([[0], np.cumsum(0.5 * (np.sin(th[1:]) + np.sin(th[:-1])) * np.diff(s))])
    z = np.concatenate([[0], np.cumsum(0.5 * (np.cos(th[1:]) + np.cos(th[:-1])) * np.diff(s))])
    y = np.vstack([x, z, th, A * w * np.cos(w * s)])
    sol = solve_bvp(f, bc, s, y, p=[0.0, -4 * np.pi**2 * K / L**2], tol=tol, max_nodes=100000)
    return -sol.p[1], sol


# -- PyElastica: damped Cosserat dynamics to rest ----------------------------------------------


def elastica_cantilever(alpha, n_elem, *, radius=0.005, L=1.0, K=1.0, rest_tol=1e-10, max_time=None):
    """A Cosserat rod with bending stiffness E I = K (stiff in shear and stretch: E A / K =
    4 / radius^2), clamped at s = 0 along +z, tip force ramped up then held, with linear
    damping, integrated with PositionVerlet at its stable time step until the tip moves less
    than rest_tol per unit time. Returns (tip deflection along the load, info)."""
    import elastica as ea

    class Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
        pass

    I = np.pi * radius**4 / 4
    E = K / I
    density = 1.0
    dx = L / n_elem
    c = np.sqrt(E / density)  # axial wave speed: the stability limit of the explicit stepper
    # explicit stability: axial waves across an element (dx / c) and the shear-rotation
    # coupling of a section (omega ~ 2 c / radius)
    dt = 0.2 * min(dx, 2 * radius) / c
    T_bend = L**2 * np.sqrt(density * np.pi * radius**2 / K)  # the slowest (bending) time scale
    nu = 2.0 / T_bend  # damping near critical for the first bending mode
    sim = Sim()
    rod = ea.CosseratRod.straight_rod(n_elem, np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]),
                                      L, radius, density, youngs_modulus=E, shear_modulus=E / 1.0)
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    ramp = T_bend
    sim.add_forcing_to(rod).using(ea.EndpointForces, np.zeros(3), np.array([alpha * K / L**2, 0.0, 0.0]), ramp_up_time=ramp)
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=nu, time_step=dt)
    sim.finalize()
    stepper = ea.PositionVerlet()
    t, steps = 0.0, 0
    chunk = max(1, int(0.05 * T_bend / dt))
    last = rod.position_collection[0, -1]
    max_time = max_time or 60 * T_bend
    while t < max_time:
        for _ in range(chunk):
            t = stepper.step(sim, t, dt)
        steps += chunk
        tip = rod.position_collection[0, -1]
        if t > 2 * ramp and abs(tip - last) < rest_tol * chunk * dt:
            break
        last = tip
    return float(rod.position_collection[0, -1]), {"steps": steps, "dt": dt, "time": t, "at_rest": t < max_time}
