"""The integrals (7.160-7.162) along a sampled solution, and their largest drifts.

    n,  mbar + r x n (mbar from the F_i, 7.160),  |q|^2,  nu.q + 2 r.n (7.162),
    m3 where the rod is isotropic,  H = W*(m) + u^.m + n.d3 (7.154) where it is uniform.
Along a Hamiltonian trajectory these are exact integrals of the flow, so their drift is the
integrator's error. Along a discrete variational solution they are evaluated from its node
values (moments from the discrete Legendre transform) and drift like h^2; n is one
multiplier and nu is formed in the gauge nu.q + 2 r.n = 0, so those two hold by construction.
A drift is None where the integral does not apply.

With loads along the rod (rodopt.hamiltonian.loads derives these) n, mbar + r x n and the
gauge are no longer integrals; their balances are reported under the same names:
    n + int_0^s f + sum_{s_p < s} P,
    mbar + r x n + int_0^s r x f + sum_{s_p < s} r(s_p) x P,
    nu.q + 2 r.n + 2 (int_0^s r.f + sum_{s_p < s} r(s_p).P),
constant along an exact solution; the integrals of r are Simpson with Hermite midpoints
(LoadModel.torque_along, O(h^4) in the sample spacing), so along a Hamiltonian trajectory
sampled at N points the last two drift like N^-4 rather than to rounding. H applies when the
rod is uniform and the load is one constant f with no point loads (H + f.r).
"""

from __future__ import annotations

import numpy as np

from ..constitutive import constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.loads import LoadModel
from ..scene.schema import Rod
from . import material

NAMES = ("n", "moment", "q_norm", "gauge", "m3", "H")
UNDER_LOADS = ("loads along the rod: n, moment and gauge are their balances n + int f + sum P, "
               "mbar + r x n + int r x f + sum r x P, nu.q + 2 r.n + 2 (int r.f + sum r.P) (the sums over "
               "the point loads before s); H applies to a uniform rod under one constant f")


def along(eq: Equilibrium, rod: Rod, loads: LoadModel | None = None) -> dict[str, np.ndarray | None]:
    """Each integral at each sample, (len(s), k), or None where it does not apply; with
    ``loads`` along the rod, the balances that replace n, mbar + r x n and the gauge."""
    n = eq.n_along
    q = eq.q
    qq = np.sum(q * q, -1)
    mbar = quat.body_to_fixed(q / np.sqrt(qq)[:, None], eq.m)
    loaded = loads is not None and loads.active
    if loaded:
        d3 = quat.d3(q)
        carried = loads.cumulative(eq.s) + loads.points_before(eq.s, inclusive=False)
        torque = loads.torque_along(eq.s, eq.r, d3)
        work = loads.work_along(eq.s, eq.r, d3)
    else:
        carried, torque, work = 0.0, 0.0, 0.0
    out: dict[str, np.ndarray | None] = {
        "n": n + carried,
        "moment": mbar + quat.cross(eq.r, n) + torque,
        "q_norm": qq[:, None],
        "gauge": (np.sum(eq.nu * q, -1) + 2 * np.sum(eq.r * n, -1) + 2 * work)[:, None] if eq.nu is not None else None,
        "m3": eq.m[:, 2:3] if rod.isotropic else None,
        "H": None,
    }
    if rod.uniform and (not loaded or loads.uniform):
        law = constitutive_of(rod)
        rows, uhat = law.at(eq.s)
        f = material.load_at(loads, eq.s)
        out["H"] = (law.law.conjugate(eq.m, rows) + np.sum(uhat * eq.m, -1) + np.sum(quat.d3(q) * n, -1)
                    + np.sum(f * eq.r, -1))[:, None]
    return out


def drift_along(values: np.ndarray | None) -> np.ndarray | None:
    """|I(s) - I(0)| at each sample."""
    if values is None:
        return None
    return quat.norms(values - values[0])


def drifts(eq: Equilibrium, rod: Rod, loads: LoadModel | None = None, *, values: dict | None = None
           ) -> dict[str, float | None]:
    """max over s of |I(s) - I(0)| for each integral (None where it does not apply); ``values``:
    ``along(eq, rod, loads)`` where the caller has it already."""
    out = {}
    for name, values in (along(eq, rod, loads) if values is None else values).items():
        d = drift_along(values)
        out[name] = None if d is None else float(d.max())
    return out
