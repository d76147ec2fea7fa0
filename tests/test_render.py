"""Pictures, rod.vtp and animations (rodopt.render), and rodopt run/render around them.

Image tests skip where no OpenGL backend renders (the reason is printed); everything that
needs none (rod.vtp, what acts on the rod, framing, the unavailable path) runs everywhere.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, cantilever, clamped_clamped
from render_cases import SIZE, VIEWS, reference, render_case, scenes

import rodopt
from rodopt.cli import main
from rodopt.render import backend as backends
from rodopt.render.scenery import end_loads, end_marks

# vtkImageDifference error between two 240x180 images: a load 2.5 % larger moves the
# cantilever's tip by a few pixels and scores ~120, a 10 % larger one ~450; a backend or
# driver that anti-aliases a little differently should stay well below.
TOLERANCE = 150


@pytest.fixture(scope="module")
def backend():
    try:
        return backends.select_backend()
    except backends.RenderUnavailable as e:
        pytest.skip(f"no rendering here: {e}")


@pytest.fixture(scope="module")
def solved():
    out = {}
    for name, mapping in scenes().items():
        scene = rodopt.load_scene(mapping)
        result = rodopt.solve(scene)
        assert result.converged, result.variational.message
        out[name] = (scene, result.equilibrium)
    return out


def image(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


def drawn(img, background=(255, 255, 255)):
    """Pixels that differ from the background in the drawing's region (no header, colour bar, scale bar)."""
    h, w, _ = img.shape
    region = img[int(0.15 * h) : int(0.87 * h), int(0.05 * w) : int(0.80 * w)]
    return np.any(np.abs(region.astype(int) - background) > 24, axis=2)


# -- what acts on the rod (no OpenGL) --------------------------------------------------------


@pytest.mark.parametrize("mapping", [cantilever(2.0, elements=40), clamped_clamped(0.6, elements=40)])
def test_drawn_loads_hold_the_rod_in_equilibrium(mapping):
    """The arrows are the external loads: their forces and moments (about any point) balance."""
    scene = rodopt.load_scene(mapping)
    eq = rodopt.solve(scene).equilibrium
    loads = end_loads(eq, scene)
    forces = [ld for ld in loads if ld.kind == "force"]
    couples = [ld for ld in loads if ld.kind == "moment"]
    scale = np.linalg.norm(eq.force) + np.abs(eq.m).max()
    assert np.linalg.norm(sum(ld.vector for ld in forces)) < 1e-12 * scale
    about = np.array([0.3, -0.2, 0.5])
    total = sum(np.cross(ld.point - about, ld.vector) for ld in forces) + sum(ld.vector for ld in couples)
    assert np.linalg.norm(total) < 1e-12 * scale  # the discrete end moments balance exactly (7.128 summed over the rod)
    # nothing drawn where nothing acts: no couple at a moment-free (free or pinned) end
    assert all(ld.where == "start" or scene.ends.end.clamped for ld in couples)


