# Default design: best_robust_m002 from the design optimiser (docs/workspace.md): inside the
# full workspace at all 16 corners of ±15° (θx, θy, θz) and ρ 20-35° with margin >= 0.02.
# Keys, types, ranges and units: docs/config.md. Unknown or duplicate keys are errors.
name: best_robust_m002         # design label: letters, digits, _ . + - and spaces, at most 64
units: mm                      # mm only (every length below is in mm)
frame:                         # box (mm): each coordinate in [-5000, 5000], min < max on every axis
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:                       # Q1..Q8 (mm): each coordinate in [-5000, 5000], inside the frame box
  Q1: [350, -349.7588493, -169.5022711]
  Q2: [-350, -349.7588493, -169.5022711]
  Q3: [350, -349.980361, 153.1665794]
  Q4: [-350, -349.980361, 153.1665794]
  Q5: [350, 91.48576252, -8.579581939]
  Q6: [-350, 91.48576252, -8.579581939]
  Q7: [0, 350, 227.2056307]
  Q8: [0, 350, -243.1008918]
# passive lengths l9, l11, l13, l14, l16, l17 (mm): each in [1, 1000]; l10 = l9, l12 = l11,
# l15 = l14, l18 = l17; the platform must close over rho_range_deg
passive: {l9: 49.90455281, l11: 50.09805757, l13: 170.057138, l14: 194.2492333, l16: 172.4050192, l17: 196.7372772}
finger_radius: 70              # mm, in [1, 500], below passive.l14 and passive.l17
tension: {min: 0.5, max: 50}   # N: min in [0.01, 100], max in [0.1, 500], min < max
rho_range_deg: [20, 35]        # deg, each in [1, 89], min <= max
centre: [0, -40, -10]          # mm, each coordinate in [-5000, 5000], inside the frame box
