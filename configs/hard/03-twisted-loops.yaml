# HARD: a clamped rod twisted through several full turns until it loops. The end slides
# along the axis under a small tension; the straight twisted state loses stability near
# M L/K = 8.99 (tan x = x at zero tension) and the rod writhes into loops. No self-contact is
# modelled: past the first loop the rod passes through itself (the report says so).
# RIGHT OUTCOME: continuation in the end angle (`rodopt sweep`, section below) follows the
# straight branch to its loss of stability (9.135 rad at this tension, 8.987 without), switches
# to the looped branch and follows it through its folds (0.918 and 11.65 rad) until it closes
# on itself: a loop, stable between the folds on its upper part, so that a laboratory rod
# twisted past 9.135 snaps into a loop. Every point converged and labelled.
name: hard-03-twisted-loops
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, null]
    rotation: {axis: [0, 0, 1], angle: 0.0}
    force: [0, 0, 1.0]
discretisation:
  elements: 120
sweep:
  param: ends.end.rotation.angle
  to: 12.566
  switch_branch: true
  response: end_moment[2]   # about the axis: the same for every member of the counter-spin family
