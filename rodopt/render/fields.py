"""The scalar fields a rod can be coloured by, from the node values of an equilibrium."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# name: (label, node values from (s, u, m), signed, unit kind). Labels are short: they title
# the colour bar. bending_moment is sqrt(m1^2 + m2^2), curvature sqrt(u1^2 + u2^2).
FIELDS = {
    "bending_moment": ("bending moment", lambda s, u, m: np.hypot(m[:, 0], m[:, 1]), False, "moment"),
    "twist": ("twist u3", lambda s, u, m: u[:, 2], True, "strain"),
    "twisting_moment": ("twisting moment m3", lambda s, u, m: m[:, 2], True, "moment"),
    "curvature": ("curvature", lambda s, u, m: np.hypot(u[:, 0], u[:, 1]), False, "strain"),
    "moment": ("moment magnitude", lambda s, u, m: np.linalg.norm(m, axis=1), False, "moment"),
    "arc_length": ("arc length s", lambda s, u, m: s, False, "length"),
    **{f"u{i + 1}": (f"strain u{i + 1}", (lambda i: lambda s, u, m: u[:, i])(i), True, "strain") for i in range(3)},
    **{f"m{i + 1}": (f"moment m{i + 1}", (lambda i: lambda s, u, m: m[:, i])(i), True, "moment") for i in range(3)},
}

# Below this share of the field's natural unit (1/L, K/L or L), a spread is round-off: an
# isotropic rod's u3 is constant (m3 is an integral, 7.162) and must not be painted as varying.
FLAT = 1e-6


@dataclass(frozen=True)
class ColourField:
    """A field along the rod for the tube's colours: its name and label, the values at the
    nodes, whether it has a sign (a diverging map), and its natural unit (1/L, K/L or L)."""
    name: str
    label: str
    values: np.ndarray  # at the nodes
    signed: bool
    unit: float  # 1/L, K/L or L: the natural size of this field


@dataclass(frozen=True)
class Limits:
    """The colour range of one or several pictures; ``constant`` where the field does not vary
    beyond round-off (drawn in one colour, its value stated)."""
    low: float
    high: float
    constant: bool  # no spread beyond round-off: painted in one colour, its value stated


def colour_field(name: str, s: np.ndarray, u: np.ndarray, m: np.ndarray, *, stiffness: float) -> ColourField | None:
    """The field ``name`` (one of FIELDS, or 'none' for a plain tube) at the nodes."""
    if name == "none":
        return None
    label, values, signed, kind = FIELDS[name]
    L = float(s[-1] - s[0]) or 1.0
    unit = {"strain": 1.0 / L, "moment": stiffness / L, "length": L}[kind]
    return ColourField(name, label, np.asarray(values(s, u, m), float), signed, unit)


def limits(fields: list[ColourField]) -> Limits:
    """Colour limits shared by several pictures (the frames of an animation)."""
    v = np.concatenate([f.values for f in fields])
    unit = max(f.unit for f in fields)
    lo, hi = (0.0 if abs(x) <= FLAT * unit else float(x) for x in (v.min(), v.max()))  # no "4.6e-15" ends
    if hi - lo <= FLAT * max(unit, np.abs(v).max()):
        mid = 0.5 * (lo + hi)
        return Limits(mid, mid, True)
    if fields[0].signed and lo < 0 < hi:
        top = max(-lo, hi)  # a diverging map centred on zero
        return Limits(-top, top, False)
    return Limits(lo, hi, False)


UNSIGNED_COLORMAP, SIGNED_COLORMAP = "viridis", "coolwarm"  # kept in the colour table (scripts/make_colour_table.py)


def colormap(field: ColourField, chosen: str | None) -> str:
    """The colormap asked for, else coolwarm for a signed field and viridis otherwise."""
    if chosen:
        return chosen
    return SIGNED_COLORMAP if field.signed else UNSIGNED_COLORMAP
