# HARD: a long rod in strong tension, L sqrt(T/K) = 50 (T = 2500, K = 1, L = 1). The far
# clamp is turned by 0.5 rad about x; the end may move in y and z, pulled along z. Shooting
# sensitivities grow like exp(50) ~ 5e21: single shooting cannot work in double precision.
# RIGHT OUTCOME: converged, stable. Up to exp(-50) the bending is a boundary layer at s = L
# with closed form (first integral K theta'^2/2 = T (1 - cos theta)): end moment
# 2 K lambda sin(a/2) = 24.740, y(L) = -(2/lambda) sin(a/2), z(L) = L - (2/lambda)(1 - cos(a/2));
# multiple shooting agrees; labelled stable.
name: hard-02-long-rod-strong-tension
rod:
  length: 1.0
  stiffness: [1.0, 1.0, 1.0]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    position: [0, null, null]
    rotation: {axis: [1, 0, 0], angle: 0.5}
    force: [0, 0, 2500.0]
discretisation:
  elements: 800
  grading: 0.8
