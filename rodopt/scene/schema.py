"""The scene: one rod and what holds it, validated once and frozen.

Pure data, no YAML here: ``rodopt.scene.loader`` turns a file into the mapping these models
validate. Numbers must be finite; booleans and strings are never taken for numbers.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, PrivateAttr, StrictBool, ValidationInfo, field_validator,
                      model_validator)

from ..geometry import quaternion as quat
from .errors import BelowKey
from .section import TAPER_LAYOUT, MaterialSpec, SectionSpec, derived_stiffness, sample_table


def _describe(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _real(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"expected a number, got {_describe(v)}")
    if not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {v}")
    return float(v)


def _count(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v != int(v):
        raise ValueError(f"expected a whole number, got {_describe(v)}")
    return int(v)


def _vector(n: int, *, nullable: bool = False):
    def check(v: Any):
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise ValueError(f"expected a list of {n} numbers, got {_describe(v)}")
        out = []
        for i, x in enumerate(v):
            if x is None and nullable:
                out.append(None)
                continue
            try:
                out.append(_real(x))
            except ValueError as e:
                raise ValueError(f"component {i}: {e}") from None
        return tuple(out)

    return check


Real = Annotated[float, BeforeValidator(_real)]
Count = Annotated[int, BeforeValidator(_count)]
Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_vector(3))]
Vec4 = Annotated[tuple[float, float, float, float], BeforeValidator(_vector(4))]
NullableVec3 = Annotated[tuple[float | None, float | None, float | None], BeforeValidator(_vector(3, nullable=True))]


class Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    def __eq__(self, other: object) -> bool:
        """Equal when of one type with equal fields. Pydantic's own test also compares the
        private attributes, which here are caches derived from the fields (numpy arrays among
        them, whose == has no truth value)."""
        if not isinstance(other, BaseModel):
            return NotImplemented
        return type(self) is type(other) and self.__dict__ == other.__dict__


class Table(Frozen):
    """Piecewise-linear values in s; a repeated s marks a jump."""

    s: tuple[Real, ...]
    values: tuple[Vec3, ...]

    @model_validator(mode="after")
    def _check(self):
        if len(self.s) < 2:
            raise ValueError("s: a table needs at least two points")
        if len(self.s) != len(self.values):
            raise ValueError(f"values: expected {len(self.s)} rows (one per s), got {len(self.values)}")
        ds = np.diff(self.s)
        if np.any(ds < 0):
            raise ValueError("s: must be non-decreasing")
        if np.any((ds[1:] == 0) & (ds[:-1] == 0)):
            raise ValueError("s: a value may repeat at most once (a jump)")
        return self

    def sample(self, s: np.ndarray) -> np.ndarray:
        """Values at s, shape (len(s), 3); at a jump the value on the right."""
        return sample_table(self.s, self.values, s)


def _constant_or_table(v: Any):
    if isinstance(v, dict):
        return v
    if isinstance(v, (list, tuple)):
        return {"constant": v}
    raise ValueError(f"expected a list of 3 numbers or a table {{s: [...], values: [...]}}, got {_describe(v)}")


def _rows_equal(rows) -> bool:
    """Whether every row of a table equals the first, exactly (a plain comparison: the
    properties that ask are read several times a solve)."""
    v = np.asarray(rows, float)
    return bool(np.all(v == v[:1]))


class Field3(Frozen):
    """A material field in s: constant, or a piecewise-linear table."""

    constant: Vec3 | None = None
    s: tuple[Real, ...] | None = None
    values: tuple[Vec3, ...] | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.constant is None:
            if self.s is None or self.values is None:
                raise ValueError("a table needs both 's' and 'values'")
            Table(s=self.s, values=self.values)
        return self

    @property
    def table(self) -> Table | None:
        """The table in s of a field given as one, None for a constant."""
        return None if self.constant is not None else Table(s=self.s, values=self.values)

    @property
    def is_constant(self) -> bool:
        """True where the field has one value along the whole rod (a table of equal rows too)."""
        return self.constant is not None or _rows_equal(self.values)

    def sample(self, s: np.ndarray) -> np.ndarray:
        """The field's three components at the arc lengths s, (len(s), 3): linear between the table's
        points."""
        if self.constant is not None:
            return np.repeat(np.asarray(self.constant)[None, :], len(s), 0)  # np.tile's rows, one call
        return self.table.sample(np.asarray(s, float))

    def breakpoints(self) -> np.ndarray:
        """The s of the table's points (empty for a constant): where meshes put nodes."""
        return np.array([] if self.constant is not None else self.s)

    def limits(self, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
        """Values at a (from the right) and b (from the left) of the linear piece holding [a, b]."""
        if self.constant is not None:
            v = np.asarray(self.constant, float)
            return v, v
        s = np.asarray(self.s, float)
        vals = np.asarray(self.values, float)
        i = int(np.clip(np.searchsorted(s, 0.5 * (a + b), side="right") - 1, 0, len(s) - 2))
        while i < len(s) - 2 and s[i + 1] <= s[i]:
            i += 1
        s0, s1 = s[i], s[i + 1]
        line = lambda t: vals[i] + (vals[i + 1] - vals[i]) * (t - s0) / (s1 - s0)  # noqa: E731
        return line(a), line(b)

    def element_average(self, nodes: np.ndarray, weight: "Field3 | None" = None) -> np.ndarray:
        """Exact averages over [s_k, s_k+1] of the field (or of weight*field / mean weight)."""
        pts = np.unique(np.concatenate([nodes, self.breakpoints(), weight.breakpoints() if weight else []]))
        pts = pts[(pts >= nodes[0]) & (pts <= nodes[-1])]
        # Simpson is exact for the product of two piecewise-linear factors on each sub-interval.
        a, b = pts[:-1], pts[1:]
        mid = 0.5 * (a + b)
        eps = 1e-14 * abs(nodes[-1] - nodes[0])  # relative: the same in any units
        fa, fm, fb = (self.sample(a + eps), self.sample(mid), self.sample(b - eps))
        if weight is not None:
            wa, wm, wb = (weight.sample(a + eps), weight.sample(mid), weight.sample(b - eps))
            fa, fm, fb = fa * wa, fm * wm, fb * wb
        integral = ((b - a)[:, None] / 6) * (fa + 4 * fm + fb)
        owner = np.clip(np.searchsorted(nodes, mid, side="right") - 1, 0, len(nodes) - 2)
        total = np.zeros((len(nodes) - 1, 3))
        np.add.at(total, owner, integral)
        return total / np.diff(nodes)[:, None]


MaterialField = Annotated[Field3, BeforeValidator(_constant_or_table)]


def _is_matrix(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) == 3 and all(isinstance(r, (list, tuple)) for r in v)


def _split_matrix(v: Any, where: str = "") -> tuple[tuple, tuple]:
    """A symmetric 3x3 matrix -> (diagonal, off-diagonal (K23, K13, K12))."""
    rows = []
    for i, r in enumerate(v):
        try:
            rows.append(_vector(3)(r))
        except ValueError as e:
            raise ValueError(f"{where}row {i} of the stiffness matrix: {e}") from None
    M = np.array(rows)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if M[i, j] != M[j, i]:
            raise ValueError(f"{where}the stiffness matrix must be symmetric: K[{i}][{j}] = {M[i, j]:g} but "
                             f"K[{j}][{i}] = {M[j, i]:g}")
    return tuple(np.diag(M).tolist()), (M[1, 2], M[0, 2], M[0, 1])


def _stiffness(v: Any):
    """[K1, K2, K3], a symmetric 3x3 matrix, or a table whose rows are either."""
    if _is_matrix(v):
        diagonal, off = _split_matrix(v)
        return {"constant": diagonal, "coupling": off if any(off) else None, "matrix": True}
    if isinstance(v, dict) and isinstance(v.get("values"), (list, tuple)) and any(_is_matrix(r) for r in v["values"]):
        diagonals, offs = [], []
        for i, row in enumerate(v["values"]):
            if _is_matrix(row):
                d, o = _split_matrix(row, f"values[{i}]: ")
            else:
                d, o = row, (0.0, 0.0, 0.0)
            diagonals.append(d)
            offs.append(o)
        return {**v, "values": diagonals, "coupling_values": offs if any(any(o) for o in offs) else None, "matrix": True}
    return _constant_or_table(v)


OFF_DIAGONAL = ((1, 2), (0, 2), (0, 1))  # the entries (K23, K13, K12)


class Stiffness(Field3):
    """The stiffness: its diagonal K1, K2, K3 (the fields of Field3: the scale of the problem)
    and, for a coupled matrix, the off-diagonal entries (K23, K13, K12), constant or one row per
    table point (the matrix is then piecewise linear in s, entry by entry, like the diagonal)."""

    coupling: Vec3 | None = None
    coupling_values: tuple[Vec3, ...] | None = None
    matrix: StrictBool = False  # given as 3x3 matrices (where error messages point)

    @model_validator(mode="after")
    def _check_coupling(self):
        if self.coupling is not None and self.constant is None:
            raise ValueError("a constant coupling needs a constant stiffness; give a table of matrices instead")
        if self.coupling_values is not None and (self.values is None or len(self.coupling_values) != len(self.values)):
            raise ValueError("coupling_values: one row per table point")
        return self

    @property
    def coupled(self) -> bool:
        """True where off-diagonal entries are given (a matrix stiffness, K not diagonal)."""
        return self.coupling is not None or self.coupling_values is not None

    @property
    def off_diagonal(self) -> Field3:
        """(K23, K13, K12) as a field of its own (zero where the matrix is diagonal)."""
        if self.constant is not None:
            return Field3(constant=self.coupling or (0.0, 0.0, 0.0))
        return Field3(s=self.s, values=self.coupling_values or tuple((0.0, 0.0, 0.0) for _ in self.values))

    @property
    def is_constant(self) -> bool:
        """True where the diagonal and the off-diagonal entries are both constant along s."""
        # a constant coupling goes with a constant stiffness only (_check_coupling)
        return self.constant is not None or (_rows_equal(self.values) and (self.coupling_values is None or
                                                                           _rows_equal(self.coupling_values)))

    def matrices(self) -> list[np.ndarray]:
        """Every matrix the scene gives (one, or one per table row)."""
        d = np.atleast_2d(np.asarray(self.constant if self.constant is not None else self.values, float))
        o = self.off_diagonal
        o = np.atleast_2d(np.asarray(o.constant if o.constant is not None else o.values, float))
        out = []
        for di, oi in zip(d, o):
            M = np.diag(di)
            for c, (i, j) in enumerate(OFF_DIAGONAL):
                M[i, j] = M[j, i] = oi[c]
            out.append(M)
        return out


class Energy(Frozen):
    """A strain energy W(w, s) other than the quadratic (7.152): an expression in w1 w2 w3 (the
    strain deviations u - u^), s, K1 K2 K3 (the diagonal of rod.stiffness) and the parameters
    (rodopt.scene.energy). Checked before any solve (rodopt.scene.consistency): known names
    only, dW/dw(0) = 0 (7.148), a Hessian positive definite over the strains the scene can reach."""

    expression: str
    parameters: dict[str, Real] = Field(default_factory=dict)

    @field_validator("expression", mode="before")
    @classmethod
    def _text(cls, v):
        if not isinstance(v, str):
            raise ValueError(f"expected the strain energy as text, got {_describe(v)}")
        return v

    @property
    def tree(self) -> tuple:
        """The parsed expression of rod.energy (rodopt.scene.energy), its parameters as names."""
        from .energy import parse

        return parse(self.expression, tuple(self.parameters))

    @property
    def depends_on_s(self) -> bool:
        """True where the expression uses the arc length s (then the law changes along the rod)."""
        from .energy import ARC, names_in

        return ARC in names_in(self.tree)


class Rod(Frozen):
    length: Real = Field(gt=0)
    stiffness: Annotated[Stiffness, BeforeValidator(_stiffness)] | None = None  # given, or derived from section + material
    intrinsic_strains: MaterialField = Field(default_factory=lambda: Field3(constant=(0.0, 0.0, 0.0)))
    energy: Energy | None = None
    section: SectionSpec | None = None
    material: MaterialSpec | None = None
    radius: Real | None = Field(None, gt=0, description="the rod's radius: self-intersection test and tube radius of the pictures")
    _taper_error: float = PrivateAttr(default=0.0)  # of a stiffness table derived from a tapered section
    _taper_layout: tuple | None = PrivateAttr(default=None)  # where its points lie (derived_stiffness)

    @model_validator(mode="after")
    def _stiffness_from_section(self, info: ValidationInfo):
        """Exactly one of ``stiffness`` or ``section`` + ``material``; the latter give K =
        (E I1, E I2, G J), which is what the rest of rodopt reads."""
        if self.stiffness is not None:
            if self.section is not None or self.material is not None:
                extra = "section" if self.section is not None else "material"
                raise BelowKey((extra,), "give either stiffness or section + material, not both")
            return self
        if self.section is None and self.material is None:
            raise BelowKey(("stiffness",), "required: give stiffness: [K1, K2, K3], or section: and material:")
        if self.material is None:
            raise BelowKey(("material",), "required with section: {youngs_modulus, shear_modulus or poissons_ratio}")
        if self.section is None:
            raise BelowKey(("section",), "required with material: {shape, and its dimensions}")
        held = (info.context or {}).get(TAPER_LAYOUT) if info is not None else None
        derived, error, layout = derived_stiffness(self.section, self.material, self.length, held)
        object.__setattr__(self, "stiffness", Stiffness(**derived))
        self._taper_error, self._taper_layout = error, layout
        return self

    @property
    def stiffness_table_error(self) -> float:
        """Largest relative error of a stiffness table derived from a tapered section against
        the exact E I(s), G J(s) between its points (0 otherwise)."""
        return self._taper_error

    @property
    def taper_layout(self) -> tuple | None:
        """Where the points of a stiffness table derived from a tapered section lie: per piece
        of the section's table, their relative positions (None otherwise). Built with it in
        the validation context (``TAPER_LAYOUT``), a scene puts its table's points there."""
        return self._taper_layout

    @property
    def isotropic(self) -> bool:
        """W unchanged by turning (w1, w2), and u^1 == u^2 == 0 everywhere (K1 == K2 and no
        coupling for a quadratic): the spin about d3 is a symmetry, m3 an integral (7.162 ff.).
        Equalities to the tolerance of rodopt.scene.supports.ISOTROPY_RTOL (u^1, u^2 exactly)."""
        uv = [self.intrinsic_strains.constant] if self.intrinsic_strains.constant is not None else self.intrinsic_strains.values
        if not all(v[0] == 0 and v[1] == 0 for v in uv):
            return False
        from .supports import ISOTROPY_RTOL, rod_anisotropy

        k = self.stiffness
        if self.energy is not None:
            from .energy import isotropic

            pts = np.unique(np.r_[0.0, self.length, k.breakpoints()])
            env = {"K1": None, "K2": None, "K3": None, "s": None, **self.energy.parameters}
            for s, d in zip(pts, k.sample(pts)):
                env.update(K1=d[0], K2=d[1], K3=d[2], s=s)
                if not isotropic(self.energy.tree, env, 1.0 / self.length, ISOTROPY_RTOL):
                    return False
            return True
        return rod_anisotropy(self) <= ISOTROPY_RTOL

    @property
    def uniform(self) -> bool:
        """Nothing depends on s: H is an integral (7.154)."""
        varies = self.energy is not None and self.energy.depends_on_s
        return self.stiffness.is_constant and self.intrinsic_strains.is_constant and not varies


MAX_ANGLE = 1e4
MAX_ELEMENTS = 5_000_000


# The keys that give a rotation's angle, with their unit's size in radians.
ANGLE_KEYS = {"angle": 1.0, "angle_deg": math.pi / 180, "turns": 2 * math.pi}
_UNIT_WORDS = {"angle": "radians", "angle_deg": "degrees", "turns": "turns"}
_FORMS = "'identity', {axis, angle}, {axis, angle_deg}, {axis, turns} or {quaternion}"


def _angle_value(key: str, v: Any) -> float:
    """The number under angle, angle_deg or turns; a string gets a message naming the unit."""
    try:
        return _real(v)
    except ValueError as e:
        if isinstance(v, str):
            import re

            m = re.match(r"\s*([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*(\S*)", v)
            n, word = (m.group(1), m.group(4).lower()) if m else (None, "")
            said = next((k for k, words in (("angle_deg", ("d", "°")), ("turns", ("t",)), ("angle", ("r",)))
                         if word.startswith(words)), None) if n else None
            if said and said != key:
                hint = f"for {_UNIT_WORDS[said]} write {said}: {n} instead of {key}"
            elif said:
                hint = f"write the number alone: {key}: {n}"
            else:
                hint = "write a number" + (" (for degrees use angle_deg, for turns turns)" if key == "angle" else "")
            raise BelowKey((key,), f"expected a number in {_UNIT_WORDS[key]}, got {_describe(v)}; {hint}") from None
        raise BelowKey((key,), str(e)) from None


def _rotation(v: Any):
    if v is None:
        return None
    if isinstance(v, str):
        if v.strip().lower() == "identity":
            return {"kind": "identity", "quaternion": quat.IDENTITY.tolist(), "rotation_vector": [0.0, 0.0, 0.0]}
        raise ValueError(f"expected {_FORMS}, got {_describe(v)}")
    if not isinstance(v, dict):
        raise ValueError(f"expected {_FORMS}, got {_describe(v)}")
    keys = set(v)
    if {"kind", "quaternion", "rotation_vector"} <= keys:
        return v  # already validated (a Rotation's own fields)
    unknown = sorted(keys - {"axis", "quaternion", *ANGLE_KEYS})
    if unknown:
        close = difflib.get_close_matches(unknown[0], ["axis", "quaternion", *ANGLE_KEYS], n=1)
        raise BelowKey((unknown[0],), "unknown key" + (f" (did you mean {close[0]!r}?)" if close else f": expected {_FORMS}"))
    angles = [k for k in ANGLE_KEYS if k in keys]
    if len(angles) > 1:
        raise BelowKey((angles[1],), f"give one of angle (radians), angle_deg or turns, not both {angles[0]} and {angles[1]}")
    if "quaternion" in keys:
        if keys != {"quaternion"}:
            other = sorted(keys - {"quaternion"})[0]
            raise BelowKey((other,), "does not go with quaternion: give {quaternion} alone, or {axis, angle}")
        try:
            q = np.array(_vector(4)(v["quaternion"]))
        except ValueError as e:
            raise BelowKey(("quaternion",), str(e)) from None
        scale = np.max(np.abs(q))
        if scale == 0 or np.linalg.norm(q / scale) * scale < 1e-12:
            raise BelowKey(("quaternion",), "must not be zero")
        q = q / scale
        q = q / np.linalg.norm(q)
        return {"kind": "quaternion", "quaternion": q.tolist(), "rotation_vector": quat.to_rotation_vector(q).tolist()}
    if "axis" not in keys:
        raise BelowKey(("axis",), f"required beside {angles[0]}" if angles else f"expected {_FORMS}")
    if not angles:
        raise BelowKey(("angle",), "required beside axis (radians; or angle_deg, or turns)")
    key = angles[0]
    try:
        axis = np.array(_vector(3)(v["axis"]))
    except ValueError as e:
        raise BelowKey(("axis",), str(e)) from None
    value = _angle_value(key, v[key])
    angle = value * ANGLE_KEYS[key]
    if np.linalg.norm(axis) == 0:
        raise BelowKey(("axis",), "must not be the zero vector")
    if abs(angle) > MAX_ANGLE:
        raise BelowKey((key,), f"{value:g} {_UNIT_WORDS[key]} is beyond the {MAX_ANGLE:g} rad (about 1600 turns) rodopt accepts")
    omega = axis / np.linalg.norm(axis) * angle
    return {"kind": "axis-angle", "quaternion": quat.from_rotation_vector(omega).tolist(), "rotation_vector": omega.tolist(),
            "unit": key, "value": value, "axis": (axis / np.linalg.norm(axis)).tolist()}


class Rotation(Frozen):
    """A clamped frame. ``quaternion`` is literal: angle a and a + 2 pi give q and -q.
    ``unit`` is the key the angle was given by (angle, angle_deg or turns), ``value`` the
    number as given and ``axis`` the unit axis (axis-angle rotations only)."""

    kind: Literal["identity", "axis-angle", "quaternion"]
    quaternion: Vec4
    rotation_vector: Vec3
    unit: Literal["angle", "angle_deg", "turns"] | None = None
    value: Real | None = None
    axis: Vec3 | None = None

    @property
    def angle(self) -> float:
        """The literal angle in radians (signed about ``axis``; |rotation vector| otherwise)."""
        if self.value is not None:
            return self.value * ANGLE_KEYS[self.unit]
        return float(np.linalg.norm(self.rotation_vector))


ClampSpec = Annotated[Rotation | None, BeforeValidator(_rotation)]


class End(Frozen):
    position: NullableVec3 | None = None
    rotation: ClampSpec = None
    force: Vec3 | None = None

    @property
    def held(self) -> tuple[bool, bool, bool]:
        """Which components of the end's position are held (x, y, z)."""
        p = self.position or (None, None, None)
        return tuple(x is not None for x in p)

    @property
    def clamped(self) -> bool:
        """True where the end's rotation is held (a clamp), False where it is moment-free."""
        return self.rotation is not None

    @property
    def dead_force(self) -> np.ndarray:
        """The dead force applied at the end, zeros where none is given, (3,)."""
        return np.zeros(3) if self.force is None else np.asarray(self.force, float)


class Ends(Frozen):
    start: End = Field(default_factory=End)
    end: End = Field(default_factory=End)


REFINE_UP_TO = 20_000  # default discretisation.max_elements: automatic refinement stops here


class Discretisation(Frozen):
    elements: Count = Field(200, ge=2, le=MAX_ELEMENTS)
    coarse_to_fine: Count | None = Field(None, ge=2, le=MAX_ELEMENTS, description="solve first on this many elements, then interpolate")
    grading: Real = Field(0.0, ge=0.0, lt=1.0, description="0 uniform; g makes end elements (1 - g) times the uniform size")
    accuracy: Real | None = Field(None, gt=0.0, lt=1.0, description=(
        "requested error of the answer, relative to L (positions), K0/L^2 (forces), K0/L (moments, energy), 1 (frames), "
        "K0 = min K (rodopt.scene.scales): rodopt picks the cheapest route (Hamiltonian polish, Richardson, a finer mesh) that meets it"))
    refine: StrictBool = Field(True, description="double the mesh where a solution is under-resolved or phase-slipped "
                               "(rodopt.variational.resolution), then on to the elements the error estimate needs "
                               "where it bounds nothing there (rodopt.answer); false: fail (exit 3) with the "
                               "elements needed")
    max_elements: Count | None = Field(None, ge=2, le=MAX_ELEMENTS, description="the largest mesh automatic refinement "
                                       f"may reach (default max({REFINE_UP_TO}, elements))")

    @property
    def refine_cap(self) -> int:
        """The most elements automatic refinement may reach: discretisation.max_elements where given,
        else the default cap, never fewer than the elements given."""
        return max(self.max_elements if self.max_elements is not None else REFINE_UP_TO, self.elements)


class Solver(Frozen):
    tol: Real | None = Field(None, gt=0, description="Ipopt tol; default max(1e-10, 1e-14 N)")
    max_iter: Count = Field(1000, ge=0)
    max_seconds: Real | None = Field(None, gt=0)
    print_level: Count = Field(0, ge=0, le=12)
    ipopt: dict[str, Real | Count | str] = Field(default_factory=dict)
    stability: StrictBool = Field(True, description="label every converged solution stable or unstable")
    method: Literal["ipopt", "newton"] = Field(
        "ipopt", description="newton: Newton on the first-order conditions from the guess (the nearest critical "
        "point, saddles included: Ipopt, a minimiser, walks away from them)")
    compiled: StrictBool = Field(False, description="generate C for the problem, compiled once per layout and cached on disk")
    model: Literal["auto", "planar", "spatial"] = Field(
        "auto", description="auto: the planar model (one angle per node) where the scene lies in a plane, else spatial")
    second_opinion: Literal["auto", "always", "never"] = Field(
        "auto", description="the conjugate-point test: auto runs it where the inertia label is near a zero "
        "eigenvalue, always runs it, never skips it")


class InitialGuess(Frozen):
    from_: str | None = Field(None, alias="from", description="result directory or solution.npz")
    mode: Count = Field(1, ge=1, le=8)
    bend_direction: Vec3 | None = None
    amplitude: Real | None = None


class Sweep(Frozen):
    """Continuation of one scalar of the scene (``rodopt sweep``); see rodopt.continuation."""

    param: str | None = Field(None, description="key path of the scalar, e.g. ends.end.position[2]")
    to: Real | None = None
    from_: Real | None = Field(None, alias="from", description="start value (default: the scene's)")
    steps: Count = Field(20, ge=1)
    max_step: Real | None = Field(None, gt=0)
    min_step: Real | None = Field(None, gt=0)
    method: Literal["natural", "arclength"] = "arclength"
    detect_bifurcations: StrictBool = True
    bifurcation_tol: Real = Field(1e-7, gt=0, lt=1, description="bisection tolerance, relative to |to - from|")
    switch_branch: StrictBool = False
    switch_direction: Literal[1, -1] = 1
    max_points: Count | None = Field(None, ge=1)
    response: str | None = Field(None, description="quantity on the diagram's vertical axis, e.g. force[2]")


REFERENCE_KINDS = ("bisshopp-drucker", "elastica", "natural-helix")
_REFERENCE_KEYS = {"bisshopp-drucker": {"alpha"}, "elastica": {"ends", "distance"}, "natural-helix": set()}


class Reference(Frozen):
    """A built-in closed form the scene is an instance of (rodopt.references): parameters
    are optional, and where given they must match the scene."""

    kind: Literal["bisshopp-drucker", "elastica", "natural-helix"]
    alpha: Real | None = Field(None, gt=0, description="bisshopp-drucker: P L^2/K")
    ends: Literal["clamped", "pinned"] | None = Field(None, description="elastica: clamped or pinned ends")
    distance: Real | None = Field(None, description="elastica: the end-to-end distance (along the clamps' d3 when clamped)")

    @model_validator(mode="after")
    def _check(self):
        given = {k for k in ("alpha", "ends", "distance") if getattr(self, k) is not None}
        extra = sorted(given - _REFERENCE_KEYS[self.kind])
        if extra:
            raise ValueError(f"{extra[0]}: does not apply to kind {self.kind!r}")
        if self.kind == "elastica" and self.ends is None:
            raise ValueError("ends: the elastica reference needs ends: clamped or ends: pinned")
        return self


def _segments(v: Any):
    if isinstance(v, str):
        if v.strip().lower() == "auto":
            return "auto"
        raise ValueError(f"expected 'auto' or a whole number >= 1, got {_describe(v)}")
    n = _count(v)
    if n < 1:
        raise ValueError(f"expected 'auto' or a whole number >= 1, got {n}")
    return n


class Hamiltonian(Frozen):
    """The Hamiltonian shooting cross-check (7.154-7.162), run after a converged variational solve."""

    enabled: StrictBool = True
    segments: Annotated[Literal["auto"] | int, BeforeValidator(_segments)] = Field(
        "auto", description="shooting segments: 1 is single shooting; 'auto' follows sinh(L sqrt(|n|/K))"
    )
    integrator: Literal["cvodes", "rk8"] = Field(
        "cvodes", description="cvodes (adaptive, rtol/atol) or rk8 (fixed-step order 8, exact discrete sensitivities)")
    steps: Annotated[Literal["auto"] | int, BeforeValidator(_segments)] = Field(
        "auto", description="rk8: steps per interval; 'auto' resolves the largest strain and boundary layer")
    compiled: StrictBool = Field(False, description="rk8: the flow as generated C, compiled once and cached")
    rtol: Real = Field(1e-14, gt=0, lt=1, description="CVODES relative tolerance (dimensionless states)")
    atol: Real = Field(1e-14, gt=0)
    tol: Real = Field(1e-10, gt=0, description="Newton tolerance on the scaled residual")
    max_newton_iterations: Count = Field(25, ge=0)
    agreement_factor: Real = Field(5.0, gt=0, description="verdict thresholds, in units of (lambda h)^2")


def _pixels(v: Any):
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ValueError(f"expected [width, height] in pixels, got {_describe(v)}")
    out = tuple(_count(x) for x in v)
    if not all(16 <= x <= 8192 for x in out):
        raise ValueError(f"expected pixel counts between 16 and 8192, got {list(out)}")
    return out


def _colour(v: Any):
    from .colours import to_hex

    try:
        return to_hex(v if isinstance(v, str) else tuple(v))
    except (ValueError, TypeError):
        raise ValueError(f"expected a colour name, '#rrggbb' or [r, g, b] in 0..1, got {_describe(v)}") from None


def _colormap(v: Any):
    if v is None:
        return None
    import difflib

    from .colours import colormaps

    if not isinstance(v, str) or v not in colormaps():
        close = difflib.get_close_matches(str(v), colormaps(), n=1)
        raise ValueError(f"unknown colormap {_describe(v)}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return v


View = Literal["iso", "xy", "xz", "yz"]
ColourField = Literal[
    "bending_moment", "twist", "twisting_moment", "curvature", "moment", "arc_length",
    "u1", "u2", "u3", "m1", "m2", "m3", "none",
]  # fmt: skip


class Render(Frozen):
    """Pictures of the solved rod (rodopt.render); every key optional."""

    enabled: StrictBool = True
    size: Annotated[tuple[int, int], BeforeValidator(_pixels)] = (800, 600)  # width, height of each view
    views: tuple[View, ...] = ("iso", "xy", "xz", "yz")
    panel: StrictBool = True  # the views side by side in one more image
    field: ColourField = "bending_moment"  # what colours the tube
    colormap: Annotated[str | None, BeforeValidator(_colormap)] = None  # default: viridis, or coolwarm for signed fields
    background: Annotated[str, BeforeValidator(_colour)] = "#ffffff"
    amplify: Real | Literal["auto"] = Field(1.0, description="factor on the difference of two overlaid shapes")
    exaggerate: Real | Literal["auto"] = Field(1.0, description="factor on the displacement from the axis, or 'auto'")
    radius: Real | None = Field(None, gt=0, description="tube radius in length units (default: rod.radius, else "
                                "from the drawing's size and the rod's smallest feature)")

    @field_validator("views")
    @classmethod
    def _views(cls, v):
        if not v:
            raise ValueError("expected at least one of iso, xy, xz, yz")
        if len(set(v)) != len(v):
            raise ValueError(f"each view at most once, got {list(v)}")
        return v

    @field_validator("amplify", "exaggerate", mode="before")
    @classmethod
    def _amplify(cls, v):
        if v == "auto":
            return v
        if not _real(v) > 0:
            raise ValueError(f"expected a positive number or 'auto', got {v}")
        return v


# The loads' models are built from the pieces above (a late import keeps them in their own module).
from .loads import Loads  # noqa: E402


_DERIVED = ("_supports", "_loads", "_planar")  # Scene's caches of what its fields give


class Scene(Frozen):
    name: str = "scene"
    rod: Rod
    ends: Ends
    loads: Loads = Field(default_factory=Loads)
    discretisation: Discretisation = Field(default_factory=Discretisation)
    solver: Solver = Field(default_factory=Solver)
    initial_guess: InitialGuess = Field(default_factory=InitialGuess)
    reference: Reference | None = None
    hamiltonian: Hamiltonian = Field(default_factory=Hamiltonian)
    render: Render = Field(default_factory=Render)
    sweep: Sweep | None = None

    _raw: dict = PrivateAttr(default_factory=dict)
    _supports: Any = PrivateAttr(default=None)  # rodopt.scene.supports.supports_of's answer
    _loads: Any = PrivateAttr(default=None)  # rodopt.scene.loads.load_model's answer
    _planar: Any = PrivateAttr(default=None)  # rodopt.planar.solve's set-up from the default start

    # What is worked out from the fields and kept (the three caches above) is not carried by a
    # copy: pydantic's model_copy(update=...) copies, then changes fields, and the copy would
    # take the supports, loads, mesh and start of the scene it was copied from.
    def __copy__(self) -> "Scene":
        return super().__copy__()._underived()

    def __deepcopy__(self, memo: dict | None = None) -> "Scene":
        return super().__deepcopy__(memo)._underived()

    def _underived(self) -> "Scene":
        for name in _DERIVED:
            setattr(self, name, None)
        return self

    @property
    def raw(self) -> dict:
        """The mapping this scene was validated from (a copy), in the input schema."""
        import copy

        return copy.deepcopy(self._raw)

    def __repr__(self) -> str:
        from ..reprs import scene

        return scene(self)

    def __str__(self) -> str:
        return repr(self)

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython: the same few lines
        printer.text(repr(self))

    def with_elements(self, n: int) -> "Scene":
        """The same scene on another mesh (a new object; this one is unchanged)."""
        return self.replace("discretisation.elements", int(n))

    def replace(self, path: str, value: Any) -> "Scene":
        """A new, revalidated scene with the value at a dotted path ('ends.end.force[0]') replaced."""
        from .paths import replace_path

        return replace_path(self, path, value)
