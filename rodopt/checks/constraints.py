"""The constraints |q| = 1, r' = d3 (a unit tangent: inextensibility), q.q' = 0.

Along a Hamiltonian trajectory r' = d3(q) and q' are the flow (7.159): |d3(q)| = |q|^2, and
q.q' = sum u_i q.B_i q / 2 vanishes by skew-symmetry, so both reduce to the drift of |q|.
On a discrete solution they are its own discrete forms: |r_k+1 - r_k|/h = 1 and
(|q_k+1|^2 - |q_k|^2)/(2h) = 0.
"""

from __future__ import annotations

import numpy as np

from ..constitutive import constitutive_of
from ..equilibrium import Equilibrium
from ..geometry import quaternion as quat
from ..scene.schema import Rod


def residuals(eq: Equilibrium, rod: Rod) -> dict[str, float]:
    """The largest residuals of the constraints along an equilibrium: |q| - 1 (unit norm),
    |r'| - 1 (r' = d3) and q.q' = 0, the last two from the flow (7.159) for a
    Hamiltonian solution and from the element chords for a discrete one."""
    q = eq.q
    out = {"unit_norm": float(np.abs(quat.norms(q) - 1).max())}
    if eq.method == "hamiltonian":
        from ..hamiltonian.system import body_moments

        # the flow's r' = d3(q) and q' = 1/2 sum u_i B_i q (7.159) at the samples, in numpy (the
        # CasADi vector field gives the same numbers; building it costs a first solve 9 ms)
        law = constitutive_of(rod)
        rows, uhat = law.at(eq.s)
        u = uhat + law.law.strain(body_moments(q, eq.nu), rows)
        dq = 0.5 * np.einsum("ki,ijl,kl->kj", u, quat.B, q)
        out["tangent"] = float(np.abs(quat.norms(quat.d3(q)) - 1).max())
        out["q_dot_q_prime"] = float(np.abs(np.sum(q * dq, -1)).max())
    else:
        h = np.diff(eq.s)
        out["tangent"] = float(np.abs(quat.norms(np.diff(eq.r, axis=0)) / h - 1).max())
        qq = np.sum(quat.make_continuous(q) ** 2, -1)
        out["q_dot_q_prime"] = float(np.abs(np.diff(qq) / (2 * h)).max())
    return out
