"""Cross-sections and materials: the stiffnesses K = (E I1, E I2, G J) of a rod and the
stresses its moments cause.

Axes: ``x1`` along ``d1``, ``x2`` along ``d2`` (the section's plane), ``d3`` the rod's
tangent. ``I1 = ∫ x2² dA`` is the second moment about the ``d1`` axis: ``K1 = E I1`` resists
the curvature ``u1`` (rotation of the section about ``d1``, which moves the centre line along
``d2``: ``d3' = u × d3 = u1 d1 × d3 + ... = -u1 d2 + u2 d1``). ``I2 = ∫ x1² dA`` likewise about
``d2``. ``J`` is Saint-Venant's torsion constant (``K3 = G J``). A rectangle's ``width`` lies
along ``d1`` and its ``thickness`` along ``d2``, so a thin strip (width ≫ thickness) has the
small ``I1 = width thickness³ / 12`` and bends most easily along ``d2``.

Stresses (linear elasticity, plane sections): the normal stress at ``(x1, x2)`` is
``σ = N/A + m1 x2 / I1 - m2 x1 / I2`` (``N = n·d3``, tension positive), the largest shear stress
of torsion ``τ = |m3| / Z_t`` with ``Z_t`` the torsional section modulus. Every function takes
numbers or numpy arrays (a tapered rod: one value per station) and returns the same shapes.

    >>> from rodopt import sections
    >>> strip = sections.rectangle(width=0.02, thickness=0.0005)
    >>> steel = sections.material(youngs_modulus=2.0e11, shear_modulus=8.0e10)
    >>> strip.stiffness(steel)            # [E I1, E I2, G J], N m²
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable

SHAPES = ("rectangle", "circle", "tube", "ellipse")
# the dimensions each shape takes (all lengths, in the scene's length unit)
DIMENSIONS = {
    "rectangle": ("width", "thickness"),
    "ellipse": ("width", "thickness"),
    "circle": ("diameter",),
    "tube": ("outer_diameter", "inner_diameter"),
}

# Saint-Venant's series for the rectangle converge exponentially once the 1/n^5 sum is taken
# out exactly: sum over odd n of 1/n^5 = (1 - 2^-5) zeta(5).
_ODD_INV5 = (31 / 32) * 1.0369277551433699263
_TERMS = np.arange(1, 80, 2, dtype=float)  # odd n; e^(-pi n / 2) < 1e-300 beyond


@dataclass(frozen=True)
class Material:
    """A linear elastic isotropic material; ``shear_modulus`` G, or ``E / (2 (1 + ν))``."""

    youngs_modulus: float
    shear_modulus: float
    poissons_ratio: float | None = None  # as given, or E/(2G) - 1

    def to_dict(self) -> dict:
        """E, G and nu as result.json holds them."""
        return {"youngs_modulus": self.youngs_modulus, "shear_modulus": self.shear_modulus,
                "poissons_ratio": self.poissons_ratio}


def material(youngs_modulus: float, shear_modulus: float | None = None, poissons_ratio: float | None = None) -> Material:
    """E with exactly one of G or ν (``G = E / (2 (1 + ν))``); ValueError otherwise."""
    E = float(youngs_modulus)
    if not E > 0:
        raise ValueError(f"youngs_modulus: must be positive, got {E:g}")
    if (shear_modulus is None) == (poissons_ratio is None):
        raise ValueError("give exactly one of shear_modulus or poissons_ratio")
    if poissons_ratio is not None:
        nu = float(poissons_ratio)
        if not -1 < nu <= 0.5:
            raise ValueError(f"poissons_ratio: must lie in (-1, 0.5] for a stable isotropic solid, got {nu:g}")
        return Material(E, E / (2 * (1 + nu)), nu)
    G = float(shear_modulus)
    if not G > 0:
        raise ValueError(f"shear_modulus: must be positive, got {G:g}")
    return Material(E, G, E / (2 * G) - 1)


@dataclass(frozen=True)
class Section:
    """The properties of a cross-section (numbers, or arrays along s for a tapered rod).

    ``I1``, ``I2`` second moments about the d1 and d2 axes, ``J`` the torsion constant,
    ``c1``, ``c2`` the extreme-fibre distances along d1 and d2, ``torsion_modulus`` Z_t with
    the largest torsional shear stress ``|m3| / Z_t``."""

    shape: str
    dimensions: dict
    area: np.ndarray | float
    I1: np.ndarray | float
    I2: np.ndarray | float
    J: np.ndarray | float
    c1: np.ndarray | float
    c2: np.ndarray | float
    torsion_modulus: np.ndarray | float

    def __post_init__(self):
        # numbers in, numbers out: a section of scalar dimensions holds plain floats
        for name in ("area", "I1", "I2", "J", "c1", "c2", "torsion_modulus"):
            value = np.asarray(getattr(self, name), float)
            object.__setattr__(self, name, float(value) if value.ndim == 0 else value)
        object.__setattr__(self, "dimensions", {k: (float(v) if np.ndim(v) == 0 else np.asarray(v, float))
                                                for k, v in self.dimensions.items()})

    def stiffness(self, mat: Material) -> np.ndarray:
        """``[E I1, E I2, G J]`` (shape (3,) or (n, 3) for a tapered section)."""
        return np.stack(np.broadcast_arrays(mat.youngs_modulus * np.asarray(self.I1, float),
                                            mat.youngs_modulus * np.asarray(self.I2, float),
                                            mat.shear_modulus * np.asarray(self.J, float)), -1)

    def bending_stress(self, m1: np.ndarray | float, m2: np.ndarray | float) -> np.ndarray:
        """The largest |m1 x2 / I1 - m2 x1 / I2| over the section (plane sections, linear
        elasticity): at a corner of the rectangle, on the boundary of the ellipse, on the
        outer circle of a round section."""
        m1, m2 = np.abs(np.asarray(m1, float)), np.abs(np.asarray(m2, float))
        a, b = m1 * self.c2 / self.I1, m2 * self.c1 / self.I2  # the two fibre stresses
        if self.shape == "rectangle":
            return a + b
        return np.hypot(a, b)  # ellipse: max over x = (c1 cos t, c2 sin t); round: a, b radial

    def shear_stress(self, m3: np.ndarray | float) -> np.ndarray:
        """The largest shear stress of torsion, |m3| / Z_t (Saint-Venant; for the rectangle
        at the middle of the long sides, for the ellipse at the ends of the minor axis)."""
        return np.abs(np.asarray(m3, float)) / self.torsion_modulus

    def axial_stress(self, tension: np.ndarray | float) -> np.ndarray:
        """N / A."""
        return np.asarray(tension, float) / self.area

    def to_dict(self) -> dict:
        """The shape, its dimensions and its properties (area, I1, I2, J, c1, c2, torsion modulus)."""
        keys = ("area", "I1", "I2", "J", "c1", "c2", "torsion_modulus")
        return {"shape": self.shape, **{k: _plain(v) for k, v in self.dimensions.items()},
                **{k: _plain(getattr(self, k)) for k in keys}}


def _plain(v):
    a = np.asarray(v, float)
    return float(a) if a.ndim == 0 else a.tolist()


def _positive(name: str, v) -> np.ndarray:
    a = np.asarray(v, float)
    if not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise ValueError(f"{name}: must be positive, got {np.min(a):g}")
    return a


def rectangle_torsion(long_side: np.ndarray | float, short_side: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Saint-Venant's solution for a rectangle a x b, a >= b (Timoshenko & Goodier, §109):
    ``J = (a b³/3) [1 - (192/π⁵)(b/a) Σ_odd tanh(nπa/2b)/n⁵]`` and the largest shear stress
    ``τ = T b k / J``, ``k = 1 - (8/π²) Σ_odd 1/(n² cosh(nπa/2b))``; returns (J, Z_t = J/(b k))."""
    a, b = np.broadcast_arrays(np.asarray(long_side, float), np.asarray(short_side, float))
    x = (np.pi * a / (2 * b))[..., None] * _TERMS
    n = _TERMS
    tail = np.sum((1 - np.tanh(x)) / n**5, -1)  # the exponentially small part
    J = a * b**3 / 3 * (1 - 192 / np.pi**5 * (b / a) * (_ODD_INV5 - tail))
    with np.errstate(over="ignore"):
        k = 1 - 8 / np.pi**2 * np.sum(1 / (n**2 * np.cosh(x)), -1)
    return J, J / (b * k)


