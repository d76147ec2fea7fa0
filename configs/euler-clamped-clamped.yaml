# Euler buckling, clamped-clamped, under end shortening: the ends held 10% closer than the
# rod length. First mode of the inflectional elastica: D/L = 2E(m)/K(m) - 1,
# P L^2/K = 16 K(m)^2 (= 41.5703 here), end moment 8 k K(m) K/L.
name: euler-clamped-clamped
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.9]
    rotation: identity
discretisation:
  elements: 200
reference: {kind: elastica, ends: clamped, distance: 0.9}
