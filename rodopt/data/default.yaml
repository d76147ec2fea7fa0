# The built-in scene of `rodopt run`: a rod clamped at both ends, its ends pushed together
# to 70% of its length and the far clamp turned half a turn about the chord, so that it
# buckles out of its plane into a twisted loop.
name: buckled-twisted
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 0.7]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.7]
    rotation: {axis: [0, 0, 1], angle: 3.141592653589793}
discretisation:
  elements: 200
