# The photographed centre line and a tip position measured to 0.25 mm (scripts/make_fit_data.py):
# the tip's weight is (0.5 mm / 0.25 mm)^2 = 4 times a photographed point's.
points: filament-photo.csv
end:
  position: [0.108972, 0.0, 0.159696]
weights: {points: 1.0, position: 4.0}
