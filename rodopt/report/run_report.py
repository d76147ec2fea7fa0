"""The report of one run: the variational solution, its Hamiltonian cross-check, the verdict."""

from __future__ import annotations

import base64
import logging

import numpy as np

from . import plots, sensitivity_section, stability_section, summary_section
from .data import Run, along_s
from .document import Document, energy_text, fmt

log = logging.getLogger("rodopt.report")


def verdict(run: Run) -> tuple[str, str]:
    """(level, plain sentence) for the top of the report: the status and the answer first."""
    res = run.result
    v = res.get("variational", {})
    comp = res.get("comparison", {}) or {}
    agreement = comp.get("agreement", {}) or {}
    word = agreement.get("verdict", "not run")
    answer = res.get("answer") or {}
    N = v.get("elements")
    if v.get("converged") is False or res.get("status") == "failed":
        return "bad", f"NOT CONVERGED: the variational solve stopped with {v.get('status')} ({v.get('message', '')}). There is no answer."
    route = (answer.get("route") or {}).get("text", answer.get("source", "variational solution"))
    if res.get("status") == "unconfirmed":
        return "bad", (f"UNCONFIRMED: {res.get('message') or answer.get('reason', '')}. The numbers below are the "
                       f"{route}; no independent check backs them.")
    head = f"The answer is the {route}"
    if word == "agree":
        t = agreement.get("thresholds", {})
        return "good", (f"{head}. The variational solution converged ({v.get('status')}, {N} elements), and the "
                        f"Hamiltonian shooting, an independent solution of the same equations, agrees within the expected "
                        f"discretisation error: positions differ by at most {fmt(comp.get('max_position_difference'), 3)} "
                        f"(allowed {fmt(t.get('position'), 3)}), frames by {fmt(comp.get('max_rotation_difference'), 3)} rad "
                        f"(allowed {fmt(t.get('rotation'), 3)}), the force by {fmt(comp.get('force_difference'), 3)} "
                        f"(allowed {fmt(t.get('force'), 3)}).")
    if word == "cross-check failed":
        return "warn", (f"{head}: the Hamiltonian cross-check FAILED ({agreement.get('reason', '')}); the answer rests on "
                        f"the meshes' own convergence ({answer.get('reason', '')}).")
    return "warn", f"{head}; no Hamiltonian cross-check was run ({agreement.get('reason', 'disabled')}): {answer.get('reason', '')}."


def _answer(doc: Document, run: Run) -> None:
    """The lead: the answer's numbers with their error bars."""
    a = run.result.get("answer")
    if not a:
        return
    doc.heading("Answer")
    e = a.get("error_estimate") or {}
    t = a.get("targets") or {}
    rows = []
    for key, label in [("force", "force n"), ("start_moment", "start moment m(0)"), ("end_moment", "end moment m(L)"),
                       ("end_position", "end position r(L)"), ("end_quaternion", "end quaternion q(L)"),
                       ("energy", "elastic energy")]:
        row = [label, fmt(a.get(key), 12), fmt(e.get(key), 2) if e else "none"]
        if t:
            row.append(fmt(t.get(key), 2))
        rows.append(row)
    doc.table(["quantity", "value", "error estimate (scene units; q(L): radians)"] + (["target"] if t else []), rows)
    doc.text(f"Source: {a.get('source')} ({(a.get('route') or {}).get('text', '')}). Error estimate: {a.get('error_basis')}. "
             f"{'Confirmed' if a.get('confirmed') else 'Not confirmed'}: {a.get('reason')}.")


def _vector_rows(v: dict, h: dict) -> list[list]:
    rows = []
    for key, label in [("force", "force n"), ("end_force", "force n(L)"), ("start_moment", "start moment m(0)"), ("end_moment", "end moment m(L)"),
                       ("start_position", "start position r(0)"), ("end_position", "end position r(L)"),
                       ("end_quaternion", "end quaternion q(L)"), ("energy", "elastic energy"),
                       ("total_energy", "total energy (with loads)")]:
        a, b = v.get(key), h.get(key)
        diff = None
        if a is not None and b is not None:
            diff = float(np.linalg.norm(np.subtract(a, b)))
        rows.append([label, fmt(a, 10), fmt(b, 10), fmt(diff, 3)])
    return rows


def _scene_text(run: Run) -> str:
    from ruamel.yaml import YAML
    import io

    buf = io.StringIO()
    yaml = YAML()
    yaml.default_flow_style = None
    yaml.dump(run.result.get("scene_input", {}), buf)
    return buf.getvalue()


