"""The directors' formulas of ``quaternion`` in CasADi symbols (SX or MX), for the graphs of
the variational elements (7.137) and of the Hamiltonian vector field (7.159).

Same conventions, same formulas: ``quaternion.d3`` and ``quaternion.d3_jacobian`` are their
numpy twins (tests/test_hamiltonian_identities.py holds the two to each other).
"""

from __future__ import annotations

import casadi as ca


def d3_sx(q: ca.SX) -> ca.SX:
    """d3(q) in CasADi symbols (7.133); quadratic, so it scales with |q|^2."""
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    return ca.vertcat(2 * (q1 * q3 + q2 * q4), 2 * (q2 * q3 - q1 * q4), -(q1**2) - q2**2 + q3**2 + q4**2)


def d3_jacobian_sx(q: ca.SX) -> ca.SX:
    """dd3/dq, (3, 4), in CasADi symbols (the term (dd3/dq)^T n of nu' in 7.159)."""
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    return 2 * ca.vertcat(
        ca.horzcat(q3, q4, q1, q2),
        ca.horzcat(-q4, q3, q2, -q1),
        ca.horzcat(-q1, -q2, q3, q4),
    )
