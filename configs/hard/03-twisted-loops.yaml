# HARD: a clamped rod twisted through several full turns until it loops. The end slides
# along the axis under a small tension; the straight twisted state loses stability near
# M L/K = 8.99 (tan x = x at zero tension) and the rod writhes into loops. No self-contact is
# modelled: past the first loop the rod passes through itself (the report says so).
# RIGHT OUTCOME: continuation in the end angle (sweep below) follows the branch through its
# folds, every point converged and labelled stable or unstable.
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
