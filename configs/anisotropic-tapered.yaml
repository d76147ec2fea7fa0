# An anisotropic cantilever whose stiffness varies along s (a tapered ribbon: K1 falls from
# 4 to 1, K2 from 1 to 0.25, K3 from 2 to 0.5) with a slight natural twist, loaded by an
# oblique dead tip force. No closed form: the result is pinned against a fine-mesh solve and
# checked against moment balance m(0) = (r(L) - r(0)) x n.
name: anisotropic-tapered
rod:
  length: 1.0
  stiffness:
    s: [0.0, 0.5, 1.0]
    values: [[4.0, 1.0, 2.0], [2.5, 0.625, 1.25], [1.0, 0.25, 0.5]]
  intrinsic_strains: [0.0, 0.0, 0.3]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [0.3, 0.4, -0.2]
discretisation:
  elements: 200
