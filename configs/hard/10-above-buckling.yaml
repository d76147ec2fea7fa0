# HARD: just above the buckling threshold: a clamped-clamped straight rod, its far end free
# to slide along the axis under a dead compression of 1.01 times the Euler load 4 pi^2 K/L^2.
# The straight state is nearly singular (smallest reduced-Hessian eigenvalue ~ 1% of its
# unloaded value).
# RIGHT OUTCOME: the default start is the buckled first mode (the clamped-clamped elastica,
# lambda L = 4 K(m)), and the answer the stable buckled column a laboratory would see. The
# straight state is still an equilibrium; started straight (initial_guess.amplitude: 0) Ipopt
# finds it, and it must be labelled UNSTABLE (two negative eigenvalues: the isotropic rod can
# buckle in either plane).
name: hard-10-above-buckling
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
    force: [0, 0, -39.8732]
discretisation:
  elements: 200
