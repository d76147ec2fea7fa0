"""The stability of a run in the report: the verdict in plain words, the numbers behind it,
and the conjugate-point second opinion (issue 6)."""

from __future__ import annotations

from .document import Document, fmt


def plain_words(st: dict) -> str:
    """The stability label (result.json's variational.stability) in one plain sentence."""
    k = st.get("negative_eigenvalues", 0)
    if st.get("stable"):
        text = "Stable: the second variation of the energy is positive on every admissible perturbation."
    else:
        text = (f"Unstable: {k} independent perturbation{'s' if k != 1 else ''} lower{'s' if k == 1 else ''} the energy "
                f"(Morse index {k}); this equilibrium would not be seen in a laboratory.")
    modes = st.get("zero_modes") or []
    if modes:
        names = ", ".join(m.get("symmetry", "?") for m in modes)
        text += f" Symmetry zero mode{'s' if len(modes) > 1 else ''} ({names}) are neutral, not instability, and not counted."
    return text


def add(doc: Document, variational: dict) -> None:
    """The stability section of a run's report: the label, the lowest eigenvalues, the symmetry
    zero modes, and the conjugate-point test's second opinion."""
    st = variational.get("stability")
    if not st:
        return
    doc.heading("Stability")
    doc.banner("good" if st.get("stable") else "bad", plain_words(st))
    rows = [
        ["negative eigenvalues (Morse index)", fmt(st.get("negative_eigenvalues"))],
        ["lowest eigenvalues [stiffness/length²]", fmt(st.get("smallest_eigenvalues"), 6)],
        ["zero tolerance", fmt(st.get("zero_tolerance"), 3)],
        ["seconds", fmt(st.get("seconds"), 3)],
    ]
    for m in st.get("zero_modes") or []:
        rows.append([f"zero mode: {m.get('symmetry')}", f"Rayleigh quotient {fmt(m.get('eigenvalue'), 3)}, "
                                                         f"residual {fmt(m.get('residual'), 3)}"])
    c = st.get("conjugate_points")
    if c:
        if c.get("applies"):
            pts = ", ".join(f"s = {fmt(p['s'], 6)}" + (f" (x{p['multiplicity']})" if p["multiplicity"] > 1 else "")
                            for p in c.get("conjugate_points", [])) or "none"
            verdict = "agrees with the inertia" if c.get("agrees") else "DISAGREES with the inertia"
            rows.append(["conjugate points in (0, L)", f"{c.get('count')}: {pts}; {verdict}"])
            rows.append(["Jacobi fields", f"{c.get('along', '')}; closure {fmt(c.get('closure'), 3)}"])
        elif c.get("skipped"):
            rows.append(["conjugate-point test", c.get("reason")])
        else:
            rows.append(["conjugate-point test", f"does not apply: {c.get('reason')}"])
    doc.table(["", "value"], rows)
    doc.text(f"Method: {st.get('method', '—')}. Units: {st.get('units', '—')}.")
    for note in st.get("notes") or []:
        doc.text(note)
