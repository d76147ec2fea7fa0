"""Closed-form solutions of the rod equations, as functions of plain numbers.

Numerics only, and nothing of rodopt: a scene is matched to one of them by
``rodopt.scene.reference``, and a solution's errors against it are measured in
``rodopt.study.reference_errors``. Each is derived in ``docs/THEORY.md`` ("Classical
references"); the energies and tip values not written there are derived in the modules
from the first integral of the planar elastica, K theta'^2/2 + n.d3 = const (the
Hamiltonian H of 7.158 restricted to a plane). Conventions: scipy's parameter m = k^2; the
planar solutions lie in a canonical frame, rod along +e_z, bending toward +e_x.
"""

from .cantilever import bisshopp_drucker
from .elastica import elastica_clamped_clamped, elastica_parameter, elastica_pinned_pinned
from .elliptic import incomplete_e, incomplete_f
from .helix import helix_frames

__all__ = ["bisshopp_drucker", "elastica_clamped_clamped", "elastica_parameter", "elastica_pinned_pinned",
           "helix_frames", "incomplete_e", "incomplete_f"]
