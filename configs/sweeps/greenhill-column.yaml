# Greenhill's heavy column (1881): clamped upright at its foot, free at the top, loaded only by
# its own weight. The straight column is stable below w L^3/K = 7.8373 (the first zero of
# J_{-1/3}(2/3 sqrt(w L^3/K))) and unstable above it, in two bending planes at once; the sweep
# locates the change of the Morse index by bisection (h^2 above the exact value on a mesh),
# leaves along the buckling mode and follows the buckled column, which is stable.
# `rodopt sweep configs/sweeps/greenhill-column.yaml`
name: greenhill-column
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {}
loads:
  gravity: {weight_per_length: 7.0, direction: [0, 0, -1]}
discretisation:
  elements: 40
sweep:
  param: loads.gravity.weight_per_length
  to: 9.0
  steps: 4
  switch_branch: true
  response: end_position[2]
