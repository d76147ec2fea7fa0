# HARD: the same end frame reached by the angles a and a + 2 pi (see 04-same-frame-a-plus-2pi).
# The clamp frames are identical; the Euler parameters are q and -q, and the boundary value
# problems differ (SO(3) is doubly covered): a twisted rod cannot untwist by 2 pi.
# RIGHT OUTCOME: both converge, to distinct equilibria (different energy, twist and force)
# with identical end frames; both labelled stable.
name: hard-04-same-frame-a
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.9]
    rotation: {axis: [0, 0, 1], angle: 1.0}
discretisation:
  elements: 200
