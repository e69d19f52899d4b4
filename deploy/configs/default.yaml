# Default design: best_robust_m002 from the design optimiser (docs/workspace.md): inside the
# full workspace at all 16 corners of ±15° (θx, θy, θz) and ρ 20-35° with margin >= 0.02.
name: best_robust_m002
units: mm
frame:
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:
  Q1: [350, -349.7588493, -169.5022711]
  Q2: [-350, -349.7588493, -169.5022711]
  Q3: [350, -349.980361, 153.1665794]
  Q4: [-350, -349.980361, 153.1665794]
  Q5: [350, 91.48576252, -8.579581939]
  Q6: [-350, 91.48576252, -8.579581939]
  Q7: [0, 350, 227.2056307]
  Q8: [0, 350, -243.1008918]
passive: {l9: 49.90455281, l11: 50.09805757, l13: 170.057138, l14: 194.2492333, l16: 172.4050192, l17: 196.7372772}
finger_radius: 70
tension: {min: 0.5, max: 50}
rho_range_deg: [20, 35]
centre: [0, -40, -10]
