"""Zero modes that come from continuous symmetries of the scene, by their generators.

An exact symmetry G_t of the discrete energy and constraints gives, at every constrained
critical point, a tangent direction xi = dG_t/dt with Hess(L) xi in the range of J^T: an
exact zero eigenvalue of the second variation, which is not instability (THEORY.md,
pitfalls). The generators are known in closed form:
  - spin of an isotropic rod (W unchanged by turning (w1, w2), u^1 = u^2 = 0) between moment-free ends,
    q_k -> q_k * exp(t e3/2): B3 q_k at every node, theta_k = e3;
  - rigid rotation about a fixed axis a, q_k -> exp(t a/2) * q_k: F_a q_k = q_k * (R_k^T a, 0),
    theta_k = R_k^T a, the body components of a (THEORY.md, 7.160);
  - an isotropic rod whose clamps both have their tangent d3 along one axis a (and whose
    loads, at the ends and along the rod, and held chord are along a): the rigid rotation about a composed with the opposite
    spin, exp(t a/2) * q_k * exp(-t e3/2), maps each clamp frame to itself; theta_k = R_k^T a - e3.
    It leaves a straight rod on the axis fixed, and turns any bent one.
The solve removes them with gauges (``VariationalResult.gauges``; the third only where the
guess leaves the axis, so a branch that bends later carries it ungauged). Here the stability is computed on the orthogonal complement of the
generators, which does not depend on how a gauge was chosen.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat
from ..variational.symmetry import clamp_axis, counter_spin_theta
from .reduced import ReducedHessian

if TYPE_CHECKING:
    from ..variational.nlp import Problem

def clamp_axis_generator(problem: Problem, p: np.ndarray, reduced: ReducedHessian) -> tuple[dict, np.ndarray] | None:
    """The rotation-with-counter-spin about a common clamp axis, where the scene has it."""
    a = clamp_axis(problem, p)
    if a is None:
        return None
    theta = counter_spin_theta(reduced.q, a)
    v = (np.sqrt(reduced.weights)[:, None] * theta).ravel()
    if np.linalg.norm(v) < 1e-6 * np.sqrt(np.sum(reduced.weights)):
        return None  # a straight rod on the axis is a fixed point: no orbit, no zero mode
    return {"symmetry": "counter-spin", "about": COUNTER_SPIN, "axis": a.tolist()}, v


def generators(gauges: list[dict], reduced: ReducedHessian, extra: list[tuple[dict, np.ndarray]] | None = None) -> list[tuple[dict, np.ndarray]]:
    """(description, theta~ vector) of every symmetry the solve gauged, and ``extra``."""
    out = []
    sqrt_w = np.sqrt(reduced.weights)[:, None]
    for g in gauges:
        if g["symmetry"] == "spin":
            theta = np.tile([0.0, 0.0, 1.0], (len(reduced.q), 1))
            out.append(({"symmetry": "spin", "about": "the rod's own axis d3"}, (sqrt_w * theta).ravel()))
        elif g["symmetry"] == "rigid rotation":
            a = np.asarray(g["axis"], float)
            theta = quat.fixed_to_body(reduced.q, np.broadcast_to(a, (len(reduced.q), 3)))
            out.append(({"symmetry": "rigid rotation", "axis": a.tolist()}, (sqrt_w * theta).ravel()))
        elif g["symmetry"] == "counter-spin":
            a = np.asarray(g["axis"], float)
            theta = counter_spin_theta(reduced.q, a)
            if np.max(np.linalg.norm(theta, axis=1)) > 1e-6:  # a straight rod on the axis: no orbit
                out.append(({"symmetry": "counter-spin", "about": COUNTER_SPIN, "axis": a.tolist()},
                            (sqrt_w * theta).ravel()))
    if extra is not None and not any(g["symmetry"] == "counter-spin" for g in gauges):
        out.append(extra)
    return out


SYMMETRY_RESIDUAL = 1e-7
COUNTER_SPIN = "rotation about the common axis of the clamps with the frame spun back"


def zero_modes(gauges: list[dict], reduced: ReducedHessian, problem: Problem | None = None, p: np.ndarray | None = None) -> tuple[list[dict], np.ndarray]:
    """Descriptions of the independent symmetry zero modes and an orthonormal basis of them
    (n x k). Generators that coincide (spin and rotation about the axis of a straight rod)
    count once, under the first name, with the other recorded."""
    extra = clamp_axis_generator(problem, p, reduced) if problem is not None else None
    check = None
    if extra is not None:
        check = _verify(reduced, extra[1] / np.linalg.norm(extra[1]))
        if check["residual"] > SYMMETRY_RESIDUAL or check["tangent_residual"] > SYMMETRY_RESIDUAL:
            extra = None  # the held chord is not along the axis: no symmetry
    found = generators(gauges, reduced, extra)
    modes: list[dict] = []
    basis = np.zeros((reduced.size, 0))
    for info, v in found:
        # the first mode, the extra generator alone, is the vector verified above (nothing to
        # project out: the same numbers), so its check is not made twice
        verified = check if not modes and extra is not None and v is extra[1] else None
        v = v - basis @ (basis.T @ v)
        if np.linalg.norm(v) < 1e-8 * np.sqrt(reduced.size):
            if modes:
                modes[-1].setdefault("coincides_with", []).append(info)
            continue
        v = v / np.linalg.norm(v)
        modes.append({**info, **(verified if verified is not None else _verify(reduced, v))})
        basis = np.column_stack([basis, v])
    return modes, basis


def _verify(reduced: ReducedHessian, v: np.ndarray) -> dict:
    """How exactly v is a null vector of the second variation: A v in range(C^T), C v = 0."""
    Av = reduced.A @ v
    C = reduced.C
    if C.shape[0]:
        y = np.linalg.lstsq(C.T, Av, rcond=None)[0]
        Av = Av - C.T @ y
    scale = max(reduced.scale(), 1e-300)
    return {
        "eigenvalue": float(v @ (reduced.A @ v)),
        "residual": float(np.linalg.norm(Av) / scale),
        "tangent_residual": float(np.linalg.norm(C @ v)) if C.shape[0] else 0.0,
    }
