# 90-degree bend of thesis Sec 7.2.1 (Table 7.2): 100 m straight, 90 deg arc of 30 m radius,
# 100 m straight; 10 m wide (t_l = t_r = 5 m, thesis Table 7.1).
# The thesis does not say which way it turns; it is a right-hander here because Sec 7.2.1
# calls the positive bias T_lock = (T3 - T4)/2 after the apex "inner to outer", which puts the
# rear-left wheel (3) on the outside (docs/tracks.md).
type: segments
segments:
  - straight: 100
  - arc: {radius: 30, angle_deg: 90, direction: right}
  - straight: 100
width: 10
closed: false
transition: 5.0   # m of clothoid easing per joint; keeps length and turning, moves the line ~3 cm
step: 1.0
