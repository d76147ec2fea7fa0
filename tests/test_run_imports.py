"""What a `rodopt run` loads besides its solve: its pictures and report import neither the sweep's
nor the study's machinery (nor scipy.special through the study's references), which a run
without --study never calls."""

import subprocess
import sys

CODE = """
import sys
import rodopt
import rodopt.cli.run, rodopt.io.hamiltonian, rodopt.render.outputs, rodopt.report.ahead, rodopt.report.data
import rodopt.report.run_report, rodopt.report.study_report, rodopt.report.write
loaded = sorted(m for m in sys.modules if m.startswith(("rodopt.continuation", "rodopt.study", "scipy.special")))
print(loaded)
"""


def test_a_runs_pictures_and_report_load_no_sweep_or_study_machinery():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    # the check sees them where they are loaded
    seen = subprocess.run([sys.executable, "-c", CODE.replace("import sys\n", "import sys\nimport rodopt.io.sweep, rodopt.study\n", 1)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    assert "rodopt.study" in seen.stdout
