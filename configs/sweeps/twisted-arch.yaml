# Turning one clamp of a buckled arch (ends 40 % of the length apart) about the chord: the
# arch snaps. Under rotation control the branch turns back at a fold near 7.24 rad, runs back
# unstable to a second fold at 4 pi minus the first, and goes on stable.
# `rodopt sweep configs/sweeps/twisted-arch.yaml`
name: twisted-arch
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {position: [0, 0, 0.4], rotation: {axis: [0, 0, 1], angle: 0.0}}
discretisation:
  elements: 40
sweep:
  param: ends.end.rotation.angle
  to: 7.5
  steps: 9
  response: end_moment[2]
