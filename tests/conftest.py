import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

ROOT = Path(__file__).resolve().parents[1]


# result.json variational keys the core issue says users rely on
VARIATIONAL_KEYS = ("status", "elements", "energy", "force", "start_moment", "end_position", "end_quaternion",
                    "iterations", "seconds", "build_seconds", "solve_seconds")


def clamped_clamped(D=0.9, elements=100, L=1.0, K=(1.0, 1.0, 1.0), **extra):
    return {
        "name": "clamped-clamped",
        "rod": {"length": L, "stiffness": list(K)},
        "ends": {
            "start": {"position": [0, 0, 0], "rotation": "identity"},
            "end": {"position": [0, 0, D], "rotation": "identity"},
        },
        "discretisation": {"elements": elements},
        **extra,
    }


def pinned_pinned(D=0.9, elements=100, L=1.0, K=(1.0, 1.0, 1.0)):
    return {
        "name": "pinned-pinned",
        "rod": {"length": L, "stiffness": list(K)},
        "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0, 0, D]}},
        "discretisation": {"elements": elements},
    }


def cantilever(alpha=1.0, elements=100, L=1.0, K=1.0):
    return {
        "name": "cantilever",
        "rod": {"length": L, "stiffness": [K, K, K]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [alpha * K / L**2, 0, 0]}},
        "discretisation": {"elements": elements},
    }


@pytest.fixture
def root():
    return ROOT


def tension_cantilever(T=2500.0, beta=1.0, elements=400, L=1.0, K=1.0, **extra):
    """A cantilever in strong tension: L sqrt(T/K) = 50 at the defaults."""
    import numpy as np

    return {
        "name": "tension-cantilever",
        "rod": {"length": L, "stiffness": [K, K, K]},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                 "end": {"force": [float(T * np.sin(beta)), 0.0, float(T * np.cos(beta))]}},
        "discretisation": {"elements": elements},
        **extra,
    }


def natural_helix(elements=100, uhat=(2.0, 0.0, 1.5), L=3.0, K=(1.0, 1.3, 0.8)):
    return {
        "name": "natural-helix",
        "rod": {"length": L, "stiffness": list(K), "intrinsic_strains": list(uhat)},
        "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}},
        "discretisation": {"elements": elements},
    }


# Fuzz tests replay the same examples in CI (a red build must mean a regression, not a new
# random draw); HYPOTHESIS_PROFILE=explore searches widely.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", max_examples=2000, derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
