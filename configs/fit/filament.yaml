# A filament 0.2 m long clamped at its base (SI units: m, N), bent by a known dead tip load
# of 0.3 N across it. Its bending stiffness is what a photograph of the bent shape should
# tell (rodopt fit configs/fit/filament.yaml --data configs/fit/filament-data.yaml
# --free "rod.stiffness[1]"); the stiffness below, 4e-3 N m^2, is the starting guess.
# The data (filament-photo.csv: 25 points of the centre line without arc length, as a photo
# gives them, each coordinate with 0.5 mm of noise; and a tip position measured separately
# to 0.25 mm) were made by scripts/make_fit_data.py from the model at EI = 5e-3 N m^2:
# the fit must find that within its standard error.
name: filament
rod:
  length: 0.2
  stiffness: [4.0e-3, 4.0e-3, 3.0e-3]
ends:
  start:
    position: [0, 0, 0]
    rotation: identity
  end:
    force: [0.3, 0, 0]
discretisation:
  elements: 40
