# Design found by `cdhd design` (differential evolution, seed 2, 61880 evaluations, 560 s).
# Target box: theta_x, theta_y +-15 deg, theta_z +-15 deg, rho 20-35 deg; handle length 2h <= 300 mm.
# P1..P14: -349.50 -157.52 -348.80 144.62 58.29 -9.80 262.60 -275.02 51.12 51.42 142.61 163.92 145.53 166.94
# Keys, types, ranges and units: docs/config.md. Unknown or duplicate keys are errors.
name: best_handle300           # design label: letters, digits, _ . + - and spaces, at most 64
units: mm                      # mm only (every length below is in mm)
frame:                         # box (mm): each coordinate in [-5000, 5000], min < max on every axis
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:                       # Q1..Q8 (mm): each coordinate in [-5000, 5000], inside the frame box
  Q1: [350, -349.5024533, -157.5180664]
  Q2: [-350, -349.5024533, -157.5180664]
  Q3: [350, -348.7971632, 144.6226643]
  Q4: [-350, -348.7971632, 144.6226643]
  Q5: [350, 58.28765404, -9.802681615]
  Q6: [-350, 58.28765404, -9.802681615]
  Q7: [0, 350, 262.5961919]
  Q8: [0, 350, -275.0214655]
# passive lengths l9, l11, l13, l14, l16, l17 (mm): each in [1, 1000]; l10 = l9, l12 = l11,
# l15 = l14, l18 = l17; the platform must close over rho_range_deg
passive: {l9: 51.12205859, l11: 51.42042122, l13: 142.6093852, l14: 163.9210338, l16: 145.5274104, l17: 166.9448403}
finger_radius: 70              # mm, in [1, 500], below passive.l14 and passive.l17
tension: {min: 0.5, max: 50}   # N: min in [0.01, 100], max in [0.1, 500], min < max
rho_range_deg: [20, 35]        # deg, each in [1, 89], min <= max
centre: [0, -40, -10]          # mm, each coordinate in [-5000, 5000], inside the frame box
