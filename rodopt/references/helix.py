"""The natural helix: an unloaded rod with constant unstressed strains."""

from __future__ import annotations

import numpy as np


def helix_frames(s: np.ndarray, uhat: np.ndarray, R0: np.ndarray | None = None) -> dict:
    """Unloaded rod with constant unstressed strains (7.134 with u = uhat): the frame turns
    at the constant body rate uhat, so R(s) = R0 exp(s [uhat]x) and
    r(s) = R0 int_0^s exp(t [uhat]x) e3 dt; R0 the directors (d1 d2 d3) at s = 0, the
    identity by default."""
    from scipy.linalg import expm

    uhat = np.asarray(uhat, float)
    R0 = np.eye(3) if R0 is None else np.asarray(R0, float)
    W = np.array([[0, -uhat[2], uhat[1]], [uhat[2], 0, -uhat[0]], [-uhat[1], uhat[0], 0]])
    w = np.linalg.norm(uhat)
    e3 = np.array([0.0, 0.0, 1.0])
    out = []
    for si in np.atleast_1d(s):
        if w == 0:
            out.append(R0 @ (si * e3))
            continue
        # closed form of int exp(t W) dt e3 (Rodrigues)
        a = uhat / w
        along = np.dot(a, e3) * a * si
        perp = e3 - np.dot(a, e3) * a
        rot = (np.sin(w * si) / w) * perp + ((1 - np.cos(w * si)) / w) * np.cross(a, perp)
        out.append(R0 @ (along + rot))
    frames = [R0 @ expm(si * W) for si in np.atleast_1d(s)]
    return {"r": np.array(out), "R": np.array(frames)}
