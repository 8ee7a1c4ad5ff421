# Thesis Table 6.5, setup A: benign (60/60 deg ramps). Parameters the table does not list
# (nabla_pp, T_pg, mu_r, friction) are those of Table 3.1; the clutch is the vehicle one of
# vehicle_plate.yaml (identified from Fig 5.9, docs/differential.md).
type: plate
ramp_angle_drive_deg: 60
ramp_angle_coast_deg: 60
friction_faces: 16
positive_preload: 20              # Nm
negative_preload_drive: 0         # Nm
preload_gradient: 0.05
transition_gain: 1.5
ramp_contact_radius_mm: 44.49     # vehicle clutch (vehicle_plate.yaml, identified)
clutch_inner_radius_mm: 10.89
clutch_outer_radius_mm: 13.91
