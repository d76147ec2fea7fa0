"""The discretised energy (7.137) and its solution by Ipopt: ``solve_variational(scene)``
gives a :class:`rodopt.variational.VariationalResult` (no cross-check, no stability: the
fast path of a loop over scenes, warm-started with ``guess=`` and ``lam_g=``)."""

from .solve import VariationalResult, solve_variational

__all__ = ["VariationalResult", "solve_variational"]
