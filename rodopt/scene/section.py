"""``rod.section`` and ``rod.material``: a cross-section and a material in place of stiffnesses.

A dimension is a number (constant along the rod) or, with ``s``, a list of values at those
arc lengths (a tapered rod: each dimension piecewise linear in s, a repeated s a jump). The
stiffness the rest of rodopt reads, ``rod.stiffness``, is derived from them: constant, or a
piecewise-linear table in s whose points are chosen so that it meets the exact ``E I(s)``,
``G J(s)`` of the linearly tapered dimensions within ``section.tolerance`` (relative; ``I``
is cubic in a tapered thickness: a straight line between the table's ends alone is 33 % off
at mid-length for a thickness halving). Every point of the table is an interval boundary of
the Hamiltonian cross-check, so the tolerance trades accuracy against time: 1e-4 puts about
80 points on a halving thickness (79 for a strip 0.5 to 0.25 mm thick).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from .. import sections
from .errors import BelowKey



class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _number(v: Any) -> float:
    from .schema import _real  # schema imports this module: the number rules are its own

    return _real(v)


def _dimension(v: Any):
    if isinstance(v, (list, tuple)):
        out = []
        for i, x in enumerate(v):
            try:
                out.append(_number(x))
            except ValueError as e:
                raise ValueError(f"component {i}: {e}") from None
        return tuple(out)
    return _number(v)


def _stations(v: Any):
    if not isinstance(v, (list, tuple)):
        raise ValueError(f"expected a list of arc lengths, got {v!r}")
    return _dimension(v)


Number = Annotated[float, BeforeValidator(_number)]
Dimension = Annotated[float | tuple[float, ...], BeforeValidator(_dimension)]
Stations = Annotated[tuple[float, ...], BeforeValidator(_stations)]


def sample_table(stations: np.ndarray, values: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Piecewise-linear values at s (the first axis of ``values`` runs along ``stations``);
    at a repeated station (a jump) the value on the right."""
    stations, values, s = np.asarray(stations, float), np.asarray(values, float), np.asarray(s, float)
    idx = np.clip(np.searchsorted(stations, s, side="right") - 1, 0, len(stations) - 2)
    s0, s1 = stations[idx], stations[idx + 1]
    t = np.clip((s - s0) / np.where(s1 > s0, s1 - s0, 1.0), 0.0, 1.0)
    t = t.reshape(t.shape + (1,) * (values.ndim - 1))
    return (1 - t) * values[idx] + t * values[idx + 1]


def check_stations(s: tuple[float, ...]) -> None:
    """At least two, non-decreasing, a value repeated at most once (a jump)."""
    if len(s) < 2:
        raise ValueError("a table needs at least two points")
    ds = np.diff(s)
    if np.any(ds < 0):
        raise ValueError("must be non-decreasing")
    if np.any((ds[1:] == 0) & (ds[:-1] == 0)):
        raise ValueError("a value may repeat at most once (a jump)")


def _keyed(make) -> None:
    """Call a rodopt.sections constructor; its 'key: why' ValueError becomes a BelowKey."""
    try:
        make()
    except ValueError as e:
        key, _, why = str(e).partition(": ")
        raise BelowKey((key,), why) from None


class SectionSpec(_Frozen):
    """A cross-section by its shape and dimensions (lengths in the scene's unit)."""

    shape: Literal["rectangle", "circle", "tube", "ellipse"]
    s: Stations | None = Field(None, description="arc lengths of a tapered section's table")
    width: Dimension | None = Field(None, description="rectangle, ellipse: along d1")
    thickness: Dimension | None = Field(None, description="rectangle, ellipse: along d2")
    diameter: Dimension | None = Field(None, description="circle")
    outer_diameter: Dimension | None = Field(None, description="tube")
    inner_diameter: Dimension | None = Field(None, description="tube")
    tolerance: Number = Field(1e-4, gt=0, lt=0.1, description="tapered: relative error of the derived stiffness table")

    @model_validator(mode="after")
    def _check(self):
        needed = sections.DIMENSIONS[self.shape]
        for name in ("width", "thickness", "diameter", "outer_diameter", "inner_diameter"):
            given = getattr(self, name) is not None
            if given and name not in needed:
                raise BelowKey((name,), f"does not apply to shape {self.shape} (it takes {', '.join(needed)})")
            if not given and name in needed:
                raise BelowKey((name,), f"required for shape {self.shape} (it takes {', '.join(needed)})")
        tabulated = [n for n in needed if isinstance(getattr(self, n), tuple)]
        if self.s is None and tabulated:
            raise BelowKey((tabulated[0],), "a list of values needs the arc lengths s: [...] beside it "
                                            "(one value per s), or give one number for a constant section")
        if self.s is not None:
            try:
                check_stations(self.s)
            except ValueError as e:
                raise BelowKey(("s",), str(e)) from None
            for n in tabulated:
                if len(getattr(self, n)) != len(self.s):
                    raise BelowKey((n,), f"expected {len(self.s)} values (one per s), got {len(getattr(self, n))}")
        _keyed(self.at_stations)
        return self

    @property
    def tapered(self) -> bool:
        """True where the section's dimensions change along s."""
        return self.s is not None and any(len(set(v)) > 1 for v in self._columns().values())

    def _columns(self) -> dict[str, np.ndarray]:
        """Each dimension at the table's stations (or one value when constant)."""
        n = len(self.s) if self.s is not None else 1
        return {k: np.broadcast_to(np.asarray(getattr(self, k), float), (n,)).copy()
                for k in sections.DIMENSIONS[self.shape]}

    def at_stations(self) -> sections.Section:
        """The section at the table's stations (one station when constant)."""
        return sections.section(self.shape, **self._columns())

    def at(self, s: float | np.ndarray) -> sections.Section:
        """The section at arc lengths s (dimensions interpolated linearly; right limits at a jump)."""
        s = np.atleast_1d(np.asarray(s, float))
        cols = self._columns()
        if self.s is None:
            return sections.section(self.shape, **{k: np.full(len(s), v[0]) for k, v in cols.items()})
        return sections.section(self.shape, **{k: sample_table(self.s, v, s) for k, v in cols.items()})


