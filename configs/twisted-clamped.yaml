# A straight rod clamped at both ends under tension, its far clamp turned by 6 rad about
# the axis; the far end may slide along the axis (z free) under a dead tension of 2.
# Below the critical twist it stays straight with uniform twist: m3 = K3 * 6 / L = 3.6.
name: twisted-clamped
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 0.6]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, null]
    rotation: {axis: [0, 0, 1], angle: 6.0}
    force: [0, 0, 2.0]
discretisation:
  elements: 100