def figure_calls(run: Run) -> list[tuple]:
    """The plots of the report's figures, in order, not yet drawn: ("heading", text) and
    ("figure", caption, name of the function in ``plots``, its arguments)."""
    curves = [(lbl, eq) for lbl, eq in (("variational", run.variational), ("hamiltonian", run.hamiltonian)) if eq is not None]
    if not curves:
        return []
    out: list[tuple] = [("heading", "Both solutions")]
    out.append(("figure", "Centre line r(s) in three projections; dots mark the ends.", "shape", ([(l, e.r) for l, e in curves],)))
    out.append(("figure", "Strains u_i(s) (body components).", "components", ([(l, e.s, e.u) for l, e in curves], "u")))
    out.append(("figure", "Body moments m_i(s) = m.d_i.", "components", ([(l, e.s, e.m) for l, e in curves], "m")))
    if any(np.ptp(e.n_along, axis=0).max() > 0 for _, e in curves):
        out.append(("figure", "Force n(s), fixed-frame components 1-3 = x, y, z: n' = -f and a jump -P at each point load "
                    "(loads along the rod).", "components", ([(l, e.s, e.n_along) for l, e in curves], "n")))
    extra = along_s(run)
    if "differences" in extra:
        d = extra["differences"]
        out.append(("heading", "Differences along s"))
        out.append(("figure", "|r_var - r_ham| and the angle between the two frames (log scale).", "log_lines",
                    ([("position |Δr|", d["s"], d["position"]), ("frame angle [rad]", d["s"], d["rotation"]),
                      ("moment |Δm|", d["s"], d["moment"]), ("strain |Δu|", d["s"], d["strain"])], "variational − Hamiltonian")))
    series = []
    for label in ("variational", "hamiltonian"):
        if f"balance_{label}" in extra:
            s, body, s_fixed, fixed = extra[f"balance_{label}"]
            series += [(f"{label}: body (7.145-7.147)", s, body), (f"{label}: fixed (7.127-7.128)", s_fixed, fixed)]
    if series:
        out.append(("heading", "Balance residuals and integrals"))
        out.append(("figure", "Moment balance residuals along s, measured on each solution's samples (variational: centred "
                    "differences, O(h²); Hamiltonian: body form by centred differences, O(h²), fixed form integrated "
                    "between samples, exact up to the integrator).", "log_lines", (series, "moment balance residual")))
    for label in ("variational", "hamiltonian"):
        drift = extra.get(f"drift_{label}")
        if drift:
            s = (run.variational if label == "variational" else run.hamiltonian).s
            out.append(("figure", f"Drift |I(s) − I(0)| of the integrals (7.160-7.162) along the {label} solution.", "log_lines",
                        ([(k, s, v) for k, v in drift.items() if v is not None], f"integral drift ({label})")))
    return out


def draw(calls: list[tuple]) -> list[tuple]:
    """The figure calls drawn here: each ("figure", caption, name, args) becomes ("figure",
    caption, base64 PNG)."""
    return [(c[0], c[1], getattr(plots, c[2])(*c[3])) if c[0] == "figure" else c for c in calls]


def _figures(doc: Document, run: Run, drawn: list[tuple] | None = None) -> None:
    """The figures section; ``drawn``: its entries already drawn (rodopt.report.ahead), else drawn now."""
    for entry in drawn if drawn is not None else draw(figure_calls(run)):
        if entry[0] == "heading":
            doc.heading(entry[1])
        else:
            doc.figure(entry[1], entry[2])


def _pictures(doc: Document, run: Run) -> None:
    names = run.pictures
    if not names:
        return
    doc.heading("Pictures")
    for name in names:
        path = run.directory / name
        if path.suffix.lower() != ".png" or not path.is_file():
            doc.text(f"{name}: listed in result.json but not a PNG file in {run.directory}")
            continue
        doc.figure(name, base64.b64encode(path.read_bytes()).decode("ascii"))


def _study(doc: Document, run: Run) -> None:
    """The convergence study saved with the run (rodopt run --study), if any."""
    from .study_report import STUDY_DIR, add_study_section

    add_study_section(doc, run.directory / STUDY_DIR)


