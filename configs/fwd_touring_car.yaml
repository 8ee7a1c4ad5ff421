# FWD touring car of thesis Table D.1 (Chapter 4 validation car), with the plate LSD of
# Table 3.1. SI units unless a key carries a unit suffix; see docs/parameters.md.
name: fwd_touring_car
description: FWD saloon racing car (BTCC-type), thesis Table D.1; plate LSD of Table 3.1

vehicle:
  mass: 1200.0
  a: 1.022
  b: 1.620
  wheelbase: 2.642
  track_front: 1.55
  track_rear: 1.50
  cg_height: 0.45
  roll_centre_height_front: 0.06
  roll_centre_height_rear: 0.15
  roll_distribution_front: 0.55
  roll_distribution_rear: 0.45
  yaw_inertia: 1700.0
  wheel_inertia: 1.75
  rolling_radius_front: 0.30     # Table D.1 prints "wheel diameter 0.6 m" (a radius typo)
  rolling_radius_rear: 0.30
  min_wheel_load: 1.0e-3

drivetrain:
  layout: fwd
  engine:
    inertia: 0.05
    torque_curve:
      speed_rpm: [1000, 2000, 3000, 4000, 5000, 6000, 7000, 7500]
      torque:    [180,  290,  390,  430,  411,  342,  293,  274]
    max_speed_rpm: 7500
  gearbox:
    ratios: [10.22, 7.63, 6.06, 4.97, 4.20, 3.64]
    shift_speeds: [21.0, 28.5, 35.5, 43.5, 51.5]
    shift_gain: 10.0

brakes:
  max_torque: 5000.0
  front_bias: 0.65

aero:
  drag_coefficient: 0.35         # Table D.1
  frontal_area: 2.4
  air_density: 1.225
  downforce_coefficient: 0.0

tyre: tyres/racing_slick.yaml
differential: diffs/plate.yaml

limits:
  drive_split_rear: 0.0          # FWD: all drive torque on the front axle
