# 150 m radius skid pan of thesis Sec 6.3.2 (Fig 6.11a, Table 6.4), right-hand: 3 m/s^2 up to
# a steady 40 m/s, then 3 m/s^2 down to 20 m/s. The profile starts at 17 m/s so that it passes
# 20 m/s at t1 = 1.0 s and 30 m/s at t2 = 4.4 s while accelerating, as in Table 6.4; the
# deceleration starts at 12.8 s so that it passes 30 m/s at t4 = 16.0 s and 20 m/s at
# t5 = 19.4 s. Run: lsd-ocp sim tracks/manoeuvres/skid_pan.yaml
name: skid_pan
description: 150 m skid pan, +-3 m/s^2 speed phases (thesis Sec 6.3.2)
vehicle: ../../configs/rwd_touring_car.yaml
path: ../sources/skid_pan.yaml
speed:
  kind: time
  time:  [0.0, 7.667, 12.8, 19.467, 21.0]   # s
  speed: [17.0, 40.0, 40.0, 20.0, 20.0]     # m/s
sim:
  step: 0.01              # s, driver sample time
  linearise_every: 0.1    # s (Sec 6.3.2)
  duration: 21.0          # s
  check_times: [1.0, 4.4, 10.0, 16.0, 19.4]   # Table 6.4 time points t1..t5
