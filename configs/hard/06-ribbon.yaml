# HARD: a ribbon-like rod, K1/K2 = 100, clamped at both ends, shortened to 80% and twisted
# by 3 rad. Strong anisotropy couples bending and twist: the rod bends about its soft axis
# and must rotate its cross-section to do so; far from the straight state, no symmetry.
# RIGHT OUTCOME: converged, the Hamiltonian cross-check agreeing, labelled stable (the
# conjugate-point test agreeing).
name: hard-06-ribbon
rod:
  length: 1.0
  stiffness: [100.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.8]
    rotation: {axis: [0, 0, 1], angle: 3.0}
discretisation:
  elements: 300
