# A heavy cantilever: clamped horizontally (its tangent along +x) at s = 0, sagging under its
# own weight w L^3/K = 3 and a dead tip load of 1 downwards; n(s) = F + w (L - s) e_z.
# tests/test_configs.py pins the tip against an independent solution of the planar Kirchhoff
# equations (scipy's solve_bvp with the force known in closed form): (0.82108, 0, -0.52574).
name: heavy-cantilever
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: {axis: [0, 1, 0], angle: 1.5707963267948966}   # d3 = +x
  end:
    force: [0, 0, -1.0]
loads:
  gravity: {weight_per_length: 3.0, direction: [0, 0, -1]}
discretisation:
  elements: 100
