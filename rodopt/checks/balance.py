"""Moment balance residuals: body form (7.145-7.147) and fixed-frame form (7.127-7.128).

    m' = m x u + (d2.n, -d1.n, 0)        (7.145-7.147, body components)
    n' = 0,  mbar' + d3 x n = 0          (7.127-7.128, fixed components)
With loads along the rod n' + f = 0 and n jumps by -P at a point load; both moment forms keep
their shape with n = n(s) (rodopt.hamiltonian.loads).

Both are measured on the samples a solution carries, never on the equations that produced
it. Along a Hamiltonian trajectory (its samples at s_k, as integrated):
  - fixed frame, integrated between neighbouring samples: since r' = d3 and n' = 0,
    mbar(s_k+1) - mbar(s_k) + (r(s_k+1) - r(s_k)) x n = 0 exactly for any spacing, so the
    residual (per unit length) is the integrator's error and nothing else;
  - body frame, by second-order centred differences of the sampled m (non-uniform spacing):
    the residual carries the difference formula's O(h^2) error besides (stencils across a
    breakpoint of the material tables, where u jumps, are left out).
On a discrete variational solution the element moments sit at the midpoints; the centred
difference across node k with node values averaged from its two elements is a consistent
second-order form, so its residual falls like h^2 (a test fits it). With loads along the
rod m' has a kink where f jumps and a jump at a point load, where that centred form is only
O(h): there the balance is checked in integrated form (``loaded_balance``), the change of the
element moments across node k against the trapezoid rule of m' on each half element, with
the node's own moments and n from either side, second order on each smooth piece. Where the
load is singular, at a point load or where f jumps (the ends of a load range), the element
moments carry a local O(h^2) defect (the discretisation integrates n between element midpoints
as if it were smooth there) that is consistent, positions and moments still converge like h^2,
but makes any pointwise residual O(h) at that node: those nodes are left out of the residual
(their s is not listed), and the check covers every other node.
"""

from __future__ import annotations

import numpy as np

from ..constitutive import constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.loads import LoadModel
from ..scene.schema import Rod
from . import material


def _rhs(m: np.ndarray, u: np.ndarray, D: np.ndarray, n: np.ndarray) -> np.ndarray:
    """m x u + (d2.n, -d1.n, 0) for body moments m, strains u, directors D (columns d_i)."""
    d1n = np.sum(D[..., :, 0] * n, -1)
    d2n = np.sum(D[..., :, 1] * n, -1)
    return quat.cross(m, u) + np.stack([d2n, -d1n, np.zeros_like(d1n)], -1)


