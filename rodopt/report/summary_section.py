"""The engineering summary at the top of a run's report: what the rod does, in a table."""

from __future__ import annotations

from .document import Document, fmt

_LABELS = {
    "tip_displacement": "tip displacement",
    "tip_rotation": "tip rotation",
    "twist_angle": "twist ∫u3 ds",
    "max_bending_moment": "largest bending moment √(m1² + m2²)",
    "max_twisting_moment": "largest twisting moment |m3|",
    "link_twist_writhe": "link = twist + writhe",
}


def _rows(summary: dict) -> list[list]:
    rows = []
    for key, item in summary.items():
        if key in ("units", "not_applicable"):
            continue
        if key == "tip_displacement":
            rows.append([_LABELS[key], f"{fmt(item['value'])} (|d| = {fmt(item['magnitude'])}) at the {item['tip']}, "
                                       f"from {item['reference']}"])
        elif key == "tip_rotation":
            about = f" about {fmt(item['axis'])}" if item.get("axis") is not None else ""
            rows.append([_LABELS[key], f"{fmt(item['angle_deg'])} deg = {fmt(item['angle'])} rad{about}"])
        elif key == "twist_angle":
            rows.append([_LABELS[key], f"{fmt(item['angle'])} rad = {fmt(item['angle_deg'])} deg = "
                                       f"{fmt(item['turns'])} turns (elastic part {fmt(item['elastic'])} rad)"
                                       + (f"; {item['note']}" if item.get("note") else "")])
        elif key in ("max_bending_moment", "max_twisting_moment"):
            rows.append([_LABELS[key], f"{fmt(item['value'])} at s = {fmt(item['s'])}"])
        elif key == "reactions":
            for name, r in item.items():
                rows.append([f"reaction at the {name} ({r['holds']})", f"force {fmt(r['force'])}, moment {fmt(r['moment'])}"])
        elif key == "stresses":
            for name, st in item.items():
                if isinstance(st, dict):
                    rows.append([name.replace("_", " "), f"{fmt(st['value'])} at s = {fmt(st['s'])}"])
        elif key == "link_twist_writhe":
            rows.append([_LABELS[key], f"{fmt(item['link'])} = {fmt(item['twist'])} + {fmt(item['writhe'])}; expected "
                                       f"{fmt(item['link_expected'])} ({item['link_expected_from']}), defect "
                                       f"{fmt(item['defect'], 3)}; {item['closure']}"])
        elif key == "self_intersection":
            if item.get("min_distance") is None:
                text = "the rod never turns back towards itself"
            else:
                text = (f"{fmt(item['min_distance'])} between s = {fmt(item['s1'])} and s = {fmt(item['s2'])}"
                        + (f" (radius {fmt(item['radius'])} from {item['radius_from']})" if item.get("radius") else ""))
            if item.get("intersects"):
                text += ": THE ROD PASSES THROUGH ITSELF (rodopt does not model contact)"
            rows.append(["closest approach of two parts", text])
        else:  # an item without its own wording
            rows.append([key.replace("_", " "), fmt(item)])
    for key, why in (summary.get("not_applicable") or {}).items():
        rows.append([_LABELS.get(key, key.replace("_", " ")), f"does not apply: {why}"])
    return rows


def add(doc: Document, result: dict) -> None:
    """The engineering summary at the top of a run's report (a table), with the section and
    stiffness used."""
    summary = result.get("summary")
    if not summary:
        return
    doc.heading("Engineering summary")
    doc.table(["", "value"], _rows(summary))
    notes = []
    if "stresses" in summary:
        notes.append(f"Stresses: {summary['stresses'].get('basis', '')}.")
    rod = result.get("rod") or {}
    if "section" in rod:
        sec = rod["section"]
        K = rod.get("stiffness")
        K_text = (fmt(K) if not isinstance(K, dict) else
                  f"a table of {len(K['s'])} points in s, from {fmt(K['values'][0])} to {fmt(K['values'][-1])} "
                  f"(within {fmt(rod.get('stiffness_table_error'), 2)} of the taper's exact E I, G J)")
        notes.append(f"Section: {sec.get('shape')}" + "".join(f"; {k} {_span(sec.get(k))}" for k in ("area", "I1", "I2", "J"))
                     + f" (I1 about d1, I2 about d2); stiffness K = [E I1, E I2, G J] = {K_text}.")
    notes.append(f"Units: {summary.get('units', '')}.")
    for n in notes:
        doc.text(n)


def _span(v) -> str:
    if isinstance(v, list) and v:
        return fmt(v[0]) if min(v) == max(v) else f"{fmt(v[0])} at s = 0 to {fmt(v[-1])} at s = L"
    return fmt(v)
