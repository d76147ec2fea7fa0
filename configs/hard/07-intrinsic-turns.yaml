# HARD: strong intrinsic curvature, u^ = (20, 0, 5): 3.3 natural turns of a tight helix
# (radius 0.047), pulled at its free end by a dead tension of 5. The frame rotates by about
# 21 rad along the rod; a coarse mesh aliases the turns.
# RIGHT OUTCOME: converged, a stretched helix; m(0) = (r(L) - r(0)) x n exactly balanced;
# the Hamiltonian cross-check agreeing; labelled stable.
name: hard-07-intrinsic-turns
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
  intrinsic_strains: [20.0, 0.0, 5.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [0, 0, 5.0]
discretisation:
  elements: 400
