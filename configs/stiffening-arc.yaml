# A stiffening cable: a quartic bending law W = K w^2/2 + beta w^4/4 in each bending strain
# (rod.energy), clamped at s = 0 with its far end frame turned by 1.5 rad about d1, the end
# free and unloaded. With no force the moment is constant, and the rod takes a circular arc of
# curvature theta/L = 1.5 for every strictly convex W; the bending moment is
# dW/dw1(1.5) = K1 1.5 + beta 1.5^3 = 1.5 + 2 * 3.375 = 8.25, 5.5 times the quadratic rod's.
name: stiffening-arc
rod:
  length: 1.0
  stiffness: [1.0, 3.0, 2.0]
  energy:
    expression: "0.5*(K1*w1**2 + K2*w2**2 + K3*w3**2) + 0.25*beta*(w1**4 + w2**4)"
    parameters: {beta: 2.0}
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    rotation: {axis: [1, 0, 0], angle: 1.5}
discretisation:
  elements: 100