def test_end_marks_and_load_labels_follow_the_scene():
    scene = rodopt.load_scene(cantilever(2.0, elements=20))
    eq = rodopt.solve(scene).equilibrium
    assert [m.kind for m in end_marks(eq, scene)] == ["clamped", "free"]
    assert [m.kind for m in end_marks(eq)] == ["unknown", "unknown"]  # a bare solution.npz
    labels = {(ld.where, ld.kind): ld.label for ld in end_loads(eq, scene)}
    assert labels == {("start", "force"): "R = 2", ("start", "moment"): f"M = {np.linalg.norm(eq.start_moment):.3g}", ("end", "force"): "F = 2"}
    guided = {**cantilever(1.0, elements=20), "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"position": [None, 0, None], "force": [1.0, 0, 0]}}}
    scene = rodopt.load_scene(guided)
    mark = end_marks(rodopt.solve(scene).equilibrium, scene)[1]
    assert (mark.kind, mark.free_axes) == ("guided", (0, 2))


def test_constant_twist_of_an_isotropic_rod_is_painted_in_one_colour(solved):
    from rodopt.render.fields import colour_field, limits

    scene, eq = solved["buckled_twisted"]
    twist = limits([colour_field("twist", eq.s, eq.u, eq.m, stiffness=1.0)])
    assert twist.constant and twist.low == pytest.approx(eq.m[0, 2] / scene.rod.stiffness.constant[2], rel=1e-8)
    bending = limits([colour_field("bending_moment", eq.s, eq.u, eq.m, stiffness=1.0)])
    assert not bending.constant and bending.high == pytest.approx(np.hypot(eq.m[:, 0], eq.m[:, 1]).max())


def test_cameras_frame_every_view_at_one_scale():
    from rodopt.render.framing import REGION, frame, view_axes

    pts = np.random.default_rng(1).normal(size=(50, 3)) * [3.0, 0.2, 40.0] + [100.0, -5.0, 7.0]
    W, H = 300, 200
    cams = frame(pts, ["iso", "xy", "xz", "yz"], (W, H))
    assert len({round(c.parallel_scale, 12) for c in cams.values()}) == 1
    for view, cam in cams.items():
        _, right, up = view_axes(view)
        per_px = 2 * cam.parallel_scale / H
        x = (pts - cam.focal_point) @ right / per_px + W / 2
        y = (pts - cam.focal_point) @ up / per_px + H / 2
        tol = 1e-9 * W
        assert x.min() >= REGION[0] * W - tol and x.max() <= REGION[2] * W + tol
        assert y.min() >= REGION[1] * H - tol and y.max() <= REGION[3] * H + tol


# -- rod.vtp (no OpenGL) ---------------------------------------------------------------------


def test_vtp_reads_back_with_the_same_points_and_fields(tmp_path, solved):
    import pyvista as pv

    from rodopt.render import write_vtp

    _, eq = solved["buckled_twisted"]
    mesh = pv.read(write_vtp(eq, tmp_path / "rod.vtp"))
    assert np.array_equal(mesh.points, eq.r)
    assert mesh.n_cells == 1 and list(mesh.lines) == [len(eq.s), *range(len(eq.s))]
    D = eq.directors
    expect = {"s": eq.s, "u": eq.u, "m": eq.m, "q": eq.q, "moment": eq.moment_fixed}
    expect.update({f"u{i + 1}": eq.u[:, i] for i in range(3)} | {f"m{i + 1}": eq.m[:, i] for i in range(3)})
    expect.update({f"d{i + 1}": D[:, :, i] for i in range(3)})
    for name, values in expect.items():
        assert np.array_equal(mesh.point_data[name], values), name
    assert np.array_equal(mesh.field_data["force"], eq.force)
    assert str(mesh.field_data["method"][0]) == "variational"


# -- backend probe (subprocesses, no OpenGL needed) ------------------------------------------


def test_probe_reports_a_crash_and_a_hang_instead_of_suffering_them():
    assert backends.probe("vtkEGLRenderWindow", code="import os, signal; os.kill(os.getpid(), signal.SIGSEGV)") == (None, "crashed (SIGSEGV)")
    assert backends.probe("vtkEGLRenderWindow", code="import time; time.sleep(30)", timeout=0.5) == (None, "timed out after 0.5 s")
    assert backends.probe("vtkEGLRenderWindow", code="print('rodopt-probe vtkEGLRenderWindow 0')") == (None, "rendered a blank image")


def test_candidates_honour_the_environment():
    assert backends.candidates({}) == ["vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow"]
    assert backends.candidates({"DISPLAY": ":0"})[0] == "vtkXOpenGLRenderWindow"
    assert backends.candidates({"RODOPT_RENDER_BACKEND": "osmesa"}) == ["vtkOSOpenGLRenderWindow"]
    assert backends.candidates({"RODOPT_RENDER_BACKEND": "none"}) == []
    with pytest.raises(backends.RenderUnavailable, match="RODOPT_RENDER_BACKEND"):
        backends.candidates({"RODOPT_RENDER_BACKEND": "vulkan"})


# -- pictures --------------------------------------------------------------------------------


def test_views_and_panel_exist_have_the_size_and_show_the_rod(tmp_path, backend, solved):
    from rodopt.render import render

    scene, eq = solved["buckled_twisted"]
    options = scene.render.model_copy(update={"views": ("iso", "xy", "xz", "yz"), "panel": True, "field": "bending_moment"})
    report = render(eq, tmp_path, scene=scene, options=options, title="t")
    assert report.backend == backend.label and report.unavailable is None
    assert report.pictures == [f"rod_{v}.png" for v in ("iso", "xy", "xz", "yz")] + ["rod_panel.png"]
    W, H = SIZE
    for name in report.pictures[:-1]:
        img = image(tmp_path / name)
        assert img.shape == (H, W, 3), name
        mask = drawn(img)
        assert 0.01 < mask.mean() < 0.5, (name, mask.mean())  # the rod is there, and is not a blot
        rows, cols = np.nonzero(mask)
        # framed: the drawing spans most of the region's height or width (the top view looks
        # down the chord, so there the loop is wide rather than tall)
        assert max(np.ptp(rows) / mask.shape[0], np.ptp(cols) / mask.shape[1]) > 0.5, name
    assert image(tmp_path / "rod_panel.png").shape == (2 * H, 2 * W, 3)


def test_pictures_are_deterministic_and_match_the_reference_images(tmp_path, backend):
    import pyvista as pv

    for name in scenes():
        first = render_case(name, tmp_path / f"{name}-1")
        second = render_case(name, tmp_path / f"{name}-2")
        for view in VIEWS:
            assert np.array_equal(image(first[view]), image(second[view])), (name, view)
            error = pv.compare_images(str(first[view]), str(reference(name, view)))
            assert error < TOLERANCE, f"{name} {view}: differs from {reference(name, view).name} by {error:.0f} (remake: scripts/make_reference_images.py)"


def test_the_reference_comparison_sees_a_changed_shape(tmp_path, backend, solved):
    import pyvista as pv

    from rodopt.render import render

    scene, _ = solved["cantilever"]
    pushed = scene.replace("ends.end.force[0]", 2.2)
    render(rodopt.solve(pushed).equilibrium, tmp_path, scene=pushed, title="cantilever")
    assert pv.compare_images(str(tmp_path / "rod_iso.png"), str(reference("cantilever", "iso"))) > TOLERANCE


def test_overlay_amplifies_the_difference_of_two_shapes(tmp_path, backend, solved):
    from rodopt.render import overlay
    from rodopt.render.overlay import difference

    scene, eq = solved["buckled_twisted"]
    coarse = rodopt.solve(scene.with_elements(10)).equilibrium
    diff, ra, rb = difference(eq, coarse, amplify=10.0)
    exact = np.column_stack([np.interp(eq.s, coarse.s, coarse.r[:, j]) for j in range(3)]) - eq.r
    assert diff.max_distance == pytest.approx(np.linalg.norm(exact, axis=1).max(), rel=1e-12)
    assert np.allclose(rb - ra, 10.0 * exact, atol=1e-14)
    assert difference(eq, eq.r, "auto")[0].max_distance == 0  # an array of the same nodes: no difference
    auto = difference(eq, coarse, "auto")[0]
    assert auto.amplify * auto.max_distance <= 0.05 * np.linalg.norm(np.ptp(eq.r, axis=0)) * 1.0001
    out = overlay(eq, coarse, tmp_path / "overlay.png", amplify="auto", scene=scene)
    assert out.amplify == auto.amplify
    assert image(tmp_path / "overlay.png").shape == (SIZE[1], SIZE[0], 3)
    with pytest.raises(ValueError, match="different lengths"):
        difference(eq, rodopt.solve(scene.replace("rod.length", 1.1).replace("ends.end.position[2]", 0.8)).equilibrium)


def test_animation_of_a_sequence_has_its_frames_and_a_fixed_camera(tmp_path, backend):
    from PIL import Image

    from rodopt.render import animate

    scene = rodopt.load_scene({**cantilever(0.5, elements=30), "render": {"size": [160, 120]}})
    eqs = [rodopt.solve(scene.replace("ends.end.force[0]", a)).equilibrium for a in (0.5, 3.0, 10.0)]
    path = animate(eqs, tmp_path / "sweep.gif", scene=scene)
    gif = Image.open(path)
    assert (gif.n_frames, gif.size) == (3, (160, 120))
    frames = []
    for k in range(3):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")).astype(int))
    assert all(np.abs(frames[k] - frames[k + 1]).max() > 0 for k in range(2))
    for f in frames:  # nothing cut off at the edges, in any frame
        edge = np.concatenate([f[0], f[-1], f[:, 0], f[:, -1]])
        assert np.all(np.abs(edge - edge[0]).max(axis=1) < 40)


# -- rodopt run / rodopt render --------------------------------------------------------------


def scene_file(tmp_path, **render):
    from ruamel.yaml import YAML

    mapping = {**cantilever(1.0, elements=20), "render": {"size": [160, 120], "views": ["iso", "xz"], **render}}
    path = tmp_path / "scene.yaml"
    YAML().dump(mapping, path)
    return path


def test_run_renders_by_default_and_records_the_pictures(tmp_path, backend):
    out = tmp_path / "run"
    assert main(["run", str(scene_file(tmp_path)), "--out", str(out), "--quiet"]) == 0
    result = json.loads((out / "result.json").read_text())
    # the converged Hamiltonian cross-check (issue 3) is drawn over the variational shape
    assert result["pictures"] == ["rod_iso.png", "rod_xz.png", "rod_panel.png", "overlay_iso.png"]
    assert result["render"]["status"] == "rendered" and result["render"]["backend"] == backend.label
    for name in result["pictures"]:
        assert (out / name).is_file()
    assert (out / "rod.vtp").is_file() and (out / "solution.npz").is_file()


def test_run_without_rendering(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(scene_file(tmp_path)), "--out", str(out), "--quiet", "--no-render"]) == 0
    drawn = {".png", ".vtp"}
    assert not [p.name for p in out.iterdir() if p.suffix in drawn]
    assert "pictures" not in json.loads((out / "result.json").read_text())
    # nor the report's plots (matplotlib costs a run as much as the pictures); it says how to get them
    html = (out / "report.html").read_text()
    assert "data:image/png" not in html and "rodopt report DIR" in html
    assert main(["report", str(out), "--quiet"]) == 0
    assert (out / "report.html").read_text().count("data:image/png;base64,") >= 4
    out2 = tmp_path / "run2"
    assert main(["run", str(scene_file(tmp_path, enabled=False)), "--out", str(out2), "--quiet"]) == 0
    assert not [p.name for p in out2.iterdir() if p.suffix in drawn]


