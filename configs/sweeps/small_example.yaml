# A small sweep that runs in well under a minute: GG envelope area of the RWD touring car at
# 20 and 40 m/s for three drive ramp angles and two friction-face counts (thesis Sec 5.4.2),
# with the vehicle clutch of configs/diffs/vehicle_plate.yaml (identified from Fig 5.9). 8
# faces is the fewest at which a 70 deg ramp still has nabla_r above nabla_pp with that clutch.
# Run: lsd-ocp sweep configs/sweeps/small_example.yaml
name: small_example
description: drive ramp x friction faces, GG area at 20 and 40 m/s
base: ../rwd_touring_car.yaml
set:
  differential.positive_preload: 80          # Nm
  differential.negative_preload_drive: 0     # Nm
  differential.clutch_inner_radius_mm: 10.89 # vehicle clutch (vehicle_plate.yaml)
  differential.clutch_outer_radius_mm: 13.91
parameters:
  differential.ramp_angle_drive_deg: [30, 50, 70]
  differential.friction_faces: {start: 8, stop: 16, step: 8}
metric:
  type: gg_area
  speeds: [20.0, 40.0]       # m/s
  points: 17
