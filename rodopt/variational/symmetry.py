"""The counter-spin symmetry read from an NLP's parameters: the rotation about a common clamp
axis a with the frame spun back, exp(t a/2) * q_k * exp(-t e3/2), which the solve gauges only
where its guess leaves the axis (rodopt.stability.symmetries). A sweep changes p under one
layout, so the KKT system (Newton, the continuation corrector) and the stability decide it
from p, with the tolerances of rodopt.scene.supports."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..geometry import quaternion as quat
from ..scene.supports import ALIGNED, aligned

if TYPE_CHECKING:
    from .nlp import Problem


def clamp_axis(problem: Problem, p: np.ndarray) -> np.ndarray | None:
    """The common clamp axis a of the counter-spin symmetry, where the scene has one: an
    isotropic rod, every clamp tangent along a, the dead load along a, no other gauge. Read
    from the NLP's parameters p (a sweep changes them under one layout), with the tolerances
    of rodopt.scene.supports (ISOTROPY_RTOL through the law, ALIGNED), so that it agrees with
    supports_of(scene).counter_axis on the scene at p."""
    off = problem.params.offsets
    lay = problem.layout
    clamps = [np.asarray(p[off[name]]) for name in ("q_start", "q_end") if name in off]
    if not clamps or lay.position_gauge is not None or lay.frame_gauges:
        return None
    uhat = np.asarray(p[off["uhat"]]).reshape(-1, 3)
    if uhat[:, :2].any():
        return None
    tangents = [quat.d3(c) / np.dot(c, c) for c in clamps]
    a = tangents[0]
    # the dead load first (a cantilever's fails here), then the isotropy (an energy expression's
    # test turns W): conditions without side effects, so their order does not change the answer;
    # np.cross and np.linalg.norm's numbers by quat's written-out products
    w = np.asarray(p[off["w"]]).reshape(-1, 3)  # the dead-load weight of every element
    if quat.norms(quat.cross(w, a)).max() > ALIGNED * max(1.0, np.abs(w).max()):
        return None
    law = lay.law
    rows = np.asarray(p[off["material"]]).reshape(-1, law.size)
    if not law.isotropic(rows, 1.0 / float(np.sum(p[off["h"]]))):
        return None
    if not all(aligned(t, a) for t in tangents[1:]):
        return None
    return a


def counter_spin_theta(q: np.ndarray, a: np.ndarray) -> np.ndarray:
    """theta_k = R_k^T a - e3 at the nodes q (nf, 4): the counter-spin rotation about a."""
    return quat.fixed_to_body(q, np.broadcast_to(a, (len(q), 3))) - np.array([0.0, 0.0, 1.0])
