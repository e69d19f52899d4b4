# The paper's Table I in the reading of docs/model.md §7 (Q1 = (350, P1, P2), Q3 = (350, P3, P4),
# Q5 = (350, P5, P6), Q2/Q4/Q6 mirrored at x = -350, Q7 = (0, 350, P7), Q8 = (0, 350, P8)).
# In this reading the centre pose lies just outside the full workspace (see docs/model.md).
# Keys, types, ranges and units: docs/config.md. Unknown or duplicate keys are errors.
name: table1                   # design label: letters, digits, _ . + - and spaces, at most 64
units: mm                      # mm only (every length below is in mm)
frame:                         # box (mm): each coordinate in [-5000, 5000], min < max on every axis
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:                       # Q1..Q8 (mm): each coordinate in [-5000, 5000], inside the frame box
  Q1: [350, -350, 320]
  Q2: [-350, -350, 320]
  Q3: [350, -350, -320]
  Q4: [-350, -350, -320]
  Q5: [350, 0, -60]
  Q6: [-350, 0, -60]
  Q7: [0, 350, 320]
  Q8: [0, 350, -320]
# passive lengths l9, l11, l13, l14, l16, l17 (mm): each in [1, 1000]; l10 = l9, l12 = l11,
# l15 = l14, l18 = l17; the platform must close over rho_range_deg
passive: {l9: 54, l11: 69, l13: 108, l14: 145, l16: 91, l17: 148}
finger_radius: 70              # mm, in [1, 500], below passive.l14 and passive.l17
tension: {min: 0.5, max: 50}   # N: min in [0.01, 100], max in [0.1, 500], min < max
rho_range_deg: [20, 35]        # deg, each in [1, 89], min <= max
centre: [0, -40, -10]          # mm, each coordinate in [-5000, 5000], inside the frame box
