# D16x10 of the shared reference designs (differential evolution on the
# worst-corner full-workspace margin), centre pose well inside the full workspace.
# Same 14-parameter reading as table1.yaml.
# Keys, types, ranges and units: docs/config.md. Unknown or duplicate keys are errors.
name: d16x10                   # design label: letters, digits, _ . + - and spaces, at most 64
units: mm                      # mm only (every length below is in mm)
frame:                         # box (mm): each coordinate in [-5000, 5000], min < max on every axis
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:                       # Q1..Q8 (mm): each coordinate in [-5000, 5000], inside the frame box
  Q1: [350, -284.2, -204.8]
  Q2: [-350, -284.2, -204.8]
  Q3: [350, -345.2, 259.4]
  Q4: [-350, -345.2, 259.4]
  Q5: [350, 77.0, -8.6]
  Q6: [-350, 77.0, -8.6]
  Q7: [0, 350, 20.2]
  Q8: [0, 350, -54.0]
# passive lengths l9, l11, l13, l14, l16, l17 (mm): each in [1, 1000]; l10 = l9, l12 = l11,
# l15 = l14, l18 = l17; the platform must close over rho_range_deg
passive: {l9: 51.0, l11: 58.2, l13: 171.1, l14: 199.9, l16: 158.1, l17: 198.7}
finger_radius: 70              # mm, in [1, 500], below passive.l14 and passive.l17
tension: {min: 0.5, max: 50}   # N: min in [0.01, 100], max in [0.1, 500], min < max
rho_range_deg: [20, 35]        # deg, each in [1, 89], min <= max
centre: [0, -40, -10]          # mm, each coordinate in [-5000, 5000], inside the frame box
