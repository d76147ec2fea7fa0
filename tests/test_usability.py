"""What a user reads and gets: malformed YAML in plain words, run directories with mkdir's
permissions, the solver named as it ran, guess files checked before any solve, and a sweep
report that says how the sweep ended and shows its shapes."""

import json
import os

import numpy as np
import pytest
from conftest import cantilever
from ruamel.yaml import YAML

import rodopt
from rodopt.cli import main

MALFORMED = [
    ("rod:\n  length: 1\n   stiffness: [1, 1, 1]\n", 3, "indented deeper than the line above"),
    ("rod:\n    length: 1\n  stiffness: [1, 1, 1]\n", 3, "matches none of the levels above it (0, 4)"),
    ("rod:\n  length: 1\n ends:\n  start: {}\n", 3, "indented by 1 space,"),
    ("rod:\n\tlength: 1\n", 2, "a tab character in the indentation"),
    ("rod:\n  length: 1\n  length: 2\n", 3, "the key 'length' appears twice in one mapping (first on line 2)"),
    ("rod:\n  length 1\n  stiffness: [1, 1, 1]\n", 3, "the line above, 'length 1', has no ':' after its key"),
    ("rod: {length: 1, stiffness: [1, 1, 1]\nends: {}\n", 2, "the '{' opened on line 1 is not closed by '}'"),
    ("name: 'abc\nrod: {}\n", 3, "the quoted text that starts on line 1 is never closed"),
    ("rod:\n  - a\n  b: 1\n", 3, "stands among the items of a list"),
]


@pytest.mark.parametrize("text, line, words", MALFORMED)
def test_malformed_yaml_is_one_plain_line_with_its_line_number(tmp_path, capsys, text, line, words):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"rodopt check: error: {path}:{line}: malformed YAML: ") and words in err[0], err[0]
    assert "<block" not in err[0] and "token" not in err[0]  # not the parser's vocabulary


def scene_file(tmp_path, mapping, name="scene.yaml"):
    YAML().dump(mapping, tmp_path / name)
    return tmp_path / name


