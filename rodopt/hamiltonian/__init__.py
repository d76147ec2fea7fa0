"""The Hamiltonian formulation (7.154-7.162) as a solver in its own right: shooting on the
14 equations (7.159), started from an equilibrium and solved by Newton with exact
sensitivities."""

from .solve import GAUGE, HamiltonianResult, diagnose, solve_hamiltonian

__all__ = ["GAUGE", "HamiltonianResult", "diagnose", "solve_hamiltonian"]
