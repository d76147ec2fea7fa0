"""Meshes that will not fit are refused before anything is built; no traceback ever reaches
the user of rodopt run or rodopt check."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rodopt.cli import main
from rodopt.scene import SceneError, build_scene
from rodopt.scene.memory import BYTES_PER_ELEMENT, available, estimate, shortfall

ROOT = Path(__file__).resolve().parents[1]

SCENE = """name: huge
rod: {length: 1.0, stiffness: [1.0, 1.0, 1.0]}
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [1.0, 0, 0]}
discretisation: {elements: 5000000}
"""


@pytest.mark.parametrize("command", ["run", "check"])
def test_five_million_elements_under_a_6_gib_address_space_limit_is_one_line_and_exit_2(tmp_path, command):
    """It died with a MemoryError traceback; now the estimate (16 KiB per element: 76.8 GiB)
    is compared with what RLIMIT_AS leaves before any CasADi graph exists."""
    (tmp_path / "huge.yaml").write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("RODOPT_MEMORY_LIMIT", None)
    args = [command, "huge.yaml"] + (["--out", "out", "--no-render"] if command == "run" else [])
    p = subprocess.run(["bash", "-c", f"ulimit -v 6000000; exec {sys.executable} -m rodopt {' '.join(args)}"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr and "MemoryError" not in p.stderr
    assert "discretisation.elements: 5000000 elements need about 76.8 GiB" in lines[0]
    assert "ulimit -v" in lines[0] and "elements fit" in lines[0]
    assert not (tmp_path / "out").exists()


def test_the_estimate_and_the_limit(monkeypatch):
    monkeypatch.setenv("RODOPT_MEMORY_LIMIT", str(3 * 1024**3))
    have = available()
    assert have.bytes <= 3 * 1024**3
    assert estimate(1000) - estimate(0) == 1000 * BYTES_PER_ELEMENT
    assert shortfall(200) is None  # small meshes are not worth reading the limits for
    assert shortfall(100_000) is None  # 2.0 GiB: fits in 3
    why = shortfall(1_000_000)
    assert why is not None and "15.8 GiB" in why
    with pytest.raises(SceneError, match="discretisation.elements: 1000000 elements need"):
        build_scene({"rod": {"length": 1.0, "stiffness": [1, 1, 1]},
                     "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}},
                     "discretisation": {"elements": 1_000_000}})


def test_an_unexpected_error_is_one_line_with_exit_1(tmp_path, monkeypatch, capsys):
    """The last boundary of the command line: a bug is reported in one line, nothing written."""
    import rodopt.run

    (tmp_path / "s.yaml").write_text(SCENE.replace("5000000", "20"))

    def broken(*args, **kwargs):
        raise FloatingPointError("overflow in something")

    monkeypatch.setattr(rodopt.run, "solve", broken)
    code = main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"), "--no-render", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert "internal error" in err[0] and "FloatingPointError: overflow in something" in err[0]
    assert not (tmp_path / "out").exists()