def rectangle(width: np.ndarray | float, thickness: np.ndarray | float) -> Section:
    """A solid rectangle, ``width`` along d1 and ``thickness`` along d2."""
    w, t = np.broadcast_arrays(_positive("width", width), _positive("thickness", thickness))
    J, Zt = rectangle_torsion(np.maximum(w, t), np.minimum(w, t))
    return Section("rectangle", {"width": w, "thickness": t}, area=w * t, I1=w * t**3 / 12, I2=t * w**3 / 12,
                   J=J, c1=w / 2, c2=t / 2, torsion_modulus=Zt)


def ellipse(width: np.ndarray | float, thickness: np.ndarray | float) -> Section:
    """A solid ellipse with axes ``width`` (along d1) and ``thickness`` (along d2):
    ``J = π a³ b³ / (a² + b²)`` for semi-axes a, b, largest shear ``2 T / (π a b min(a, b))``."""
    w, t = np.broadcast_arrays(_positive("width", width), _positive("thickness", thickness))
    a, b = w / 2, t / 2
    return Section("ellipse", {"width": w, "thickness": t}, area=np.pi * a * b, I1=np.pi * a * b**3 / 4,
                   I2=np.pi * a**3 * b / 4, J=np.pi * a**3 * b**3 / (a**2 + b**2), c1=a, c2=b,
                   torsion_modulus=np.pi * a * b * np.minimum(a, b) / 2)


