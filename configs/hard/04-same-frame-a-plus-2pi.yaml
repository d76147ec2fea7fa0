# HARD: the same end frame as 04-same-frame-a, reached by the angle a + 2 pi (a = 1).
# The clamp frames are identical; the Euler parameters are q and -q, and the boundary value
# problems differ (SO(3) is doubly covered): a twisted rod cannot untwist by 2 pi.
# RIGHT OUTCOME: both converge, to distinct equilibria (different energy, twist and force)
# with identical end frames; both labelled stable.
name: hard-04-same-frame-a-plus-2pi
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.9]
    rotation: {axis: [0, 0, 1], angle: 7.283185307179586}
discretisation:
  elements: 200
