"""Exit status 5 and the lead of the summary and the report: a converged solve whose answer
no independent check backs says so first, with why and what to do."""

import json
import math

from conftest import cantilever
from ruamel.yaml import YAML

from rodopt.cli import main



def twisted(elements, **discretisation):
    """Issue 10 case 1: a straight rod under unit tension, its end clamp turned three literal
    turns (m3 = K3 6 pi / L = 18.85 exactly)."""
    return {"name": "three-turns", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"force": [0, 0, 1.0], "rotation": {"axis": [0, 0, 1], "angle": 6 * math.pi}}},
            "discretisation": {"elements": elements, **discretisation}, "solver": {"stability": False}}


def _run(tmp_path, mapping, capsys):
    path = tmp_path / "scene.yaml"
    with open(path, "w") as f:
        YAML().dump(mapping, f)
    code = main(["run", "--no-render", "--overwrite", str(path), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out.splitlines()
    return code, out, json.loads((tmp_path / "out" / "result.json").read_text())


def test_case_1_is_refined_until_its_error_is_estimated_and_then_agrees(tmp_path, capsys):
    """5 elements (216 deg each): the solve's resolution guard refines 5 -> 10 -> 20 (54 deg
    each, no aliasing); there lambda h = 0.81 and 5 (lambda h)^2 = 3.3 of each measure bounds
    nothing (m3 = 16.18 against 18.85), so the answer is refined again, to 80, where the
    cross-check agrees and the answer is the exact twisting moment within its error bar."""
    code, out, d = _run(tmp_path, twisted(5), capsys)
    assert code == 0 and d["status"] == "converged" and d["cross_check"] == "agree", out[0]
    assert d["variational"]["elements"] == 80
    assert any(line.startswith("  warning: refined from 20 to 80 elements (the error estimate bounded nothing)")
               for line in out)
    a = d["answer"]
    assert a["source"] == "hamiltonian"
    assert 0 < a["error_estimate"]["start_moment"] < 1e-6
    assert abs(a["start_moment"][2] - 6 * math.pi) <= a["error_estimate"]["start_moment"]


def test_under_resolved_exits_5_and_says_why_first(tmp_path, capsys):
    """24 elements, 45 deg each: no element aliases, so the solve's guard passes and the mesh
    the user chose is kept, but lambda h = 0.785 and m3 = 16.97 against 18.85 (10 %): never
    agree. Unconfirmed, exit 5, the numbers written, why and what to do first."""
    code, out, d = _run(tmp_path, twisted(24), capsys)
    assert code == 5
    assert d["status"] == "unconfirmed" and d["cross_check"] == "under-resolved"
    assert out[0].startswith("three-turns: UNCONFIRMED (exit 5): under-resolved: lambda h = 0.785")
    assert "refine to discretisation.elements >= 96" in out[0]
    assert d["answer"]["error_estimate"] is None and d["answer"]["confirmed"] is False
    assert d["variational"]["elements"] == 24
    assert abs(d["answer"]["start_moment"][2] - 6 * math.pi) > 1.5  # what an "agree" would have hidden
    report = (tmp_path / "out" / "report.md").read_text()
    assert report.index("UNCONFIRMED") < report.index("## Answer") < report.index("## Results side by side")


def test_refinement_capped_below_what_the_estimate_needs_exits_5(tmp_path, capsys):
    """Case 1 with discretisation.max_elements: 40: the guard refines 5 -> 10 -> 20; the 80 the
    estimate needs are beyond the cap, so the answer on 20 elements is unconfirmed and says so."""
    code, out, d = _run(tmp_path, twisted(5, max_elements=40), capsys)
    assert code == 5 and d["status"] == "unconfirmed" and d["variational"]["elements"] == 20
    assert "refine to discretisation.elements >= 80" in out[0]
    assert "automatic refinement stops at discretisation.max_elements = 40" in out[0]


def test_a_confirmed_answer_leads_with_its_error_bars(tmp_path, capsys):
    code, out, d = _run(tmp_path, dict(cantilever(1.0, 60), solver={"stability": False}), capsys)
    assert code == 0 and d["status"] == "converged"
    assert out[0].startswith("cantilever: converged, answer from the Hamiltonian shooting")
    assert "errors <=" in out[0] and "(r(L))" in out[0]
    answer = next(i for i, line in enumerate(out) if line.startswith("  answer (hamiltonian"))
    assert "+-" in out[answer + 1] and "+-" in out[answer + 3]
    report = (tmp_path / "out" / "report.md").read_text()
    assert report.index("## Answer") < report.index("## Results side by side")
    assert "error estimate" in report.split("## Answer")[1].split("##")[0]


def test_an_unconfirmed_run_is_read_back_as_a_solution_not_a_last_iterate(tmp_path, capsys):
    """rodopt render and the report draw an unconfirmed answer (exit 5) as the converged solve
    it is; a banner "not converged" over it would be a second wrong face."""
    from rodopt.render.sources import read_source
    from rodopt.report.data import read_run

    code, _, d = _run(tmp_path, twisted(24), capsys)
    assert code == 5 and d["status"] == "unconfirmed"
    assert read_source(tmp_path / "out").converged is True
    assert read_run(tmp_path / "out").variational_converged is True
    d["status"] = "failed"  # the same arrays under a failed status are a last iterate
    (tmp_path / "out" / "result.json").write_text(json.dumps(d))
    assert read_source(tmp_path / "out").converged is False
    assert read_run(tmp_path / "out").variational_converged is False
