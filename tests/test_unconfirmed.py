"""Exit status 5 and the lead of the summary and the report: a converged solve whose answer
no independent check backs says so first, with why and what to do."""

import json
import math

from conftest import cantilever
from ruamel.yaml import YAML

from rodopt.cli import main

ALIASED = {"name": "three-turns-on-five-elements", "rod": {"length": 1.0, "stiffness": [1, 1, 1]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                    "end": {"force": [0, 0, 1.0], "rotation": {"axis": [0, 0, 1], "angle": 6 * math.pi}}},
           "discretisation": {"elements": 5}, "solver": {"stability": False}}


def _run(tmp_path, mapping, capsys):
    path = tmp_path / "scene.yaml"
    with open(path, "w") as f:
        YAML().dump(mapping, f)
    code = main(["run", "--no-render", str(path), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out.splitlines()
    return code, out, json.loads((tmp_path / "out" / "result.json").read_text())


def test_aliased_mesh_exits_5_and_says_why_first(tmp_path, capsys):
    """Issue 10 case 1: under-resolved, never agree; the numbers are written, unconfirmed."""
    code, out, d = _run(tmp_path, ALIASED, capsys)
    assert code == 5
    assert d["status"] == "unconfirmed" and d["cross_check"] == "under-resolved"
    assert out[0].startswith("three-turns-on-five-elements: UNCONFIRMED (exit 5): under-resolved: phase slip")
    assert "refine to discretisation.elements >= 80" in out[0]
    assert d["answer"]["error_estimate"] is None and d["answer"]["confirmed"] is False
    report = (tmp_path / "out" / "report.md").read_text()
    assert report.index("UNCONFIRMED") < report.index("## Answer") < report.index("## Results side by side")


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

    code, _, d = _run(tmp_path, ALIASED, capsys)
    assert code == 5 and d["status"] == "unconfirmed"
    assert read_source(tmp_path / "out").converged is True
    assert read_run(tmp_path / "out").variational_converged is True
    d["status"] = "failed"  # the same arrays under a failed status are a last iterate
    (tmp_path / "out" / "result.json").write_text(json.dumps(d))
    assert read_source(tmp_path / "out").converged is False
    assert read_run(tmp_path / "out").variational_converged is False
