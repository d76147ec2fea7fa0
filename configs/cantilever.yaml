# Large-deflection cantilever (Bisshopp & Drucker 1945): clamped at s = 0 along +z, a dead
# force perpendicular to the clamp at the free end, alpha = P L^2/K = 2:
# tip deflection along the force delta/L = 0.493457480397.
name: cantilever
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [2.0, 0, 0]
discretisation:
  elements: 200
reference: {kind: bisshopp-drucker, alpha: 2}
