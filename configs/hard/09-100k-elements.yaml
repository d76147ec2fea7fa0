# HARD: 100,000 elements: the default scene (clamped-clamped, shortened to 70% and turned
# half a turn) on a fine mesh. Construction must stay linear in N, the sparse factorisation
# must not fill in (QAMD ordering for the dense chord rows), and rounding in the strains
# (2/h) q_k+1.B q_k puts a floor of ~1e-15 N under Ipopt's dual infeasibility (tol default
# max(1e-10, 1e-14 N) = 1e-9 here).
# RIGHT OUTCOME: converged in under 20 s and 4 GiB, agreeing with the 200-element solution to
# its O(h^2) error; labelled stable (the counter-spin zero mode identified, not counted).
name: hard-09-100k-elements
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 0.7]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, 0, 0.7]
    rotation: {axis: [0, 0, 1], angle: 3.141592653589793}
discretisation:
  elements: 100000
