# Plate LSD of the thesis' Chapter 5-7 vehicle: the rig unit of plate.yaml (Table 3.1, Table 3.2
# friction) with the one clutch parameter the thesis leaves out identified from Fig 5.9
# (scripts/identify_clutch.py, docs/differential.md "Vehicle differential"): both clutch radii
# are the rig's 70.0 / 89.4 mm scaled by s = 0.1556, at the rig's R_rr = 44.49 mm. That makes
# the ramp gradient nabla_r (Eq 3.43) 0.156 of the rig's; preloads are torques and unchanged.
type: plate
ramp_angle_drive_deg: 30          # theta_rd (Table 3.1)
ramp_angle_coast_deg: 45          # theta_rc
friction_faces: 12                # z_f
positive_preload: 150             # T_pp, Nm (at the 40 rpm reference friction)
preload_gradient: 0.05            # nabla_pp
negative_preload_drive: 50        # T_np of the drive ramp, Nm (threshold input torque)
negative_preload_coast: 0         # Nm
transition_gain: 1.5              # T_pg
ramp_friction: 0.13               # mu_r, ramp-crosspin
ramp_contact_radius_mm: 44.49     # R_rr, the rig's (Table 3.7 with Eq 3.51)
clutch_inner_radius_mm: 10.89     # r_c1 = 0.1556 x 70.0 mm  \ identified (Fig 5.9):
clutch_outer_radius_mm: 13.91     # r_c2 = 0.1556 x 89.4 mm  / (2/3)K/R_rr = 0.280 (rig 1.80)
clutch_friction:
  model: speed                    # Eq 3.44, slip speed in rpm; Table 3.2 coefficients
  reference_slip_speed_rpm: 40
lag_time_constant: 0.05           # tau, s (Eq 3.52)
