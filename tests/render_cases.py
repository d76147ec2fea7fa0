"""The pictures kept as reference images in tests/reference_images/, defined once for the
test that compares against them and for scripts/make_reference_images.py that remakes them."""

from __future__ import annotations

from pathlib import Path

from conftest import ROOT, cantilever

import rodopt

REFERENCE_DIR = Path(__file__).parent / "reference_images"
SIZE = (240, 180)
VIEWS = ("iso", "xz")


def scenes() -> dict:
    """name: scene mapping. A planar cantilever (free end, load arrow, clamp reaction) and the
    default twisted, buckled rod (two clamps, a 3-D shape, twist shown by the stripe)."""
    default = rodopt.load_scene(ROOT / "rodopt" / "data" / "default.yaml").raw
    default["discretisation"] = {"elements": 40}
    render = {"size": list(SIZE), "views": list(VIEWS), "panel": False}
    return {
        "cantilever": {**cantilever(2.0, elements=40), "render": {**render, "field": "bending_moment"}},
        "buckled_twisted": {**default, "render": {**render, "field": "twist"}},
    }


def render_case(name: str, directory: Path) -> dict[str, Path]:
    """Solve and render one case into directory: {view: png path}."""
    from rodopt.render import render

    scene = rodopt.load_scene(scenes()[name])
    result = rodopt.solve(scene)
    assert result.converged, result.variational.message
    report = render(result.equilibrium, directory, scene=scene, title=name)
    return {view: directory / f"rod_{view}.png" for view in VIEWS if f"rod_{view}.png" in report.pictures}


def reference(name: str, view: str) -> Path:
    return REFERENCE_DIR / f"{name}_{view}.png"