def build(run: Run, *, figures: bool = True, drawn: list[tuple] | None = None) -> Document:
    """The report of one run as a Document: the verdict at the top, both solutions side by side,
    stability, solvers, checks (7.127-7.128, 7.145-7.147, 7.160-7.162), figures, pictures, a
    study when saved, and the scene. ``drawn``: the figures already drawn (see ``_figures``)."""
    res = run.result
    v = res.get("variational", {})
    h = res.get("hamiltonian", {}) if isinstance(res.get("hamiltonian"), dict) else {}
    c = res.get("comparison", {}) or {}
    doc = Document(f"rodopt report: {run.name}")
    doc.banner(*verdict(run))
    _answer(doc, run)
    contact = (res.get("summary") or {}).get("self_intersection") or {}
    if contact.get("warning"):
        doc.banner("warn", contact["warning"][0].upper() + contact["warning"][1:] + ".")
    if energy_text(res.get("constitutive")):
        doc.text(energy_text(res.get("constitutive")))
    if run.scene is not None:
        from ..scene.angles import angle_notes

        for note in angle_notes(run.scene):
            doc.banner("warn", f"Note: {note}.")
    summary_section.add(doc, res)
    if figures:
        _pictures(doc, run)
    doc.heading("Results side by side")
    doc.table(["quantity", "variational", "hamiltonian", "|difference|"], _vector_rows(v, h))
    if "max_position_difference" in c:
        t = (c.get("agreement") or {}).get("thresholds", {})
        doc.table(["comparison", "value", "threshold"], [
            ["max over s of |r_var − r_ham|", fmt(c["max_position_difference"], 4), fmt(t.get("position"), 3)],
            ["max over s of the frame angle [rad]", fmt(c["max_rotation_difference"], 4), fmt(t.get("rotation"), 3)],
            ["|n_var − n_ham|", fmt(c["force_difference"], 4), fmt(t.get("force"), 3)],
            ["max over s of |m_var − m_ham|", fmt(c.get("max_moment_difference"), 4), "—"],
        ])
        doc.text(f"Thresholds: {t.get('basis', '—')}.")
    stability_section.add(doc, v)
    sensitivity_section.add(doc, res.get("sensitivities"))
    doc.heading("Solvers")
    doc.table(["", "variational (Ipopt)", "hamiltonian (shooting)"], [
        ["status", fmt(v.get("status")), fmt(h.get("status"))],
        ["message", fmt(v.get("message")), fmt(h.get("message"))],
        ["discretisation", f"{v.get('elements')} elements, order {v.get('order', 2)}",
         f"{h.get('shooting', '—')} shooting, {h.get('segments', '—')} segments, CVODES rtol {fmt((h.get('integrator') or {}).get('rtol'))}"],
        ["iterations", fmt(v.get("iterations")), fmt(h.get("iterations"))],
        ["residual", fmt(v.get("residuals")), f"{fmt(h.get('residual'), 3)} (scaled)"],
        ["seconds", f"{fmt(v.get('seconds'), 3)} (build {fmt(v.get('build_seconds'), 3)}, solve {fmt(v.get('solve_seconds'), 3)})",
         f"{fmt(h.get('seconds'), 3)} (build {fmt(h.get('build_seconds'), 3)})"],
        ["gauges / symmetries", fmt([g.get("symmetry") for g in v.get("gauges", [])]), fmt(h.get("symmetries"))],
    ])
    if h.get("gauge"):
        doc.text(f"Gauge of the conjugate ν: {h['gauge']}.")
    _checks(doc, c)
    if figures:
        _figures(doc, run, drawn)
    else:
        doc.text("Figures not drawn (rodopt run --no-render draws nothing); `rodopt report DIR` rebuilds this "
                 "report with them.")
    _study(doc, run)
    doc.heading("Scene")
    for note in v.get("notes", []):
        doc.text(note)
    doc.preformatted(_scene_text(run))
    doc.text(f"Written by rodopt {res.get('rodopt_version', '?')} from result.json, solution.npz and hamiltonian.npz.")
    for note in run.notes:
        doc.text(note)
    return doc


def _checks(doc: Document, c: dict) -> None:
    if not c.get("balance_residual"):
        return
    doc.heading("Checks")
    br, fr = c.get("balance_residual", {}), c.get("fixed_frame_balance_residual", {})
    doc.table(["largest residual", "variational", "hamiltonian"], [
        ["moment balance, body (7.145-7.147)", fmt(br.get("variational"), 3), fmt(br.get("hamiltonian"), 3)],
        ["moment balance, fixed frame (7.127-7.128)", fmt(fr.get("variational"), 3), fmt(fr.get("hamiltonian"), 3)],
    ] + [[f"constraint {k}", fmt(((c.get("constraints") or {}).get("variational") or {}).get(k), 3),
          fmt(((c.get("constraints") or {}).get("hamiltonian") or {}).get(k), 3)]
         for k in ("unit_norm", "tangent", "q_dot_q_prime")])
    rows = []
    for name, d in (c.get("integrals_drift_by_solution") or {}).items():
        if d is None:
            rows.append([name, "does not apply", "does not apply"])
        else:
            rows.append([name, fmt(d.get("variational"), 3), fmt(d.get("hamiltonian"), 3)])
    doc.table(["integral drift max|I(s) − I(0)|", "variational", "hamiltonian"], rows)
    if c.get("integrals_under_loads"):
        doc.text(f"With {c['integrals_under_loads']}.")
