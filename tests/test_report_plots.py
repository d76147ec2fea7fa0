"""The report's plots reuse one figure per layout (rodopt.report.plots): a plot drawn on a figure
that held another one must be the same picture as on a new figure."""

import base64
import io

import numpy as np
import pytest

from rodopt.report import plots


def pixels(png: str) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(png))))


def fresh(draw):
    plots._reused.__dict__.clear()
    try:
        return draw()
    finally:
        plots._reused.__dict__.clear()


s = np.linspace(0.0, 2.0, 61)
helix = np.column_stack([np.cos(3 * s), np.sin(3 * s), s])
line = np.column_stack([s, 0 * s, 0.1 * s])
CASES = {
    # the first plot has other ranges, more curves, a legend entry and a log range of its own
    "log": (lambda: plots.log_lines([("a", s, 1e-3 * np.exp(-5 * s)), ("b", s, 0 * s + 1e-9), ("c", s, s**2)], "first", "y"),
            lambda: plots.log_lines([("only", s, 1e-12 + 1e-14 * s)], "second")),
    # nothing positive: the axis limits come from autoscaling, not from the first plot's
    "log, zeros": (lambda: plots.log_lines([("a", s, 1e-3 * np.exp(-5 * s))], "first"),
                   lambda: plots.log_lines([("zero", s, 0 * s)], "second")),
    "components": (lambda: plots.components([("v", s, np.column_stack([s, -s, 50 * s])), ("h", s, helix)], "u"),
                   lambda: plots.components([("v", s, np.column_stack([np.sin(s), 0 * s, 1e-6 * s]))], "m", " [N m]")),
    "shape": (lambda: plots.shape([("v", 10 * helix), ("h", 9 * helix)]), lambda: plots.shape([("v", line)])),
}


@pytest.mark.parametrize("kind", CASES)
def test_a_reused_figure_draws_what_a_new_one_draws(kind):
    first, second = CASES[kind]
    new = fresh(second)
    plots._reused.__dict__.clear()
    try:
        first()
        reused = second()
        assert plots._reused.figures, "the layout was not kept for reuse"
    finally:
        plots._reused.__dict__.clear()
    a, b = pixels(new), pixels(reused)
    assert a.shape == b.shape and np.array_equal(a, b), f"{kind}: {np.any(a != b, axis=-1).sum()} pixels differ"
    assert not np.array_equal(pixels(fresh(first)), a)  # the two plots differ: the comparison can fail
