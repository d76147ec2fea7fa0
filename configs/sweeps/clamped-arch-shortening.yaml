# Pushing the ends of a clamped isotropic rod together, down to and past the ends touching:
# the planar first mode (P L^2/K = 16 K(m)^2) loses stability out of its plane near
# D/L = 0.3333 (K3 = K1; Richardson on 20 to 160 elements, no closed form known to us), and
# once more where the ends cross (D = 0).
# `rodopt sweep configs/sweeps/clamped-arch-shortening.yaml`
name: clamped-arch-shortening
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {position: [0, 0, 0.9], rotation: identity}
discretisation:
  elements: 80
sweep:
  param: ends.end.position[2]
  to: -0.4
  steps: 10
  method: natural
  response: force[2]
