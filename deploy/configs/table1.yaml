# The paper's Table I in the reading of MODEL.md §7 (Q1 = (350, P1, P2), Q3 = (350, P3, P4),
# Q5 = (350, P5, P6), Q2/Q4/Q6 mirrored at x = -350, Q7 = (0, 350, P7), Q8 = (0, 350, P8)).
# In this reading the centre pose lies just outside the full workspace (see docs/model.md).
name: table1
units: mm
frame:
  min: [-350, -350, -320]
  max: [350, 350, 320]
anchors:
  Q1: [350, -350, 320]
  Q2: [-350, -350, 320]
  Q3: [350, -350, -320]
  Q4: [-350, -350, -320]
  Q5: [350, 0, -60]
  Q6: [-350, 0, -60]
  Q7: [0, 350, 320]
  Q8: [0, 350, -320]
passive: {l9: 54, l11: 69, l13: 108, l14: 145, l16: 91, l17: 148}
finger_radius: 70
tension: {min: 0.5, max: 50}
rho_range_deg: [20, 35]
centre: [0, -40, -10]