def test_run_render_flag_overrides_a_scene_that_disables_rendering(tmp_path, backend):
    out = tmp_path / "run"
    assert main(["run", str(scene_file(tmp_path, enabled=False, views=["xz"], panel=False)), "--out", str(out), "--quiet", "--render"]) == 0
    assert json.loads((out / "result.json").read_text())["pictures"] == ["rod_xz.png", "overlay_iso.png"]


def test_run_where_no_backend_works_completes_with_one_line(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), RODOPT_RENDER_BACKEND="none")
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "rodopt", "run", str(scene_file(tmp_path)), "--out", str(out), "--quiet"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().splitlines() == ["no pictures: rendering disabled by RODOPT_RENDER_BACKEND=none"]
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "converged" and result["pictures"] == []
    assert result["render"]["status"] == "unavailable"
    assert sorted(p.name for p in out.iterdir()) == ["along.csv", "hamiltonian.npz", "report.html", "report.md", "result.json",
                                                     "rod.vtp", "solution.npz"]


def test_render_command_on_a_run_and_on_a_bare_npz(tmp_path, backend):
    out = tmp_path / "run"
    assert main(["run", str(scene_file(tmp_path)), "--out", str(out), "--quiet", "--no-render"]) == 0
    assert main(["render", str(out), "--views", "xz", "--field", "twist", "--quiet"]) == 0
    result = json.loads((out / "result.json").read_text())
    # the run's hamiltonian.npz (issue 3) is overlaid
    assert result["pictures"] == ["rod_xz.png", "overlay_iso.png"] and result["variational"]["status"]
    assert main(["render", str(out), "--views", "iso", "--quiet"]) == 0
    assert json.loads((out / "result.json").read_text())["pictures"] == ["rod_iso.png", "overlay_iso.png"]
    assert not (out / "rod_xz.png").exists()  # the earlier render's picture went with its entry
    coarse = tmp_path / "coarse"
    assert main(["run", str(scene_file(tmp_path)), "--out", str(coarse), "--quiet", "--no-render", "--elements", "6"]) == 0
    assert main(["render", str(out), "--views", "iso", "--overlay", str(coarse), "--amplify", "auto", "--quiet"]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["pictures"] == ["rod_iso.png", "overlay_iso.png"] and result["render"]["overlay"]["of"] == ["variational", "coarse"]
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "shape.npz").write_bytes((out / "solution.npz").read_bytes())
    assert main(["render", str(bare / "shape.npz"), "--size", "120x90", "--no-panel", "--quiet"]) == 0
    assert image(bare / "rod_yz.png").shape == (90, 120, 3)
    assert not (bare / "result.json").exists()


