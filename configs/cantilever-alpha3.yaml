# The large-deflection cantilever of Bisshopp & Drucker (1945): a dead tip force
# perpendicular to the clamp, alpha = P L^2/K = 3. `rodopt study` measures against the
# closed form named in reference:.
name: cantilever-alpha3
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start: {position: [0, 0, 0], rotation: identity}
  end: {force: [3.0, 0, 0]}
discretisation:
  elements: 200
reference: {kind: bisshopp-drucker, alpha: 3}
