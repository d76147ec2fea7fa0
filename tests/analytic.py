"""Closed-form references for the tests: the library's (rodopt.references), one copy.

Conventions: clamp frames along +z; the buckled elastica lies in the x-z plane bending
toward +x; scipy's parameter m = k^2.
"""

from rodopt.references import (  # noqa: F401
    bisshopp_drucker,
    elastica_clamped_clamped,
    elastica_parameter,
    elastica_pinned_pinned,
    helix_frames,
    incomplete_e,
    incomplete_f,
)