def tube(outer_diameter: np.ndarray | float, inner_diameter: np.ndarray | float) -> Section:
    """A circular tube (``inner_diameter`` 0 is a solid circle): ``I = π (D⁴ - d⁴) / 64``,
    ``J = 2 I``, largest shear ``T (D/2) / J``."""
    D = _positive("outer_diameter", outer_diameter)
    d = np.asarray(inner_diameter, float)
    D, d = np.broadcast_arrays(D, d)
    if not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(d >= D):
        raise ValueError("inner_diameter: must lie in [0, outer_diameter)")
    I = np.pi * (D**4 - d**4) / 64
    return Section("tube", {"outer_diameter": D, "inner_diameter": d}, area=np.pi * (D**2 - d**2) / 4, I1=I, I2=I,
                   J=2 * I, c1=D / 2, c2=D / 2, torsion_modulus=4 * I / D)


def circle(diameter: np.ndarray | float) -> Section:
    """A solid circle: ``I = π D⁴ / 64``, ``J = π D⁴ / 32``."""
    D = _positive("diameter", diameter)
    s = tube(D, np.zeros_like(D))
    return Section("circle", {"diameter": D}, area=s.area, I1=s.I1, I2=s.I2, J=s.J, c1=s.c1, c2=s.c2,
                   torsion_modulus=s.torsion_modulus)


_MAKERS = {"rectangle": rectangle, "ellipse": ellipse, "tube": tube, "circle": circle}


def section(shape: str, **dimensions) -> Section:
    """``section("rectangle", width=..., thickness=...)``: the shape by name."""
    if shape not in _MAKERS:
        raise ValueError(f"shape: expected one of {', '.join(SHAPES)}, got {shape!r}")
    return _MAKERS[shape](**dimensions)


def thin_strip_limit(width: float, thickness: float) -> float:
    """``J = w t³ / 3``: the thin-strip approximation rodopt does not use (for comparison)."""
    return float(max(width, thickness) * min(width, thickness) ** 3 / 3)


def line_errors(f: Callable[[np.ndarray], np.ndarray], p: np.ndarray) -> np.ndarray:
    """Per piece [p_j, p_j+1]: the largest relative error, at the piece's quarter points, of the
    straight line between f(p_j) and f(p_j+1) against the vector function f."""
    ts = np.array([0.25, 0.5, 0.75])
    lo, hi = p[:-1], p[1:]
    flo, fhi = f(lo), f(hi)
    x = lo[:, None] + ts * (hi - lo)[:, None]
    exact = f(x.ravel()).reshape(x.shape + (-1,))
    line = (1 - ts)[None, :, None] * flo[:, None] + ts[None, :, None] * fhi[:, None]
    return np.max(np.abs(line - exact) / np.abs(exact), axis=(1, 2))


def tolerance_points(f: Callable[[np.ndarray], np.ndarray], a: float, b: float, rtol: float, max_pieces: int = 512) -> tuple[np.ndarray, float]:
    """Points a = p0 < ... < pm = b such that the straight lines between f(p_j) meet the
    vector function f within rtol (relative, at each piece's quarter points), and the largest
    relative error found (above rtol only where max_pieces stopped the refinement). A piece
    that misses is cut into up to three equal parts (the error falls like 1/m²) until every
    piece meets rtol, so the points crowd where f curves most (the thin end of a taper)."""
    p = np.array([a, b], float)
    while True:
        err = line_errors(f, p)
        worst = float(np.max(err))
        if worst <= rtol or len(p) - 1 >= max_pieces:
            return p, worst
        # a few parts at a time, so that the spacing follows the local curvature
        parts = np.where(err > rtol, np.minimum(3, np.ceil(np.sqrt(err / rtol) * 1.05)), 1).astype(int)
        pieces = [np.linspace(lo, hi, k + 1)[:-1] for lo, hi, k in zip(p[:-1], p[1:], parts)]
        p = np.r_[np.concatenate(pieces), b]
        if len(p) - 1 > max_pieces:
            p = np.linspace(a, b, max_pieces + 1)
