"""The engineering summary in a few lines of the command line's output (rodopt run)."""

from __future__ import annotations

import math

import numpy as np


def _g(x, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_g(v, digits) for v in x) + "]"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k}: {_g(v, digits)}" for k, v in x.items()) + "}"
    if isinstance(x, (float, np.floating)):
        x = float(x) + 0.0  # no "-0"
        return f"{x:.{digits}g}" if math.isfinite(x) else str(x)
    return str(x)


def _at(item: dict) -> str:
    return f"{_g(item['value'])} at s = {_g(item['s'])}"


def engineering_lines(summary: dict | None) -> list[str]:
    """One line per item of result.json's ``summary``; items added later without a line
    here are printed as they are."""
    if not summary:
        return []
    lines = []
    known = {"units", "not_applicable"}
    if "tip_displacement" in summary:
        d = summary["tip_displacement"]
        lines.append(f"  tip displacement ({d['tip']}) {_g(d['value'])}, |d| = {_g(d['magnitude'])}, "
                     "from the unstressed shape placed at the clamp")
    if "tip_rotation" in summary:
        t = summary["tip_rotation"]
        about = f" about {_g(t['axis'])}" if t.get("axis") is not None else ""
        lines.append(f"  tip rotation {_g(t['angle_deg'])} deg ({_g(t['angle'])} rad){about}")
    if "twist_angle" in summary:
        t = summary["twist_angle"]
        lines.append(f"  twist ∫u3 ds = {_g(t['angle'])} rad = {_g(t['angle_deg'])} deg = {_g(t['turns'])} turns"
                     + (f" (elastic part {_g(t['elastic'])} rad)" if abs(t["elastic"] - t["angle"]) > 1e-12 * max(1, abs(t["angle"])) else ""))
        if t.get("note"):
            lines.append(f"    note: {t['note']}")
    if "max_bending_moment" in summary or "max_twisting_moment" in summary:
        parts = [f"{name} {_at(summary[key])}" for key, name in (("max_bending_moment", "max bending moment"),
                                                                 ("max_twisting_moment", "max twisting moment"))
                 if key in summary]
        lines.append("  " + "; ".join(parts))
    for name, r in (summary.get("reactions") or {}).items():
        lines.append(f"  reaction at the {name} ({r['holds']}): force {_g(r['force'])}, moment {_g(r['moment'])}")
    if "stresses" in summary:
        st = summary["stresses"]
        lines.append(f"  stresses: bending {_at(st['max_bending_stress'])}; axial {_at(st['max_axial_stress'])}; "
                     f"normal (both) {_at(st['max_normal_stress'])}; torsional shear {_at(st['max_shear_stress'])}")
    if "link_twist_writhe" in summary:
        k = summary["link_twist_writhe"]
        lines.append(f"  Lk = Tw + Wr = {_g(k['twist'])} + {_g(k['writhe'])} = {_g(k['link'])}; expected "
                     f"{_g(k['link_expected'])} ({k['link_expected_from']}), defect {_g(k['defect'], 3)}")
        lines.append(f"    closure: {k['closure']}")
    contact = summary.get("self_intersection") or {}
    if contact.get("warning"):
        lines.insert(0, f"  WARNING: {contact['warning']}")
    elif contact.get("min_distance") is not None:
        lines.append(f"  closest approach of two parts of the rod: {_g(contact['min_distance'])} between s = "
                     f"{_g(contact['s1'])} and {_g(contact['s2'])}")
    known |= {"tip_displacement", "tip_rotation", "twist_angle", "max_bending_moment", "max_twisting_moment",
              "reactions", "stresses", "link_twist_writhe", "self_intersection"}
    for key, value in summary.items():
        if key not in known:
            lines.append(f"  {key.replace('_', ' ')}: {_g(value)}")
    for key, why in (summary.get("not_applicable") or {}).items():
        lines.append(f"  {key.replace('_', ' ')}: does not apply ({why})")
    return lines
