"""The second variation of the discrete energy on the tangent space of its constraints.

At a constrained critical point (x, lam) the second variation is the Hessian of the
Lagrangian L = f + lam.g restricted to {dx : J dx = 0}; it includes the 2 mu_k I blocks of the
unit-norm constraints, which the energy Hessian alone would miss. The norm rows are
eliminated node by node: {B1 q_k, B2 q_k, B3 q_k} is an orthonormal basis of the tangent
space of |q_k| = 1 (THEORY.md, 7.134), and dq_k = 1/2 sum_i theta_ki B_i q_k is the small
body rotation theta_k of the frame at node k (q * exp(theta/2)). In the lumped metric
sum_k w_k |theta_k|^2 ~ int |theta|^2 ds (w_k the trapezoid weights), the eigenvalues are
those of the Jacobi operator of the continuous second variation, in units of K/L^2, and do
not depend on the mesh but for O(h^2). What remains are a few dense rows (the chord
components held at both ends) and the symmetry directions, handled by bordering.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..geometry import quaternion as quat
from ..geometry.tangent import tangent_basis
from ..variational.nlp import Layout, Problem
from ..variational.sparsity import patterns, to_scipy


@dataclass(frozen=True)
class ReducedHessian:
    """A (n x n, n = 3 free nodes) and the physical constraint rows C (m x n), in the
    coordinates theta~ = W^1/2 theta; ``basis`` maps theta~ to dx (the NLP variables)."""

    A: sp.csc_matrix
    C: np.ndarray
    basis: sp.csr_matrix
    weights: np.ndarray  # lumped metric weight w_k of each free node
    q: np.ndarray  # (free nodes, 4), normalised

    @property
    def size(self) -> int:
        return self.A.shape[0]

    def scale(self) -> float:
        """max |A_ij| row sum: bounds the spectrum, sets the roundoff level of eigenvalues."""
        return float(abs(self.A).sum(axis=1).max()) if self.size else 0.0


def node_weights(h: np.ndarray) -> np.ndarray:
    """Trapezoid weights of the mesh nodes: int f ds ~ sum_k w_k f_k."""
    w = np.zeros(len(h) + 1)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def reduced_hessian(problem: Problem, x: np.ndarray, p: np.ndarray, lam_g: np.ndarray) -> ReducedHessian:
    """The second variation at a converged point (x, lam_g) of ``problem`` with parameters p."""
    lay: Layout = problem.layout
    cache = patterns(problem)
    H_upper = to_scipy(problem.derivatives["hess_lag"](x, p, 1.0, lam_g), cache, "hess")
    H = (H_upper + H_upper.T - sp.diags(H_upper.diagonal())).tocsc()
    _, J = problem.derivatives["jac_g"](x, p)
    J = to_scipy(J, cache, "jac").tocsr()

    q = x.reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    h = np.asarray(p[problem.params.offsets["h"]])
    w = node_weights(h)[lay.free_nodes]
    # dx = 1/2 Z theta = 1/2 Z W^-1/2 theta~
    S = (tangent_basis(q) @ sp.diags(np.repeat(0.5 / np.sqrt(w), 3))).tocsr()
    A = (S.T @ H @ S).tocsc()
    A = 0.5 * (A + A.T)
    chord = J[lay.row_slices()["chord"]]
    C = np.asarray((chord @ S).todense()) if chord.shape[0] else np.zeros((0, A.shape[0]))
    return ReducedHessian(A=A.tocsc(), C=C, basis=S, weights=w, q=q)


def reduced_from_blocks(D: np.ndarray, U: np.ndarray, Jc: np.ndarray, q: np.ndarray, w: np.ndarray) -> ReducedHessian:
    """The second variation from the Hessian's node blocks (free nodes: D diagonal (nf, 4, 4),
    U coupling node k to k+1 (nf-1, 4, 4)) and the chord rows' node gradients Jc (r, nf, 4):
    A = S^T H S block by block, 3 x 3 per node pair, S_k = [B_i q_k] / (2 sqrt(w_k))."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    nf = len(q)
    Sb = np.einsum("ijl,kl->kji", quat.B, q) * (0.5 / np.sqrt(w))[:, None, None]  # (nf, 4, 3)
    St = Sb.transpose(0, 2, 1)
    Ad = St @ D @ Sb
    Au = St[:-1] @ U @ Sb[1:]
    k = np.arange(nf)
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    rows = np.concatenate([(3 * k[:, None, None] + i).ravel(), (3 * k[:-1, None, None] + i).ravel(),
                           (3 * k[1:, None, None] + i).ravel()])
    cols = np.concatenate([(3 * k[:, None, None] + j).ravel(), (3 * k[1:, None, None] + j).ravel(),
                           (3 * k[:-1, None, None] + j).ravel()])
    data = np.concatenate([Ad.ravel(), Au.ravel(), Au.transpose(0, 2, 1).ravel()])
    A = sp.csc_matrix((data, (rows, cols)), shape=(3 * nf, 3 * nf))
    A = (0.5 * (A + A.T)).tocsc()
    basis = sp.csr_matrix((Sb.ravel(), ((4 * k[:, None, None] + np.arange(4)[None, :, None]).repeat(3, 2).ravel(),
                                        (3 * k[:, None, None] + np.arange(3)[None, None, :]).repeat(4, 1).ravel())),
                          shape=(4 * nf, 3 * nf))
    C = np.einsum("rka,kai->rki", Jc, Sb).reshape(len(Jc), 3 * nf) if len(Jc) else np.zeros((0, 3 * nf))
    return ReducedHessian(A=A, C=C, basis=basis, weights=w, q=q)
