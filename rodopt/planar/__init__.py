"""The planar model: a scene that lies in one plane, solved with one angle per node.

``solve_planar(scene)`` solves the restriction of the discretisation (7.137) to the frames
exp(theta e/2) q_ref (rodopt.planar.model says when a scene qualifies and why not) by Newton
on its first-order conditions with a tridiagonal-bordered solve (rodopt.planar.newton), and
returns the same VariationalResult the spatial model gives, ``model = "planar"``. The answer
is the spatial model's to rounding (symmetric criticality); its stability is labelled on the
full 3-D second variation (rodopt.planar.spatial), and its cross-check is a planar shooting of
(theta, x, y, m) with n constant (rodopt.planar.shooting).
"""

from .model import Plane, plane_of
from .solve import planar_setup, solve_planar

__all__ = ["Plane", "plane_of", "planar_setup", "solve_planar"]
