# HARD: ends held within 1e-6 of the rod length. A naturally curved rod (u1^ = pi: a
# semicircle when free) between ball joints is pulled nearly straight: the tension is
# enormous (T L^2/K ~ 2.9e4, L sqrt(T/K) ~ 170) and the bending sits in boundary layers of
# width ~ L/170 at the ends. Ipopt must move the chord multiplier from 0 to 3e4 (full dual
# steps), the mesh is graded toward the ends, and single shooting is hopeless.
# RIGHT OUTCOME: converged, nearly straight, stable; T agrees with small-deflection theory
# (pi^2 L/(2 lambda^3) = 1e-6, T = lambda^2 K = 28978) to the size of the neglected terms
# (kappa0/lambda)^2 ~ 3e-4; the chord rotation is gauged (a zero mode, not instability);
# multiple shooting agrees.
name: hard-01-nearly-straight-tension
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
  intrinsic_strains: [3.141592653589793, 0.0, 0.0]
ends:
  start:
    position: [0, 0, 0]
  end:
    position: [0, 0, 0.999999]
discretisation:
  elements: 1000
  grading: 0.8
