"""Checks on an equilibrium, whichever formulation produced it: the balance laws
(7.127-7.128, 7.145-7.147), the integrals (7.160-7.162), the constraints, and the comparison
of two solutions of one scene."""
