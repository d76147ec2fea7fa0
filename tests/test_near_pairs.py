"""rodopt.geometry.near_pairs against scipy's cKDTree.query_pairs: the same set of pairs."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rodopt.geometry import near_pairs
from rodopt.geometry.near_pairs import pairs_within


@pytest.fixture(autouse=True)
def _cubes(monkeypatch):
    """The cubes themselves, though this module loads scipy.spatial for its reference."""
    monkeypatch.setattr(near_pairs, "sys", type("S", (), {"modules": {}})())


def _set(ij):
    """The pairs as (i < j) rows, sorted, repeats kept (a pair given twice shows)."""
    ij = np.sort(np.asarray(ij, np.int64).reshape(-1, 2), axis=1)
    return ij[np.lexsort((ij[:, 1], ij[:, 0]))]


def _same(a, b):
    return a.shape == b.shape and np.array_equal(a, b)


def _reference(p, r):
    return _set(cKDTree(p).query_pairs(r, output_type="ndarray"))


def _clouds():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 12 * np.pi, 2000)
    helix = np.c_[np.cos(t), np.sin(t), 0.05 * t]
    grid = np.stack(np.meshgrid(*[np.arange(6.0)] * 3), -1).reshape(-1, 3)  # many distances exactly 1
    return [("uniform", rng.random((800, 3)), (0.0, 0.03, 0.1, 0.5, 3.0)),
            ("helix", helix, (0.01, 0.2, 1.0)),
            ("duplicates", np.repeat(rng.random((50, 3)), 3, axis=0), (0.0, 0.05)),
            ("plane", np.c_[rng.random((400, 2)), np.zeros(400)], (0.05, 0.2)),
            ("grid", grid, (0.5, 0.999, 1.5)),
            ("far apart", np.c_[np.zeros(30), np.zeros(30), 1e6 * np.arange(30.0)], (1.0, 2e6))]


@pytest.mark.parametrize("name,points,radii", _clouds(), ids=[c[0] for c in _clouds()])
def test_the_pairs_are_the_trees(name, points, radii):
    for r in radii:
        ij = pairs_within(points, r)
        assert ij.shape[1] == 2 and np.all(ij[:, 0] < ij[:, 1])
        assert len(np.unique(ij, axis=0)) == len(ij), "a pair given twice"
        assert _same(_set(ij), _reference(points, r)), (name, r)


def test_small_and_degenerate_inputs():
    assert pairs_within(np.zeros((0, 3)), 1.0).shape == (0, 2)
    assert pairs_within(np.zeros((1, 3)), 1.0).shape == (0, 2)
    assert _same(_set(pairs_within(np.zeros((3, 3)), 0.0)), np.array([(0, 1), (0, 2), (1, 2)]))
    assert pairs_within(np.random.default_rng(0).random((5, 3)), -1.0).shape == (0, 2)


def test_chunks_and_the_tree_fallback_give_the_same_pairs(monkeypatch):
    p = np.random.default_rng(5).random((600, 3))
    expected = _reference(p, 0.2)
    monkeypatch.setattr(near_pairs, "_CHUNK", 7)  # many chunks of whole cube pairs
    assert _same(_set(pairs_within(p, 0.2)), expected)
    monkeypatch.setattr(near_pairs, "_KEY_LIMIT", 1)  # a grid too fine for int64 keys
    assert _same(_set(pairs_within(p, 0.2)), expected)
    monkeypatch.setattr(near_pairs, "_KEY_LIMIT", 2**62)
    monkeypatch.setattr(near_pairs, "TREE_FROM", 100)  # many points: the tree
    assert _same(_set(pairs_within(p, 0.2)), expected)


def test_the_cubes_are_what_a_run_takes_without_scipy_spatial():
    """In a fresh process the self-intersection search does not import scipy.spatial."""
    import subprocess
    import sys as real

    code = ("import sys, numpy as np; from rodopt.geometry.self_intersection import self_intersection; "
            "s = np.linspace(0, 1, 201); r = np.c_[np.cos(8 * s) / 8, np.sin(8 * s) / 8, 0 * s]; "
            "out = self_intersection(s, r); assert 'scipy.spatial' not in sys.modules; print(out.intersects)")
    out = subprocess.run([real.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"


def test_a_missing_neighbour_offset_is_caught():
    """Mutation: drop one of the 13 neighbour offsets and pairs across that face go missing."""
    p = np.random.default_rng(8).random((500, 3))
    full = near_pairs._HALF
    try:
        near_pairs._HALF = full[1:]
        assert not _same(_set(pairs_within(p, 0.15)), _reference(p, 0.15))
    finally:
        near_pairs._HALF = full
