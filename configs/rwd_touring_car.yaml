# RWD touring car of thesis Table D.2 (Chapters 5-7), with the plate LSD of Table 3.1.
# SI units unless a key carries a unit suffix. Values the thesis does not give are marked
# "(lsd-ocp default)" and documented in docs/parameters.md.
name: rwd_touring_car
description: RWD saloon racing car, thesis Table D.2; plate LSD of Table 3.1

vehicle:
  mass: 1200.0                   # kg
  a: 1.35                        # m, front axle to CG
  b: 1.40                        # m, rear axle to CG
  wheelbase: 2.75                # m (checked against a + b)
  track_front: 1.65              # m
  track_rear: 1.65               # m
  cg_height: 0.45                # m
  roll_centre_height_front: 0.02 # m
  roll_centre_height_rear: 0.09  # m
  roll_distribution_front: 0.6   # R_sf
  roll_distribution_rear: 0.4    # R_sr
  yaw_inertia: 1700.0            # kg m^2
  wheel_inertia: 1.75            # kg m^2
  rolling_radius_front: 0.30     # m; Table D.2 prints "wheel diameter 0.6 m" (a radius typo)
  rolling_radius_rear: 0.30      # m
  min_wheel_load: 1.0e-3         # N, wheel-lift floor (Sec 4.1.2)

drivetrain:
  layout: rwd
  engine:
    inertia: 0.05                # kg m^2 (Table D.2)
    # 2.0 l turbo touring-car engine, full-load torque (lsd-ocp default): 430 Nm plateau,
    # then a flat 215 kW (Table 7.1) from 5000 rpm to the rev limit
    torque_curve:
      speed_rpm: [1000, 2000, 3000, 4000, 5000, 6000, 7000, 7500]
      torque:    [180,  290,  390,  430,  411,  342,  293,  274]
    max_speed_rpm: 7500          # rev limit (lsd-ocp default)
  gearbox:                       # overall ratios incl. final drive (lsd-ocp default)
    ratios: [10.22, 7.63, 6.06, 4.97, 4.20, 3.64]
    shift_speeds: [21.0, 28.5, 35.5, 43.5, 51.5]   # m/s
    shift_gain: 10.0             # s/m, Eq 4.14

brakes:
  max_torque: 5000.0             # Nm (Table D.2)
  front_bias: 0.65               # B_f

aero:
  drag_coefficient: 0.36         # C_d (Table D.2)
  frontal_area: 2.4              # m^2
  air_density: 1.225             # kg/m^3
  downforce_coefficient: 0.0     # the thesis car has no downforce

tyre: tyres/racing_slick.yaml
differential: diffs/plate.yaml

limits:                          # Table 7.1 (transient problem)
  load_lag: 0.2                  # s
  max_power: 215000.0            # W
  max_torque_rate: 10000.0       # Nm/s
  max_bias_rate: 20000.0         # Nm/s; lsd-ocp T_bias = 2 x the T_lock of Eq 7.3
  max_steer_deg: 20.0
  max_steer_rate_deg: 100.0
  drive_split_rear: 1.0
