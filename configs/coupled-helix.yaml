# A strip whose bending about d1 and its twist are coupled: a full symmetric positive-definite
# stiffness matrix, K13 = 0.5. Clamped at s = 0, its far end is turned by 2 rad about the
# eigen-axis a of K in the d1-d3 plane (67.5 degrees from d1: tan(2 phi) = 2 K13/(K11 - K33)),
# with eigenvalue lambda = 1.5 + sqrt(0.5) = 2.2071. The strains are then uniform, u = 2 a/L,
# the moment m = lambda u constant along a, and the rod a helix about a. Turned about d1
# instead, the coupling would twist it: the uniform shape belongs to the eigen-axes only.
name: coupled-helix
rod:
  length: 1.0
  stiffness: [[1.0, 0.0, 0.5],
              [0.0, 3.0, 0.0],
              [0.5, 0.0, 2.0]]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    rotation: {axis: [0.38268343236509, 0, 0.92387953251129], angle: 2.0}
discretisation:
  elements: 100
