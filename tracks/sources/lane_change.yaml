# Lane change of thesis Sec 7.2.2 (Table 7.3): a 100 m straight, then 25 m radius turns
# separated by 25 m straights; 10 m wide (thesis Table 7.1).
# The thesis gives no turn angles. Chosen: right 90 deg, left 180 deg, right 90 deg (net heading
# change 0, 307.1 m in all). This puts the right-to-left change of direction at ~152 m and the
# left-to-right one at ~243-268 m, where Sec 7.2.2 reports them (160 m, 245-260 m), makes the
# first bend a right-hander as the thesis says, and gives a length that fits its ~11.8 s
# manoeuvre times at the 20-30 m/s speeds of Fig 7.9 (docs/tracks.md).
type: segments
segments:
  - straight: 100
  - arc: {radius: 25, angle_deg: 90, direction: right}
  - straight: 25
  - arc: {radius: 25, angle_deg: 180, direction: left}
  - straight: 25
  - arc: {radius: 25, angle_deg: 90, direction: right}
width: 10
closed: false
transition: 5.0   # m of clothoid easing per joint (see bend_90.yaml)
step: 1.0
