# A straight cantilever under a growing compressive dead load at its free end: stable below
# Euler's load P L^2/K = pi^2/4 and unstable above it (two bending planes: two eigenvalues
# cross together). `rodopt sweep configs/sweeps/euler-cantilever.yaml`
name: euler-cantilever
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [0, 0, 0]}
discretisation:
  elements: 64
sweep:
  param: ends.end.force[2]
  to: -3.2
  steps: 4
