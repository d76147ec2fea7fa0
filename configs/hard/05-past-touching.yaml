# HARD: clamped-clamped compression past the ends touching (D = -0.3 L: the ends have crossed). The elastica is a
# teardrop-like loop; the guess must already be strongly bent.
# RIGHT OUTCOME: converged to the first mode, D/L = 2E(m)/K(m) - 1 = -0.3 with P L^2/K = 16 K(m)^2
# (= 117.53); no contact is modelled (the rod's own crossing is not prevented). Labelled
# UNSTABLE with two negative eigenvalues: out of plane below D/L = 0.3333 and once more where
# the ends cross (configs/sweeps/clamped-arch-shortening.yaml).
name: hard-05-past-touching
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, -0.3]
    rotation: identity
discretisation:
  elements: 400
