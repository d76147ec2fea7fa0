"""The tangent space of unit quaternions at the nodes: dq_k = 1/2 sum_i theta_ki B_i q_k is
the small body rotation theta_k of the frame at node k (q * exp(theta/2), 7.134)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .quaternion import B


def tangent_basis(q: np.ndarray) -> sp.csr_matrix:
    """Block diagonal (4 nf x 3 nf): column 3k+i is B_i q_k at free node k."""
    nf = len(q)
    blocks = np.einsum("ijl,kl->kji", B, q)  # (nf, 4, 3): [B1 q, B2 q, B3 q]
    rows = np.repeat(4 * np.arange(nf)[:, None] + np.arange(4)[None, :], 3, axis=1).reshape(nf, 4, 3)
    cols = np.broadcast_to(3 * np.arange(nf)[:, None, None] + np.arange(3)[None, None, :], (nf, 4, 3))
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(4 * nf, 3 * nf))
