# A spring-steel strip clamped at one end with a dead load at its tip, in SI units (m, N, Pa).
# 0.3 m long, 20 mm wide (width along d1 = x), 0.5 mm thick (thickness along d2 = y);
# E = 200 GPa, G = 80 GPa. rodopt derives the stiffnesses from the section:
#   K1 = E I1 = E w t^3 / 12 = 0.0416667 N m^2   (resists the deflection along d2 = y)
#   K2 = E I2 = E t w^3 / 12 = 66.6667 N m^2     (resists the deflection along d1 = x)
#   K3 = G J  = 0.0656163 N m^2                  (Saint-Venant J = 8.20203e-13 m^4; the
#                                                 thin-strip w t^3/3 would be 1.6 % high)
# The tip load, 0.1 N along +y (about a 10 g mass), bends the strip through its thickness:
# alpha = P L^2 / K1 = 0.216. Small-deflection beam theory: tip deflection P L^3 / (3 E I1) =
# 21.600 mm, tip slope P L^2 / (2 E I1) = 0.108 rad, root stress P L c / I1 = 36.0 MPa. The
# large-deflection elastica (Bisshopp & Drucker) gives 21.486 mm, 0.1074 rad, 35.89 MPa (the
# load's lever arm shrinks to 0.29908 m): the beam theory is 0.5 % high here.
name: steel-strip
rod:
  length: 0.3
  section: {shape: rectangle, width: 0.02, thickness: 0.0005}
  material: {youngs_modulus: 2.0e11, shear_modulus: 8.0e10}
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [0, 0.1, 0]
discretisation:
  elements: 200
reference: {kind: bisshopp-drucker}
