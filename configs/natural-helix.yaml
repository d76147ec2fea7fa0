# A naturally curved and twisted rod, clamped at one end and unloaded: it takes its
# unstressed shape, a helix whose frame turns at the constant body rate u^ about a fixed
# axis (curvature 2, torsion rate 1.5: radius 2/6.25 = 0.32, pitch 2 pi 1.5/6.25 = 1.508).
name: natural-helix
rod:
  length: 6.0
  stiffness: [1.0, 1.3, 0.8]
  intrinsic_strains: [2.0, 0.0, 1.5]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
discretisation:
  elements: 400
reference: {kind: natural-helix}
