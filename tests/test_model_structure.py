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
        (clamped_clamped(0.8, elements=30), 29, (0, 1, 2), 1),  # both clamps parameters, full chord;
        # isotropic and clamped along the axis: turning about it with the frame spun back is free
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


@pytest.mark.parametrize("mapping", [pinned_pinned(0.7, elements=60), clamped_clamped(0.6, elements=60)], ids=["pinned", "clamped"])
def test_gauge_multipliers_vanish(mapping):
    """A gauge only fixes a symmetry: its multiplier is zero at the solution."""
    layout, r = layout_of(mapping)
    rows = layout.row_slices()
    assert r.gauges
    assert np.max(np.abs(r.lam_g[rows["frame_gauge"]]), initial=0) < 1e-8
    assert np.max(np.abs(r.lam_g[rows["position_gauge"]]), initial=0) < 1e-8


def test_counter_spin_found_only_where_it_exists():
    from rodopt.scene import supports_of

    assert supports_of(build_scene(clamped_clamped(0.8))).counter_axis is not None
    assert supports_of(build_scene(clamped_clamped(0.8, K=(1, 2, 1)))).counter_axis is None  # anisotropic
    tilted = clamped_clamped(0.8)
    tilted["ends"]["end"]["rotation"] = {"axis": [1, 0, 0], "angle": 0.3}  # clamps not along one axis
    assert supports_of(build_scene(tilted)).counter_axis is None
    assert supports_of(build_scene(cantilever(1.0))).counter_axis is None  # transverse load
    column = cantilever(1.0)
    column["ends"]["end"]["force"] = [0, 0, -3.0]  # axial load: the column may turn about its axis
    assert supports_of(build_scene(column)).counter_axis is not None


def test_coarse_to_fine_reaches_the_same_answer():
    fine = clamped_clamped(0.5, elements=800)
    fine["ends"]["end"]["rotation"] = {"axis": [0, 0, 1], "angle": 2.0}
    direct = solve_variational(build_scene(fine))
    staged_scene = dict(fine, discretisation={"elements": 800, "coarse_to_fine": 50})
    staged = solve_variational(build_scene(staged_scene))
    assert direct.converged and staged.converged
    assert staged.guess["source"].startswith("coarse-to-fine")
    # The scene has the counter-spin family (equilibria turned about the axis): the two gauges,
    # set on two guesses, pick members a few 1e-4 rad apart. Compare what the family shares.
    # The force is a multiplier: Ipopt's dual tolerance bounds it to about tol N |n|.
    n, m = direct.equilibrium.force, staged.equilibrium.force
    tol = 1e-10 * 800 * 10 * np.linalg.norm(n)
    assert abs(m[2] - n[2]) < tol and abs(np.linalg.norm(m) - np.linalg.norm(n)) < tol
    assert staged.equilibrium.energy == pytest.approx(direct.equilibrium.energy, rel=1e-10)
    assert staged.iterations <= direct.iterations
