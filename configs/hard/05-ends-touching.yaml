# HARD: clamped-clamped compression to the ends touching (D = 0). The elastica is a
# teardrop-like loop; the guess must already be strongly bent.
# RIGHT OUTCOME: converged to the first mode, D/L = 2E(m)/K(m) - 1 = 0 with P L^2/K = 16 K(m)^2
# (= 86.14); no contact is modelled (the rod's own crossing is not prevented). Labelled
# UNSTABLE (one negative eigenvalue): with K3 = K1 the planar arch buckles out of its plane
# once D/L < 0.3333 (configs/sweeps/clamped-arch-shortening.yaml).
name: hard-05-ends-touching
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.0]
    rotation: identity
discretisation:
  elements: 400
