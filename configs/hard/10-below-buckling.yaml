# HARD: just below the buckling threshold: a clamped-clamped straight rod, its far end free
# to slide along the axis under a dead compression of 0.99 times the Euler load 4 pi^2 K/L^2.
# The straight state is nearly singular (smallest reduced-Hessian eigenvalue ~ 1% of its
# unloaded value).
# RIGHT OUTCOME: converged to the straight state, labelled stable (see 10-above-buckling).
name: hard-10-below-buckling
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, null]
    rotation: identity
    force: [0, 0, -39.0836]
discretisation:
  elements: 200