def test_a_run_directory_gets_the_mode_mkdir_would_give(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "run"
        assert main(["run", str(scene_file(tmp_path, cantilever(elements=10))), "--out", str(out), "--quiet",
                     "--no-render"]) == 0
        (tmp_path / "plain").mkdir()
        assert out.stat().st_mode & 0o777 == (tmp_path / "plain").stat().st_mode & 0o777 == 0o755
        os.umask(0o027)
        assert main(["run", str(scene_file(tmp_path, cantilever(elements=10))), "--out", str(out), "--quiet",
                     "--no-render", "--overwrite"]) == 0
        assert out.stat().st_mode & 0o777 == 0o750
    finally:
        os.umask(old)


def test_a_file_is_replaced_whole_or_not_at_all(tmp_path, monkeypatch):
    """rodopt.io.rundir's one-file writer (a run's result.json after its pictures, a report, a
    sweep's and a batch's tables): the new text with the umask's mode, or, where the move into
    place fails, the old file untouched and no temporary file left beside it."""
    from rodopt.io.rundir import atomic_bytes, atomic_json

    path = tmp_path / "result.json"
    path.write_text("the earlier run\n")
    old = os.umask(0o027)
    try:
        atomic_json(path, {"a": np.array([1.5, np.nan])})
    finally:
        os.umask(old)
    assert path.read_text() == '{\n  "a": [\n    1.5,\n    null\n  ]\n}\n'
    assert path.stat().st_mode & 0o777 == 0o640

    def refused(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refused)
    with pytest.raises(OSError, match="No space"):
        atomic_bytes(path, b"half")
    assert path.read_text() == '{\n  "a": [\n    1.5,\n    null\n  ]\n}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_a_newton_solve_is_reported_as_one(tmp_path, capsys):
    mapping = {**cantilever(1.0, elements=20), "solver": {"method": "newton"}, "hamiltonian": {"enabled": False}}
    assert main(["run", str(scene_file(tmp_path, mapping)), "--out", str(tmp_path / "run"), "--no-render"]) == 0
    out = capsys.readouterr().out
    counted = [line for line in out.splitlines() if " iterations" in line]
    assert counted and all("Newton iterations" in line and "Ipopt" not in line for line in counted), out


@pytest.mark.parametrize("arrays, words", [
    ({"s": np.linspace(0, 1, 5)}, "has no array 'q' (a guess needs s"),
    ({"r": np.zeros((5, 3))}, "has no array 's' or 'q'"),
    ({"s": np.linspace(0, 1, 5), "q": np.zeros((4, 4))}, "q must have shape (5, 4)"),
    ({"s": np.linspace(1, 0, 5), "q": np.tile([0, 0, 0, 1.0], (5, 1))}, "s must increase"),
])
def test_a_guess_file_without_its_arrays_is_refused_before_any_solve(tmp_path, capsys, arrays, words):
    np.savez(tmp_path / "guess.npz", **arrays)
    mapping = {**cantilever(1.0, elements=20), "initial_guess": {"from": str(tmp_path / "guess.npz")}}
    path = scene_file(tmp_path, mapping)
    for argv in (["check", str(path)], ["run", str(path), "--out", str(tmp_path / "run"), "--no-render"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "initial_guess.from" in err[0] and words in err[0], err
    assert not (tmp_path / "run").exists()


def test_a_guess_file_with_s_and_q_is_used(tmp_path):
    coarse = rodopt.solve(rodopt.load_scene(cantilever(1.0, elements=10)))
    np.savez(tmp_path / "guess.npz", s=coarse.equilibrium.s, q=coarse.equilibrium.q)
    mapping = {**cantilever(1.0, elements=40), "initial_guess": {"from": str(tmp_path / "guess.npz")}}
    result = rodopt.solve(rodopt.load_scene(mapping))
    assert result.converged and result.variational.guess["source"].startswith("from ")


def sweep_dir(tmp_path, status, **extra):
    d = tmp_path / status
    d.mkdir()
    summary = {"status": status, "message": extra.pop("message", ""), "parameter": "ends.end.rotation.angle",
               "from": 0.0, "to": 7.5, "method": "arclength", "points": 3, "branches": 1, "stable_points": 3,
               "unstable_points": 0, "seconds": 1.0, **extra}
    (d / "summary.json").write_text(json.dumps(summary))
    (d / "sweep.json").write_text(json.dumps({"scene": {}, "settings": {}}))
    return d


@pytest.mark.parametrize("status, level, words", [
    ("completed", "good", "Sweep completed"),
    ("closed", "good", "Sweep completed: the branch is a closed loop"),
    ("lost", "bad", "Sweep LOST THE BRANCH"),
    ("interrupted", "warn", "Sweep interrupted"),
])
def test_the_sweep_banner_says_how_it_ended(tmp_path, status, level, words):
    from rodopt.report.sweep_report import build

    doc = build(sweep_dir(tmp_path, status, message="the branch closed on itself after 40 points"))
    kind, got, text = doc.blocks[0]
    assert (kind, got) == ("banner", level) and text.startswith(words), text


def test_the_sweep_report_embeds_its_animation_and_the_shapes_at_its_folds(tmp_path):
    from PIL import Image

    from rodopt.report.sweep_report import write_sweep_report

    d = sweep_dir(tmp_path, "completed", animation={"file": "animation.gif", "frames": 2})
    frames = [Image.new("RGB", (8, 8), c) for c in ("red", "blue")]
    frames[0].save(d / "animation.gif", save_all=True, append_images=frames[1:])
    s = np.linspace(0, 1, 11)
    (d / "critical").mkdir()
    for k, sign in enumerate((1, -1)):
        np.savez(d / "critical" / f"{k:02d}.npz", r=np.column_stack([sign * np.sin(3 * s) / 3, 0 * s, s]), parameter=k)
    folds = [{"parameter": 7.1, "kind": "fold", "negative_eigenvalues_before": 0, "negative_eigenvalues_after": 1},
             {"parameter": 5.4, "kind": "fold", "negative_eigenvalues_before": 1, "negative_eigenvalues_after": 0,
              "image_of": 0, "image": "mirror"}]
    (d / "bifurcations.json").write_text(json.dumps(folds))
    write_sweep_report(d)
    page = (d / "report.html").read_text()
    assert page.count("data:image/gif;base64,") == 1
    assert "Shapes at the folds and bifurcations" in page and "fold at 7.1" in page
    assert "fold at 5.4 (" not in page  # the mirror image is not drawn again
    md = (d / "report.md").read_text()
    assert "1 fold with 1 mirror image" in md and "the mirror image of the fold at ends.end.rotation.angle = 7.1" in md


def test_long_titles_wrap_instead_of_running_off_the_picture():
    from rodopt.render.labels import text_width
    from rodopt.render.views import font_size, header_lines

    size = (320, 240)
    lines = header_lines(size, "ends.end.rotation.angle = 6.30184, unstable (1)", "isometric", "", [])
    assert len(lines) == 2 and all(text_width(t, s) <= 0.96 * size[0] for t, s, _ in lines)
    assert " ".join(t for t, _, _ in lines) == "ends.end.rotation.angle = 6.30184, unstable (1): isometric"
    assert font_size(240) == lines[0][1]


def test_the_diagram_title_stays_inside_the_figure(tmp_path):
    from PIL import Image

    from rodopt.report.sweep_diagram import diagram

    rows = [{"branch": 0, "parameter": v, "stable": 1, "lowest_eigenvalue": 1.0 - v, "force_x": v * v, "arclength": v,
             "energy": v, **{f"{n}_{a}": 0.0 for n in ("force", "end_moment", "start_moment") for a in "xyz" if (n, a) != ("force", "x")}}
            for v in np.linspace(0, 2, 5)]
    diagram(rows, [], "ends.end.rotation.angle[with a long key path for good measure]", tmp_path / "d.png")
    img = np.asarray(Image.open(tmp_path / "d.png").convert("L"))
    top = img[: img.shape[0] // 10]
    assert top.min() < 128  # the title is there
    assert top[:, :3].min() > 200 and top[:, -3:].min() > 200  # and does not reach the edges


def test_check_says_what_the_radius_is_used_for(tmp_path, capsys):
    mapping = {**cantilever(elements=10), "rod": {"length": 1.0, "stiffness": [1, 1, 1], "radius": 0.02}}
    assert main(["check", str(scene_file(tmp_path, mapping))]) == 0
    line = [ln for ln in capsys.readouterr().out.splitlines() if "radius" in ln]
    assert line == ["  radius 0.02: the pictures' tube; parts of the rod closer than 0.04 pass through each other "
                    "(reported, not prevented: no contact is modelled)"]
    for bad, words in [(0.5, "rod.radius: 0.5 is not small beside the length 1"), (-1, "rod.radius: input should be greater than 0")]:
        mapping["rod"]["radius"] = bad
        assert main(["check", str(scene_file(tmp_path, mapping))]) == 2
        assert words in capsys.readouterr().err