def test_render_command_animates_a_directory_of_solutions(tmp_path, backend):
    seq = tmp_path / "sweep"
    seq.mkdir()
    scene = rodopt.load_scene(cantilever(0.5, elements=20))
    for k, a in enumerate((0.5, 2.0, 6.0)):
        np.savez(seq / f"step-{k}.npz", **rodopt.solve(scene.replace("ends.end.force[0]", a)).equilibrium.arrays())
    assert main(["render", str(seq), "--size", "120x90", "--quiet"]) == 0
    from PIL import Image

    assert Image.open(seq / "animation.gif").n_frames == 3


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--size", "10x10"], "--size: expected pixel counts"),
        (["--size", "big"], "--size: expected WIDTHxHEIGHT"),
        (["--field", "twst"], "--field: input should be"),
        (["--views", "iso,top"], "--views"),
        (["--amplify", "-2"], "--amplify"),
    ],
)
def test_render_command_refuses_bad_options_in_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert main(["run", str(scene_file(tmp_path)), "--out", str(out), "--quiet", "--no-render"]) == 0
    assert main(["render", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_render_section_defaults_and_errors():
    scene = rodopt.load_scene(cantilever())
    assert scene.render.enabled and scene.render.views == ("iso", "xy", "xz", "yz") and scene.render.size == (800, 600)
    for bad, where in [({"size": [0, 10]}, "render.size"), ({"fild": "twist"}, "render.fild"), ({"colormap": "virdis"}, "render.colormap"), ({"views": ["iso", "iso"]}, "render.views")]:
        with pytest.raises(rodopt.SceneError, match=where.replace(".", r"\.")):
            rodopt.load_scene({**cantilever(), "render": bad})


def test_run_overlays_the_hamiltonian_shape_when_there_is_one(tmp_path, backend):
    """The hook draws result.sections['hamiltonian'] over the variational shape (issue 3)."""
    import dataclasses

    from rodopt.io.rundir import write_result
    from rodopt.render.outputs import render_run
    from rodopt.render.overlay import difference

    scene = rodopt.load_scene({**cantilever(2.0, elements=20), "render": {"size": [160, 120], "views": ["iso"], "amplify": "auto"}})
    result = rodopt.solve(scene)
    other = dataclasses.replace(rodopt.solve(scene.with_elements(60)).equilibrium, method="hamiltonian")

    class Section:  # what a result section looks like: its equilibrium, and its result.json part
        equilibrium = other

        def to_dict(self):
            return {"status": "converged"}

    result.sections["hamiltonian"] = Section()
    write_result(tmp_path, result)
    files = render_run(tmp_path, result)
    on_disk = json.loads((tmp_path / "result.json").read_text())
    assert on_disk["pictures"] == ["rod_iso.png", "overlay_iso.png"] and set(on_disk["pictures"]) <= set(files)
    expected = difference(result.equilibrium, other, "auto")[0]
    assert on_disk["render"]["overlay"] == {"of": ["variational", "hamiltonian"], "max_distance": expected.max_distance, "amplify": expected.amplify}
    assert expected.amplify > 1  # a difference too small to see is drawn larger, and says so


def test_animation_as_mp4_where_imageio_ffmpeg_is_installed(tmp_path, backend):
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from rodopt.render import animate

    scene = rodopt.load_scene({**cantilever(0.5, elements=20), "render": {"size": [121, 91]}})
    eqs = [rodopt.solve(scene.replace("ends.end.force[0]", a)).equilibrium for a in (0.5, 2.0, 5.0, 9.0)]
    animate(eqs, tmp_path / "sweep.mp4", scene=scene, fps=5)
    frames = ffmpeg.read_frames(str(tmp_path / "sweep.mp4"))
    meta = next(frames)
    assert meta["size"] == (122, 92) and sum(1 for _ in frames) == 4  # padded to even sizes for yuv420p
    with pytest.raises(ValueError, match=".gif or .mp4"):
        animate(eqs, tmp_path / "sweep.avi", scene=scene)


# -- what the pictures show: labels, tube radius, exaggeration (no OpenGL) ---------------------


def test_labels_of_the_top_view_do_not_overlap():
    """Seen from above, a straight column loaded along its axis has both end forces seen end
    on at one point: their labels, at their anchors, are one on the other; placed, they
    overlap no other label, cover neither the rod nor an arrow and stay in the drawing's region."""
    from rodopt.render.draw import rod_picture
    from rodopt.render.framing import frame
    from rodopt.render.labels import HEIGHT, place, project, text_width

    scene = rodopt.load_scene(ROOT / "configs" / "hard" / "10-below-buckling.yaml").with_elements(20)
    eq = rodopt.solve(scene).equilibrium
    pic = rod_picture(eq, scene=scene)
    size, fs = (800, 600), 9
    camera = frame(pic.points(), ["xy"], size)["xy"]
    region = (8, 60, 670, 560)
    # the tube, stripes and arrows (the clamp plates fill the view of a rod seen end on)
    drawn = np.vstack([project(np.asarray(it.mesh.points), camera, size) for it in pic.items if it.mesh.n_points >= 64])

    def boxes(corners):
        return [(x, y, x + text_width(lb.text, fs), y + HEIGHT * fs) for lb, (x, y) in zip(pic.labels, corners)]

    def overlaps(bs, others=()):
        pairs = [(a, b) for i, a in enumerate(bs) for b in list(bs[i + 1:]) + list(others)]
        return sum(a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3] for a, b in pairs)

    def covered(bs):
        return sum(int(np.count_nonzero((drawn[:, 0] > b[0]) & (drawn[:, 0] < b[2]) & (drawn[:, 1] > b[1]) & (drawn[:, 1] < b[3])))
                   for b in bs)

    centred = [project(lb.point, camera, size)[0] - [text_width(lb.text, fs) / 2, HEIGHT * fs / 2] for lb in pic.labels]
    assert len(pic.labels) == 2 and overlaps(boxes(centred)) == 1  # the test can fail
    placed = boxes(place(pic.labels, camera, size, fs, obstacles=[np.asarray(it.mesh.points) for it in pic.items], region=region))
    assert overlaps(placed) == 0 and covered(placed) == 0
    assert all(region[0] <= b[0] and region[1] <= b[1] and b[2] <= region[2] and b[3] <= region[3] for b in placed)


def test_exaggeration_multiplies_the_displacement_from_the_axis_only():
    """A cantilever under a small tip load (deflection P L^3 / 3K, 1.7 % of L): 'auto' draws
    it about a tenth of L away from the clamp's axis; along the axis nothing moves."""
    from rodopt.render.draw import rod_picture
    from rodopt.render.shape import VISIBLE, axis_of, exaggerated, exaggeration, lateral

    scene = rodopt.load_scene(cantilever(0.05, elements=40))
    eq = rodopt.solve(scene).equilibrium
    point, direction, what = axis_of(eq, scene)
    assert np.allclose(direction, [0, 0, 1]) and what == "the start clamp's d3"
    true = np.linalg.norm(lateral(eq.r, point, direction), axis=1).max()
    assert true == pytest.approx(0.05 / 3, rel=0.02)  # small-deflection theory
    factor = exaggeration([eq], "auto", scene)
    assert factor in (1, 2, 5, 10, 20, 50) and 0.4 * VISIBLE <= factor * true <= VISIBLE
    drawn = exaggerated(eq, factor, scene)
    assert np.allclose(lateral(drawn.r, point, direction), factor * lateral(eq.r, point, direction), atol=1e-14)
    assert np.allclose((drawn.r - point) @ direction, (eq.r - point) @ direction, atol=1e-14)
    notes = rod_picture(eq, scene=scene, exaggerate="auto").notes
    assert any(n.startswith(f"EXAGGERATED") and f"{factor:g} times" in n for n in notes)
    bent = scene.replace("ends.end.force[0]", 3.0)
    assert exaggeration([rodopt.solve(bent).equilibrium], "auto", bent) == 1.0  # large already


def test_the_tube_follows_the_smallest_feature():
    """A helix of radius 0.02 in a drawing of size ~0.6: the default tube (1.6 % of the size)
    would be fatter than a quarter of the coil; it follows the curvature radius instead. A
    straight rod keeps the default; rod.radius, when given, is the tube's."""
    from rodopt.render.draw import tube_radius
    from rodopt.render.shape import RADIUS, extent, smallest_curvature_radius

    s = np.linspace(0, 3, 3001)
    k = 1 / np.hypot(0.02, 0.004)
    r = np.column_stack([0.02 * np.cos(k * s), 0.02 * np.sin(k * s), 0.004 * k * s])
    eq = rodopt.Equilibrium("test", s, r, np.tile([0, 0, 0, 1.0], (len(s), 1)), 0 * r, 0 * r, np.zeros(3), 0.0)
    curvature_radius = (0.02**2 + 0.004**2) / 0.02
    assert smallest_curvature_radius(r) == pytest.approx(curvature_radius, rel=1e-3)
    size = extent(r)
    assert tube_radius(eq, None, size) == pytest.approx(0.25 * curvature_radius, rel=1e-3)
    assert 0.25 * curvature_radius < RADIUS * size
    line = rodopt.Equilibrium("test", s, np.column_stack([0 * s, 0 * s, s]), eq.q, 0 * r, 0 * r, np.zeros(3), 0.0)
    assert tube_radius(line, None, 3.0) == pytest.approx(RADIUS * 3.0)
    scene = rodopt.load_scene({**cantilever(), "rod": {"length": 1.0, "stiffness": [1, 1, 1], "radius": 0.004}})
    assert tube_radius(line, scene, 3.0) == 0.004


def test_render_of_a_sweep_point_uses_the_sweeps_scene(tmp_path):
    """points/NNNN.npz of a sweep: the sweep's scene at that point's value (clamps, loads)."""
    from rodopt.render.sources import read_source

    d = tmp_path / "sweep"
    assert main(["sweep", str(scene_file(tmp_path, enabled=False)), "--param", "ends.end.force[0]", "--to", "1.5",
                 "--steps", "2", "--out", str(d), "--quiet"]) == 0
    src = read_source(d / "points" / "0001.npz")
    assert src.scene is not None and src.scene.ends.start.clamped
    with np.load(d / "points" / "0001.npz") as p:
        assert src.scene.ends.end.force[0] == pytest.approx(float(p["parameter"]))
    assert [m.kind for m in end_marks(src.equilibrium, src.scene)] == ["clamped", "free"]