class MaterialSpec(_Frozen):
    """A linear elastic isotropic material: E and exactly one of G or ν."""

    youngs_modulus: Number = Field(gt=0)
    shear_modulus: Number | None = Field(None, gt=0)
    poissons_ratio: Number | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.shear_modulus is None and self.poissons_ratio is None:
            raise ValueError("give shear_modulus or poissons_ratio beside youngs_modulus")
        if self.shear_modulus is not None and self.poissons_ratio is not None:
            raise BelowKey(("poissons_ratio",), "give shear_modulus or poissons_ratio, not both")
        _keyed(self.material)
        return self

    def material(self) -> sections.Material:
        """The material as rodopt.sections.Material (E, G and nu, the missing one derived)."""
        return sections.material(self.youngs_modulus, self.shear_modulus, self.poissons_ratio)


# The validation context key under which a scene is built with the points of another's
# derived stiffness table (rodopt.scene.build.build_scene(..., context=...)).
TAPER_LAYOUT = "taper_layout"


def derived_stiffness(section: SectionSpec, material: MaterialSpec, length: float,
                      layout: tuple | None = None) -> tuple[dict, float, tuple | None]:
    """The ``rod.stiffness`` mapping (constant, or a table in s) of a section and a material,
    the table's largest relative error against the exact stiffness between its points, and its
    layout: per piece of the section's table, the relative positions (0 to 1) of its points.

    A ``layout`` given (that of the same section at other values of its numbers) places the
    points there instead of choosing them for the tolerance: the chosen points jump (one more
    or one fewer) as a dimension changes, so the stiffness would not be a smooth function of
    it; a derivative holds the layout of the scene it differentiates (rodopt.sensitivity)."""
    mat = material.material()
    if not section.tapered:
        return {"constant": tuple(section.at_stations().stiffness(mat)[0].tolist())}, 0.0, None
    st = np.asarray(section.s, float)
    tol = 1e-12 * length
    if abs(st[0]) > tol or abs(st[-1] - length) > tol:
        raise BelowKey(("section", "s"), f"the table must run from s = 0 to s = length = {length:g}, "
                                         f"got {st[0]:g} to {st[-1]:g}")

    def K(s):
        return section.at(s).stiffness(mat)

    pieces = [(a, b) for a, b in zip(st[:-1], st[1:]) if b > a]  # a jump (b == a) is listed by its neighbours
    if layout is not None and len(layout) != len(pieces):
        layout = None  # another table of the section: choose its points afresh
    points, values, worst, relative = [], [], 0.0, []
    # evaluate strictly inside each piece so that a jump at either end is not crossed
    eps = 1e-13 * max(1.0, length)
    for i, (a, b) in enumerate(pieces):
        def piece(x, a=a, b=b):
            return K(np.clip(x, a + eps, b - eps))

        if layout is None:
            p, err = sections.tolerance_points(piece, a, b, section.tolerance)
        else:
            p = a + np.asarray(layout[i], float) * (b - a)
            p[0], p[-1] = a, b
            err = float(np.max(sections.line_errors(piece, p)))
        worst = max(worst, err)
        relative.append(tuple(((p - a) / (b - a)).tolist()))
        points += p.tolist()
        values += piece(p).tolist()
    # neighbouring pieces share their end point: keep one where the value is continuous
    keep = [0] + [j for j in range(1, len(points)) if not (points[j] == points[j - 1] and
                                                           np.allclose(values[j], values[j - 1], rtol=1e-15, atol=0))]
    pts = [points[j] for j in keep]
    vals = [tuple(values[j]) for j in keep]
    return {"s": tuple(pts), "values": tuple(vals)}, worst, tuple(relative)
