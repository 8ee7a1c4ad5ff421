# Drive x coast ramp angle sweep of QSS lap times on Brands Hatch (thesis Sec 5.4.1,
# Figs 5.6-5.8): both ramps 30-70 deg in 5 deg steps, 81 points.  The plate LSD set up as in
# the figures: 16 friction faces, 80 Nm positive preload, 0 Nm negative preload, with the
# vehicle clutch of configs/diffs/vehicle_plate.yaml (identified from Fig 5.9; the car file's
# plate.yaml is the rig unit of Table 3.1).
# Run: lsd-ocp sweep configs/sweeps/ramp_9x9.yaml   (the benchmark: benchmarks/sweep.py)
name: ramp_9x9
description: drive x coast ramp angles, QSS lap of Brands Hatch (Figs 5.6-5.8)
base: ../rwd_touring_car.yaml
set:
  differential.friction_faces: 16
  differential.positive_preload: 80          # Nm
  differential.negative_preload_drive: 0     # Nm
  differential.clutch_inner_radius_mm: 10.89 # vehicle clutch (vehicle_plate.yaml)
  differential.clutch_outer_radius_mm: 13.91
parameters:
  differential.ramp_angle_drive_deg: {start: 30, stop: 70, step: 5}
  differential.ramp_angle_coast_deg: {start: 30, stop: 70, step: 5}
metric:
  type: qss_lap
  track: ../../tracks/brands_hatch.yaml
  points: 25                 # boundary points per envelope of each point's GG-V map
