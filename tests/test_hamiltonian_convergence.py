"""The variational-Hamiltonian differences, and the discrete balance residual and H drift of
the variational solution, fall like h^2 (the declared order), fitted over a mesh sequence."""

import numpy as np
import pytest
from conftest import cantilever, clamped_clamped

import rodopt
from rodopt.scene import build_scene
from rodopt.variational.elements import ORDER

NS = np.array([100, 200, 400])


def fitted_order(values):
    return -np.polyfit(np.log(NS), np.log(values), 1)[0]


@pytest.fixture(scope="module", params=["clamped-clamped", "cantilever"])
def sequence(request):
    make = {"clamped-clamped": lambda N: clamped_clamped(0.7, elements=N), "cantilever": lambda N: cantilever(2.0, elements=N)}
    out = []
    for N in NS:
        d = rodopt.solve(build_scene(make[request.param](int(N)))).to_dict()
        assert d["comparison"]["agreement"]["verdict"] == "agree"
        out.append(d)
    return request.param, out


@pytest.mark.parametrize("key", ["max_position_difference", "max_rotation_difference", "start_moment_difference",
                                 "force_difference"])
def test_differences_fall_like_h2(sequence, key):
    name, runs = sequence
    values = [d["comparison"][key] for d in runs]
    if name == "cantilever" and key == "force_difference":
        pytest.skip("a dead load: n = F in both formulations by construction, nothing converges")
    assert fitted_order(values) == pytest.approx(ORDER, abs=0.05)
    # the shooting solution is the same on every mesh: its own error is far below
    assert max(abs(runs[0]["hamiltonian"]["energy"] - d["hamiltonian"]["energy"]) for d in runs) < 1e-10


def test_discrete_balance_residual_and_H_drift_fall_like_h2(sequence):
    _, runs = sequence
    for values in ([d["comparison"]["balance_residual"]["variational"] for d in runs],
                   [d["comparison"]["fixed_frame_balance_residual"]["variational"] for d in runs],
                   [d["comparison"]["integrals_drift_by_solution"]["H"]["variational"] for d in runs]):
        assert fitted_order(values) == pytest.approx(ORDER, abs=0.05)
    # along the Hamiltonian trajectory, measured on its samples: the integrated fixed-frame
    # balance is exact between any two samples (it holds to the integrator's error), the body
    # form by centred differences of the samples carries the difference formula's h^2
    assert max(d["comparison"]["fixed_frame_balance_residual"]["hamiltonian"] for d in runs) < 1e-9
    values = [d["comparison"]["balance_residual"]["hamiltonian"] for d in runs]
    assert fitted_order(values) == pytest.approx(ORDER, abs=0.05)
