"""The integrals (7.160-7.162) along a sampled solution, and their largest drifts.

    n,  mbar + r x n (mbar from the F_i, 7.160),  |q|^2,  nu.q + 2 r.n (7.162),
    m3 where the rod is isotropic,  H = W*(m) + u^.m + n.d3 (7.154) where it is uniform.
Along a Hamiltonian trajectory these are exact integrals of the flow, so their drift is the
integrator's error. Along a discrete variational solution they are evaluated from its node
values (moments from the discrete Legendre transform) and drift like h^2; n is one
multiplier and nu is formed in the gauge nu.q + 2 r.n = 0, so those two hold by construction.
A drift is None where the integral does not apply.
"""

from __future__ import annotations

import numpy as np

from ..constitutive import constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Rod

NAMES = ("n", "moment", "q_norm", "gauge", "m3", "H")


def along(eq: Equilibrium, rod: Rod) -> dict[str, np.ndarray | None]:
    """Each integral at each sample, (len(s), k), or None where it does not apply."""
    n = np.asarray(eq.force, float)
    q = eq.q
    qq = np.sum(q * q, -1)
    mbar = quat.body_to_fixed(q / np.sqrt(qq)[:, None], eq.m)
    out: dict[str, np.ndarray | None] = {
        "n": eq.extras.get("n_along", np.tile(n, (len(eq.s), 1))),
        "moment": mbar + np.cross(eq.r, n),
        "q_norm": qq[:, None],
        "gauge": (np.sum(eq.nu * q, -1) + 2 * eq.r @ n)[:, None] if eq.nu is not None else None,
        "m3": eq.m[:, 2:3] if rod.isotropic else None,
        "H": None,
    }
    if rod.uniform:
        law = constitutive_of(rod)
        rows, uhat = law.at(eq.s)
        out["H"] = (law.law.conjugate(eq.m, rows) + np.sum(uhat * eq.m, -1) + quat.d3(q) @ n)[:, None]
    return out


def drift_along(values: np.ndarray | None) -> np.ndarray | None:
    """|I(s) - I(0)| at each sample."""
    if values is None:
        return None
    return np.linalg.norm(values - values[0], axis=-1)


def drifts(eq: Equilibrium, rod: Rod) -> dict[str, float | None]:
    """max over s of |I(s) - I(0)| for each integral (None where it does not apply)."""
    out = {}
    for name, values in along(eq, rod).items():
        d = drift_along(values)
        out[name] = None if d is None else float(np.max(d))
    return out
