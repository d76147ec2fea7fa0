# HARD: stiffness with a 100x jump at s = 0.5 and intrinsic strains with a jump at s = 0.3:
# a cantilever whose outer half is stiff, with a kink of natural curvature, under a tip load.
# Curvature jumps where the stiffness does; a shooting integrator must stop at the jumps.
# RIGHT OUTCOME: converged; the jumps fall on nodes, so the error stays O(h^2); moment
# balance m(0) = (r(L) - r(0)) x n; the Hamiltonian cross-check agreeing; labelled stable.
name: hard-08-jumps
rod:
  length: 1.0
  stiffness:
    s: [0.0, 0.5, 0.5, 1.0]
    values: [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [100.0, 100.0, 100.0], [100.0, 100.0, 100.0]]
  intrinsic_strains:
    s: [0.0, 0.3, 0.3, 1.0]
    values: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [5.0, 0.0, 1.0], [5.0, 0.0, 1.0]]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [1.0, 0, 0]
discretisation:
  elements: 200
