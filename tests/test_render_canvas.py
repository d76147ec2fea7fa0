"""Every view of a run drawn on one off-screen canvas (issue 17): the pictures are those each
view drawn on a canvas of its own, pixel for pixel."""

import numpy as np
import pytest
from conftest import cantilever
from test_render import backend, image  # noqa: F401 (backend: the fixture, shared)

import rodopt


@pytest.fixture(scope="module")
def small_result():
    scene = rodopt.load_scene({**cantilever(1.0, elements=12), "render": {"size": [160, 120], "views": ["iso"]}})
    result = rodopt.solve(scene)
    assert result.converged
    return result


def test_pictures_on_a_shared_canvas_match_pictures_on_their_own(tmp_path, backend, small_result):
    from rodopt.render.draw import rod_picture
    from rodopt.render.overlay import overlay_picture
    from rodopt.render.views import Canvas, render_views

    eq = small_result.equilibrium
    other = rodopt.solve(small_result.scene.with_elements(30)).equilibrium
    first = rod_picture(eq, scene=small_result.scene)
    second, _ = overlay_picture(eq, other, amplify=1.0, labels=("a", "b"), scene=small_result.scene)
    size = (160, 120)
    alone = render_views(second, tmp_path, views=("iso", "xz"), size=size, panel_too=False, prefix="alone")
    canvas = Canvas(size)
    try:
        render_views(first, tmp_path, views=("iso",), size=size, panel_too=False, prefix="first", canvas=canvas)
        shared = render_views(second, tmp_path, views=("iso", "xz"), size=size, panel_too=False, prefix="shared", canvas=canvas)
        with pytest.raises(ValueError, match="canvas of"):
            render_views(second, tmp_path, views=("iso",), size=(80, 60), prefix="x", canvas=canvas)
    finally:
        canvas.close()
    for a, b in zip(alone.files, shared.files):
        assert np.array_equal(image(tmp_path / a), image(tmp_path / b)), (a, b)


def test_a_run_draws_its_views_and_the_overlay_on_one_canvas(tmp_path, backend, small_result, monkeypatch):
    from rodopt.render import views
    from rodopt.render.outputs import render_solution

    opened = []

    class Counted(views.Canvas):
        def __init__(self, *args, **kwargs):
            opened.append(args)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(views, "Canvas", Counted)
    other = rodopt.solve(small_result.scene.with_elements(30)).equilibrium
    options = small_result.scene.render.model_copy(update={"views": ("iso", "xz")})
    report = render_solution(small_result.equilibrium, tmp_path, scene=small_result.scene, options=options, other=other)
    assert report.pictures == ["rod_iso.png", "rod_xz.png", "rod_panel.png", "overlay_iso.png"]
    assert opened == [((160, 120), "#ffffff")]
