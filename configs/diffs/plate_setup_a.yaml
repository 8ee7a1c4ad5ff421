# Thesis Table 6.5, setup A: benign (60/60 deg ramps). Parameters the table does not list
# (nabla_pp, T_pg, mu_r, geometry, friction) are those of Table 3.1 / the plate.yaml defaults.
type: plate
ramp_angle_drive_deg: 60
ramp_angle_coast_deg: 60
friction_faces: 16
positive_preload: 20              # Nm
negative_preload_drive: 0         # Nm
preload_gradient: 0.05
transition_gain: 1.5
