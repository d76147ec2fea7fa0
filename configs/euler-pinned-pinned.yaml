# Euler buckling, pinned-pinned (ball joints: positions held, rotations free) under end
# shortening to D/L = 0.9: P L^2/K = 4 K(m)^2 (= 10.3926 here). The isotropic rod may spin
# about its axis and turn about the chord: both symmetries are removed by gauges.
name: euler-pinned-pinned
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
  end:
    position: [0, 0, 0.9]
discretisation:
  elements: 200
reference: {kind: elastica, ends: pinned, distance: 0.9}
