"""A circular arc for any strictly convex W (7.148-7.156): a rod clamped at s = 0 whose end
frame is turned by theta about d1, the end position free and unloaded. n = 0, so m is
constant and the strains are too: u = (theta/L, 0, 0) for every W whose gradient vanishes
only at 0 in w2, w3 (here separable laws), with the moment m1 = dW/dw1(theta/L, 0, 0), and the
centre line a circle of radius L/theta in the y-z plane. Both formulations are checked against
it, for a quartic and an exponential (Fung-type) W; the moments are written out by hand."""

import numpy as np
import pytest

import rodopt
from rodopt.scene import build_scene

L, THETA = 1.0, 1.3
K = (1.0, 3.0, 2.0)  # stiff enough across and in twist for the arc to be stable (a bent strip
# under a large moment buckles sideways: with K2 = 2, K3 = 0.8 and beta = 3 both tests find Morse index 1)
LAWS = {
    "quartic": ({"expression": "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*beta*(w1**4 + w2**4 + w3**4)",
                 "parameters": {"beta": 1.0}},
                lambda w: 0.5 * K[0] * w**2 + 0.25 * w**4, lambda w: K[0] * w + w**3),
    "exponential": ({"expression": "0.5*K1/a*(exp(a*w1**2) - 1) + 0.5*K2/a*(exp(a*w2**2) - 1) + 0.5*K3*w3**2",
                     "parameters": {"a": 0.7}},
                    lambda w: 0.5 * K[0] / 0.7 * (np.exp(0.7 * w**2) - 1), lambda w: K[0] * w * np.exp(0.7 * w**2)),
}


def arc(energy, elements, **extra):
    return {"name": "arc", "rod": {"length": L, "stiffness": list(K), "energy": energy},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                     "end": {"rotation": {"axis": [1, 0, 0], "angle": THETA}}},
            "discretisation": {"elements": elements}, **extra}


def circle(s):
    """d3' = u1 d1 x d3 = -u1 d2: from the identity clamp the arc bends toward -y."""
    k = THETA / L
    return np.stack([np.zeros_like(s), -(1 - np.cos(k * s)) / k, np.sin(k * s) / k], -1)


@pytest.mark.parametrize("law", sorted(LAWS))
def test_the_arc_of_any_convex_energy_in_both_formulations(law):
    energy, W1, moment = LAWS[law]
    exact_u = np.array([THETA / L, 0.0, 0.0])
    exact_m = moment(THETA / L)
    errors, hs = [], []
    for N in (10, 20, 40):
        result = rodopt.solve(build_scene(arc(energy, N, solver={"stability": N == 40, "second_opinion": "always"})))
        v = result.variational
        assert v.converged, v.message
        e = v.equilibrium
        # The discrete solution turns by theta/N per element: its strains are (2/h) sin(theta h/2L)
        # exactly, an O(h^2) approximation of theta/L.
        h = L / N
        assert np.allclose(e.extras["u_mid"], [2 / h * np.sin(THETA * h / (2 * L)), 0, 0], atol=1e-9)
        errors.append(max(np.max(np.abs(e.u - exact_u)), np.max(np.abs(e.m - [exact_m, 0, 0])) / exact_m,
                          np.max(np.abs(e.r - circle(e.s)))))
        hs.append(h)
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)
    assert errors[-1] < 2 * (THETA * hs[-1]) ** 2  # (lambda h)^2 with lambda = theta/L

    ham = result.sections["hamiltonian"]
    assert ham.converged, ham.message
    he = ham.equilibrium
    assert np.max(np.abs(he.u - exact_u)) < 1e-10
    assert np.max(np.abs(he.m - [exact_m, 0, 0])) < 1e-10 * exact_m
    assert np.max(np.abs(he.r - circle(he.s))) < 1e-10
    assert np.allclose(he.force, 0, atol=1e-10)
    assert result.sections["cross_check"] == "agree"
    # a clamped arc without load is stable for a convex W, and both tests say so
    st = v.stability
    assert st.stable and st.conjugate["applies"] and st.conjugate["agrees"]
    # the energy reported is int W: for the arc L W(theta/L, 0, 0)
    assert he.energy == pytest.approx(L * W1(THETA / L), rel=1e-10)
    assert v.equilibrium.energy == pytest.approx(L * W1(THETA / L), rel=(THETA * hs[-1]) ** 2)
    d = result.to_dict()
    assert d["constitutive"]["kind"] == "expression" and d["constitutive"]["expression"] == energy["expression"]
