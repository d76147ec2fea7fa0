"""Only what a scene needs is modelled: unknowns and constraints follow its ends and loads."""

import numpy as np
import pytest
from conftest import cantilever, clamped_clamped, pinned_pinned

from rodopt.scene import build_scene
from rodopt.variational.solve import solve_variational


def layout_of(mapping):
    r = solve_variational(build_scene(mapping))
    assert r.converged, r.message
    return r.layout, r


@pytest.mark.parametrize(
    "mapping, free_nodes, chord, gauges",
    [
        (cantilever(1.0, elements=30), 30, (), 0),  # clamp at s = 0 is a parameter; no chord row
        (clamped_clamped(0.8, elements=30), 29, (0, 1, 2), 0),  # both clamps parameters, full chord
        (pinned_pinned(0.8, elements=30), 31, (0, 1, 2), 2),  # spin + chord rotation gauges
        ({"rod": {"length": 1, "stiffness": [1, 2, 1]},
          "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                   "end": {"position": [None, 0, None], "force": [0.5, 0, -0.3]}},
          "discretisation": {"elements": 30}}, 30, (1,), 0),  # only y held at both ends
    ],
)
def test_unknowns_and_constraints(mapping, free_nodes, chord, gauges):
    layout, r = layout_of(mapping)
    assert len(layout.free_nodes) == free_nodes
    assert layout.n_x == 4 * free_nodes
    assert layout.chord == chord
    assert len(layout.frame_gauges) + (layout.position_gauge is not None) == gauges == len(r.gauges)
    assert layout.n_g == len(chord) + free_nodes + gauges  # no redundant rows (LICQ)


def test_gauge_multipliers_vanish():
    """A gauge only fixes a symmetry: its multiplier is zero at the solution."""
    layout, r = layout_of(pinned_pinned(0.7, elements=60))
    rows = layout.row_slices()
    assert np.max(np.abs(r.lam_g[rows["frame_gauge"]])) < 1e-8
    assert np.max(np.abs(r.lam_g[rows["position_gauge"]])) < 1e-8


def test_coarse_to_fine_reaches_the_same_answer():
    fine = clamped_clamped(0.5, elements=800)
    fine["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": 2.0}
    direct = solve_variational(build_scene(fine))
    staged_scene = dict(fine, discretisation={"elements": 800, "coarse_to_fine": 50})
    staged = solve_variational(build_scene(staged_scene))
    assert direct.converged and staged.converged
    assert staged.guess["source"].startswith("coarse-to-fine")
    # the force is a multiplier: Ipopt's dual tolerance 1e-10 bounds it to about tol N |n|
    n = direct.equilibrium.force
    assert np.max(np.abs(staged.equilibrium.force - n)) < 1e-10 * 800 * 10 * np.linalg.norm(n)
    assert staged.iterations <= direct.iterations
