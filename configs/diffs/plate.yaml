# Plate (Salisbury) LSD of thesis Table 3.1 with the molybdenum-disc friction of Table 3.2.
# Torques are the full left/right difference (docs/differential.md). Geometry the thesis
# leaves out is backed out of Tables 3.5 and 3.7 (defaults, listed here for clarity).
type: plate
ramp_angle_drive_deg: 30          # theta_rd
ramp_angle_coast_deg: 45          # theta_rc
friction_faces: 12                # z_f
positive_preload: 150             # T_pp, Nm (at the 40 rpm reference friction)
preload_gradient: 0.05            # nabla_pp
negative_preload_drive: 50        # T_np of the drive ramp, Nm (threshold input torque)
negative_preload_coast: 0         # Nm
transition_gain: 1.5              # T_pg
ramp_friction: 0.13               # mu_r, ramp-crosspin
# Table 3.1's "pinion mate friction coefficient 0.10" is the mu_pm of Eq 3.31; it is only used
# when nabla_pp is computed from pinion_mate_geometry (here nabla_pp is given directly).
ramp_contact_radius_mm: 44.49     # R_rr, from Table 3.7 with Eq 3.51
clutch_inner_radius_mm: 70.0      # r_c1 \ with Table 3.2 friction at 40 rpm these
clutch_outer_radius_mm: 89.4      # r_c2 / reproduce Table 3.5 (Eq 3.49)
clutch_friction:
  model: speed                    # Eq 3.44, slip speed in rpm; Table 3.2 coefficients
  reference_slip_speed_rpm: 40    # the rig's test speed (Sec 3.3)
lag_time_constant: 0.05           # tau, s (Eq 3.52)
