"""The resolution guard measures literal rotations between neighbouring frames."""

import math

import numpy as np
import pytest

from rodopt.geometry import quaternion as quat
from rodopt.variational.resolution import MAX_ROTATION, elements_needed, resolution


def twisted_frames(turns: float, elements: int) -> np.ndarray:
    """Frames of a straight rod twisted uniformly, literal angles (q and -q kept apart)."""
    angles = np.linspace(0.0, 2 * math.pi * turns, elements + 1)
    return np.array([quat.from_axis_angle([0, 0, 1], a) for a in angles])


@pytest.mark.parametrize("turns, elements", [(0.25, 10), (1.0, 7), (3.0, 5), (3.0, 40)])
def test_rotation_per_element_is_the_literal_twist_angle(turns, elements):
    q = twisted_frames(turns, elements)
    res = resolution(q, np.linspace(0, 1, elements + 1))
    per_element = 2 * math.pi * turns / elements
    assert res.max_rotation == pytest.approx(per_element, abs=1e-12)
    assert res.min_neighbour_dot == pytest.approx(math.cos(per_element / 2), abs=1e-12)
    assert res.phase_slip == (per_element >= math.pi)
    assert res.resolved == (per_element <= MAX_ROTATION)


def test_three_turns_on_five_elements_is_a_phase_slip_naming_the_elements_needed():
    res = resolution(twisted_frames(3.0, 5), np.linspace(0, 1, 6))
    assert res.phase_slip and not res.resolved
    # 216 deg per element: 20 elements (54 deg) is the first doubling below 90 deg
    assert res.elements_needed == 20
    assert "phase slip" in res.problem() and "20 elements" in res.problem()


def test_a_sign_flip_of_one_node_is_a_slip_though_the_frames_agree():
    q = twisted_frames(0.1, 20)
    q[11:] *= -1  # the same frames, a whole turn absorbed between nodes 10 and 11
    res = resolution(q, np.linspace(0, 1, 21))
    assert res.worst_element == 10 and res.phase_slip
    assert res.max_rotation == pytest.approx(2 * math.pi - 2 * math.pi * 0.1 / 20, abs=1e-9)


def test_elements_needed_doubles_until_resolved():
    assert elements_needed(10, 0.5) == 10
    assert elements_needed(10, 2.0) == 20
    assert elements_needed(10, 2.0 * MAX_ROTATION + 1e-9) == 40
