"""Closed-form solutions of the rod equations, as functions of plain numbers.

Numerics only, and nothing of rodopt: a scene is matched to one of them by
``rodopt.scene.reference``, and a solution's errors against it are measured in
``rodopt.study.reference_errors``. Each is derived in ``docs/THEORY.md`` ("Classical
references"); the energies and tip values not written there are derived in the modules
from the first integral of the planar elastica, K theta'^2/2 + n.d3 = const (the
Hamiltonian H of 7.158 restricted to a plane). Conventions: scipy's parameter m = k^2; the
planar solutions lie in a canonical frame, rod along +e_z, bending toward +e_x.
"""

from importlib import import_module
from typing import TYPE_CHECKING

# Each name is imported from its module on first use: the summary of every solve reads
# helix_frames, and the elliptic functions' scipy.special would cost its first call 30 ms.
_MODULES = {"bisshopp_drucker": "cantilever", "elastica_clamped_clamped": "elastica", "elastica_parameter": "elastica",
            "elastica_pinned_pinned": "elastica", "incomplete_e": "elliptic", "incomplete_f": "elliptic",
            "helix_frames": "helix"}

if TYPE_CHECKING:
    from .cantilever import bisshopp_drucker
    from .elastica import elastica_clamped_clamped, elastica_parameter, elastica_pinned_pinned
    from .elliptic import incomplete_e, incomplete_f
    from .helix import helix_frames


def __getattr__(name: str):
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_MODULES[name]}", __name__), name)
    globals()[name] = value
    return value


__all__ = ["bisshopp_drucker", "elastica_clamped_clamped", "elastica_parameter", "elastica_pinned_pinned",
           "helix_frames", "incomplete_e", "incomplete_f"]
