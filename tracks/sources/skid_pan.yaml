# Skid pan of thesis Sec 6.3.2 (Table 6.4): a constant-radius circle of 150 m, one closed lap
# (942.5 m; the curvature and width functions are periodic, so a run may go round many times).
# Direction and width are not given in the thesis: right-hand (clockwise), 10 m wide as the
# Chapter 7 tracks (Table 7.1).
type: segments
segments:
  - arc: {radius: 150, angle_deg: 360, direction: right}
width: 10
closed: true
step: 1.0
