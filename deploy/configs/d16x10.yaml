# D16x10 of the shared reference designs (differential evolution on the
# worst-corner full-workspace margin), centre pose well inside the full workspace.
# Same 14-parameter reading as table1.yaml.
name: d16x10
units: mm
frame:
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:
  Q1: [350, -284.2, -204.8]
  Q2: [-350, -284.2, -204.8]
  Q3: [350, -345.2, 259.4]
  Q4: [-350, -345.2, 259.4]
  Q5: [350, 77.0, -8.6]
  Q6: [-350, 77.0, -8.6]
  Q7: [0, 350, 20.2]
  Q8: [0, 350, -54.0]
passive: {l9: 51.0, l11: 58.2, l13: 171.1, l14: 199.9, l16: 158.1, l17: 198.7}
finger_radius: 70
tension: {min: 0.5, max: 50}
rho_range_deg: [20, 35]
centre: [0, -40, -10]
