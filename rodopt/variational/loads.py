"""Loads along the rod in the discrete energy: one weight w_j per element, positions eliminated.

The potential of the dead loads (the end forces F(0), F(L), a force per length f(s), point
forces P_p at nodes k_p) is
    V = -F(0).r_0 - F(L).r_N - sum_j int_{s_j}^{s_j+1} f.r ds - sum_p P_p.r_{k_p}.
With the positions of the discretisation (7.140) r_k = r_0 + sum_{i<k} T_i and, inside
element j, the same midpoint rule's r = r_j + t T_j (t = (s - s_j)/h_j, linear, as the
tangent T_j = h_j d3(q_j+1/2)/|q_j+1/2|^2 is constant on the element),
    int_elem f.r ds = F_j.r_j + G_j.T_j,   F_j = int_elem f ds,  G_j = int_elem f t ds
exactly for the piecewise-linear f (rodopt.scene.loads): the element's load acts on r_j,
and the share G_j of it that acts at the far node enters through its own tangent. The
interpolation error of r on the element is O(h^2), so V keeps the order of the energy. Then
    V = -(F(0) + R).r_0 - sum_j (B_j + G_j).T_j,
    B_j = F(L) + int_{s_j+1}^L f + sum_{s_p >= s_j+1} P_p   (the load carried beyond element j),
R = F(L) + int_0^L f + sum_p P_p. Where the start is held, r_0 is a constant and
w_j = -(B_j + G_j); where it is free (the end is held), r_0 = r(L) - sum_j T_j and
w_j = F(0) + R - B_j - G_j (the load carried before element j). Either way V = sum_j w_j.T_j
+ const: positions stay eliminated, each term involves one element's two nodes, and the
Hessian keeps its block-tridiagonal band. With no load along the rod w_j is the seed's one
dead-load vector (-F(L) or F(0), ``Supports.load_coefficients``).

The multiplier of r' = d3 on element j is then n_j = -w_j - lam (lam the chord multiplier of
the components held at both ends): n at the element, the force the discrete Legendre
transform of L_d = W - n_j.T_j reads (7.141 with n no longer constant).
"""

from __future__ import annotations

import numpy as np

from ..scene.loads import LoadModel
from ..scene.supports import Supports


def element_weights(sup: Supports, model: LoadModel, nodes: np.ndarray) -> np.ndarray:
    """w_j (N, 3) with the load potential sum_j w_j.T_j + const."""
    free_start = ~np.asarray(sup.held_start)
    if not model.pieces and not len(model.point_s):
        # no load along the rod: F = G = 0 and B_j = F(L), the general sums' numbers (adding their
        # zeros turns a -0.0 of F(L) into 0.0) without their (N, 3) arrays of zeros
        carried = sup.end_force + 0.0
        w = np.empty((len(nodes) - 1, 3))
        w[:] = -carried
        w[:, free_start] += (sup.start_force + carried)[free_start]
        return w
    F, G = model.element_integrals(nodes)
    beyond_f = model.cumulative(np.array([model.length])) - model.cumulative(nodes[1:])
    carried = sup.end_force + model.total()  # R: everything but F(0)
    B = sup.end_force + beyond_f + (model.point_forces.sum(0) - model.points_before(nodes[1:], inclusive=False))
    w = -(B + G)
    w[:, free_start] += (sup.start_force + carried)[free_start]
    return w


def element_forces(weights: np.ndarray, chord: tuple[int, ...], chord_multipliers: np.ndarray) -> np.ndarray:
    """n on each element (N, 3) from the weights and the chord multipliers (Ipopt's sign)."""
    n = -np.array(weights, float)
    if chord:
        n[:, list(chord)] -= np.asarray(chord_multipliers, float)[None, :]
    return n


def start_force(sup: Supports, model: LoadModel, chord_multipliers: np.ndarray) -> np.ndarray:
    """n(0): set by the loads where an end is free, the reaction where both ends are held."""
    from ..scene.loads import start_force as dead

    n0 = dead(sup, model)
    chord = list(sup.chord_components)
    if chord:
        # held at both ends: n(L) = -lam (the chord multiplier), plus all the loads along the rod
        n0[chord] = -np.asarray(chord_multipliers, float) + model.total()[chord]
    return n0


def potential(sup: Supports, model: LoadModel, nodes: np.ndarray, r: np.ndarray, T: np.ndarray) -> float:
    """The discrete load potential V at node positions r (N+1, 3) and tangents T (N, 3)."""
    F, G = model.element_integrals(nodes)
    V = -float(np.dot(sup.end_force, r[-1]) + np.dot(sup.start_force, r[0]))
    V -= float(np.sum(F * r[:-1]) + np.sum(G * T))
    if len(model.point_s):
        at = np.stack([np.interp(model.point_s, nodes, r[:, i]) for i in range(3)], -1)
        V -= float(np.sum(model.point_forces * at))
    return V
