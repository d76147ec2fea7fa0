# Inverse design: which intrinsic curvature makes an unloaded rod, clamped at its foot, take
# the shape of a hook (hook-target.csv: straight for 0.4, then a circular arc of radius 0.2,
# a geometric target, not a rod equilibrium)? Free the second intrinsic strain (u2^: bending
# about d2 = y turns the tangent toward +x) at the six
# breakpoints and fit with a little smoothness:
#   rodopt fit configs/fit/hook.yaml --data configs/fit/hook-target.csv \
#       --free "rod.intrinsic_strains.values[*][1]" --smooth 1e-5
# The table starts flat (a straight rod); the arc's curvature is 1/0.2 = 5.
name: hook
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
  intrinsic_strains:
    s: [0, 0.2, 0.4, 0.6, 0.8, 1.0]
    values: [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
discretisation:
  elements: 40
