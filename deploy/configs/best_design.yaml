# Design found by `cdhd design` (differential evolution, seed 4, 22680 evaluations, 483 s).
# Target box: theta_x, theta_y +-15 deg, theta_z +-15 deg, rho 20-35 deg.
# P1..P14: -349.72 -173.14 -349.34 153.28 51.59 -8.12 238.90 -252.90 50.65 50.87 172.76 196.00 175.47 198.78
# Keys, types, ranges and units: docs/config.md. Unknown or duplicate keys are errors.
name: best_design              # design label: letters, digits, _ . + - and spaces, at most 64
units: mm                      # mm only (every length below is in mm)
frame:                         # box (mm): each coordinate in [-5000, 5000], min < max on every axis
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:                       # Q1..Q8 (mm): each coordinate in [-5000, 5000], inside the frame box
  Q1: [350, -349.7228269, -173.1410372]
  Q2: [-350, -349.7228269, -173.1410372]
  Q3: [350, -349.3412419, 153.276974]
  Q4: [-350, -349.3412419, 153.276974]
  Q5: [350, 51.58561553, -8.120263847]
  Q6: [-350, 51.58561553, -8.120263847]
  Q7: [0, 350, 238.9012688]
  Q8: [0, 350, -252.9014793]
# passive lengths l9, l11, l13, l14, l16, l17 (mm): each in [1, 1000]; l10 = l9, l12 = l11,
# l15 = l14, l18 = l17; the platform must close over rho_range_deg
passive: {l9: 50.65300972, l11: 50.87342992, l13: 172.7573924, l14: 195.9962417, l16: 175.4746575, l17: 198.7794947}
finger_radius: 70              # mm, in [1, 500], below passive.l14 and passive.l17
tension: {min: 0.5, max: 50}   # N: min in [0.01, 100], max in [0.1, 500], min < max
rho_range_deg: [20, 35]        # deg, each in [1, 89], min <= max
centre: [0, -40, -10]          # mm, each coordinate in [-5000, 5000], inside the frame box
