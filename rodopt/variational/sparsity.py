"""CasADi sparse matrices of a problem as scipy triplets, their patterns cached on the problem
(the Hessian of the Lagrangian and the constraint Jacobian keep theirs for the problem's life):
what the KKT system and the second variation assemble from."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    import casadi as ca

    from .nlp import Problem


def triplet_pattern(M: ca.DM | ca.SX | ca.MX, cache: dict | None = None, key: object = None) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of a CasADi matrix's nonzeros; the patterns of a problem never change,
    so they are kept in ``cache`` under ``key``."""
    if cache is not None and key in cache:
        return cache[key]
    rows, cols = M.sparsity().get_triplet()
    out = (np.asarray(rows), np.asarray(cols))
    if cache is not None:
        cache[key] = out
    return out


def to_scipy(M: ca.DM | ca.SX | ca.MX, cache: dict | None = None, key: object = None) -> sp.csc_matrix:
    """A CasADi sparse matrix as a scipy one (its pattern cached as in triplet_pattern)."""
    rows, cols = triplet_pattern(M, cache, key)
    return sp.csc_matrix((np.asarray(M.nonzeros(), float), (rows, cols)), shape=M.shape)


def patterns(problem: Problem) -> dict:
    """The cache of sparsity patterns kept on a problem."""
    if getattr(problem, "_triplet_patterns", None) is None:
        problem._triplet_patterns = {}
    return problem._triplet_patterns