def _centred_derivative(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dv/ds at the interior samples, second order on a non-uniform grid."""
    a, b = np.diff(s)[:-1, None], np.diff(s)[1:, None]  # h-, h+
    return (a**2 * v[2:] - b**2 * v[:-2] + (b**2 - a**2) * v[1:-1]) / (a * b * (a + b))


def _kinks(rod: Rod, loads: LoadModel | None) -> np.ndarray:
    """Where u or n' jump: the breakpoints of the material tables and of the loads, the point loads."""
    from ..hamiltonian.material import breakpoints

    pts = [breakpoints(rod)]
    if loads is not None and loads.active:
        pts += [np.asarray(loads.breakpoints(), float), np.asarray(loads.point_s, float)]
    pts = np.unique(np.concatenate(pts))
    return pts[(pts > 1e-12 * rod.length) & (pts < rod.length * (1 - 1e-12))]


def hamiltonian_balance(eq: Equilibrium, rod: Rod, loads: LoadModel | None = None, *, kept: dict | None = None
                        ) -> dict[str, np.ndarray]:
    """Residuals along a sampled trajectory, from its samples: body form at the interior
    samples (centred differences; stencils across a kink left out), fixed form per interval
    between neighbouring samples (the change of the moment balance of ``integrals.along``:
    exact without loads along the rod, O(h^4) with them); ``kept``: ``integrals.along(eq, rod, loads)``
    where the caller has it already."""
    from . import integrals

    s = np.asarray(eq.s, float)
    q = eq.q / quat.norms(eq.q, keepdims=True)
    n = eq.n_along
    law = constitutive_of(rod)
    rows, uhat = law.at(s)
    u = uhat + law.law.strain(eq.m, rows)
    D = quat.directors(q[1:-1])
    body = _centred_derivative(s, eq.m) - _rhs(eq.m[1:-1], u[1:-1], D, n[1:-1])
    kinks = _kinks(rod, loads)
    across = np.any((kinks[None, :] > s[:-2, None] - 1e-14) & (kinks[None, :] < s[2:, None] + 1e-14), axis=1) \
        if len(kinks) else np.zeros(len(body), bool)
    h = np.diff(s)[:, None]
    kept = integrals.along(eq, rod, loads) if kept is None else kept
    fixed = np.diff(kept["moment"], axis=0) / h
    force = np.diff(kept["n"], axis=0) / h
    return {"s": s[1:-1][~across], "body": body[~across], "fixed": fixed, "force": force,
            "s_fixed": 0.5 * (s[1:] + s[:-1])}


def discrete_balance(eq: Equilibrium) -> dict[str, np.ndarray]:
    """Centred finite-difference residuals at the interior nodes of a discrete solution."""
    ex = eq.extras
    s_mid, m_mid, u_mid = ex["s_mid"], ex["m_mid"], ex["u_mid"]
    h = np.diff(s_mid)
    qn = eq.q / quat.norms(eq.q, keepdims=True)
    inner = qn[1:-1]
    D = quat.directors(inner)
    dm = (m_mid[1:] - m_mid[:-1]) / h[:, None]
    m_node = 0.5 * (m_mid[1:] + m_mid[:-1])
    u_node = 0.5 * (u_mid[1:] + u_mid[:-1])
    body = dm - _rhs(m_node, u_node, D, eq.force)
    qm = quat.make_continuous(eq.q)
    q_mid = 0.5 * (qm[1:] + qm[:-1])
    mbar_mid = quat.body_to_fixed(q_mid / quat.norms(q_mid, keepdims=True), m_mid)
    fixed = (mbar_mid[1:] - mbar_mid[:-1]) / h[:, None] + quat.cross(quat.d3(inner), eq.force)
    return {"s": eq.s[1:-1], "body": body, "fixed": fixed, "force": np.zeros((len(inner), 3))}


def loaded_balance(eq: Equilibrium, loads: LoadModel) -> dict[str, np.ndarray]:
    """Integrated residuals at the interior nodes of a discrete solution under loads along the rod:
        [m(mid_k) - m(mid_k-1) - (h_k-1/4)(m'(mid_k-1) + m'(s_k-)) - (h_k/4)(m'(s_k+) + m'(mid_k))] / D_k
    with m' the right-hand side of (7.145-7.147) (body) or -d3 x n (7.128, fixed), the element
    values at the midpoints (n on the element, ``n_mid``), the node's moments and n(s_k-+) at the
    node, D_k = (h_k-1 + h_k)/2. n' = -f holds by construction of the discrete n: not checked."""
    ex = eq.extras
    m_mid, u_mid, n_mid = ex["m_mid"], ex["u_mid"], ex["n_mid"]
    h = np.diff(eq.s)
    a, b, span = h[:-1, None] / 4, h[1:, None] / 4, 0.5 * (h[:-1] + h[1:])[:, None]
    qm = quat.make_continuous(eq.q)
    q_mid = 0.5 * (qm[1:] + qm[:-1])
    D_mid = quat.directors(q_mid / quat.norms(q_mid, keepdims=True))
    D = quat.directors((eq.q / quat.norms(eq.q, keepdims=True))[1:-1])
    inner = eq.s[1:-1]
    n_left, n_right = (loads.force_along(eq.force, inner, side=side) for side in ("left", "right"))
    m, u = eq.m[1:-1], eq.u[1:-1]
    rate_mid = _rhs(m_mid, u_mid, D_mid, n_mid)
    body = (m_mid[1:] - m_mid[:-1] - a * (rate_mid[:-1] + _rhs(m, u, D, n_left))
            - b * (_rhs(m, u, D, n_right) + rate_mid[1:])) / span
    mbar_mid = quat.body_to_fixed(q_mid / quat.norms(q_mid, keepdims=True), m_mid)
    torque_mid = quat.cross(D_mid[:, :, 2], n_mid)
    d3 = D[:, :, 2]
    fixed = (mbar_mid[1:] - mbar_mid[:-1] + a * (torque_mid[:-1] + quat.cross(d3, n_left))
             + b * (quat.cross(d3, n_right) + torque_mid[1:])) / span
    smooth = np.all(loads.density(inner, side="left") == loads.density(inner, side="right"), axis=1)
    smooth &= ~np.isin(inner, loads.point_s)
    return {"s": inner[smooth], "body": body[smooth], "fixed": fixed[smooth], "force": np.zeros((int(smooth.sum()), 3))}


def balance(eq: Equilibrium, rod: Rod, loads: LoadModel | None = None, *, kept: dict | None = None
            ) -> dict[str, np.ndarray]:
    """The residuals appropriate to how the equilibrium was computed (``loads`` along the rod, if
    any; ``kept``: the integrals along a sampled trajectory, where the caller has them)."""
    if eq.method == "hamiltonian" or "m_mid" not in eq.extras:
        return hamiltonian_balance(eq, rod, loads, kept=kept)
    if loads is not None and loads.active and "n_mid" in eq.extras:
        return loaded_balance(eq, loads)
    return discrete_balance(eq)


def largest(residuals: dict[str, np.ndarray]) -> dict[str, float]:
    """Max over s of the Euclidean norm of each form."""
    return {k: float(quat.norms(v).max()) if len(v) else 0.0
            for k, v in residuals.items() if not k.startswith("s")}
