# Thesis Table 6.5, setup C: setup B plus 225 Nm of drive-side negative preload (Sec 6.4).
# Parameters the table does not list are those of Table 3.1 / the plate.yaml defaults.
type: plate
ramp_angle_drive_deg: 30
ramp_angle_coast_deg: 40
friction_faces: 16
positive_preload: 20              # Nm
negative_preload_drive: 225       # Nm
preload_gradient: 0.05
transition_gain: 1.5
