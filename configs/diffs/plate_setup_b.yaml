# Thesis Table 6.5, setup B: aggressive (30 deg drive, 40 deg coast ramps). Parameters the
# table does not list are those of Table 3.1; the clutch is the vehicle one of vehicle_plate.yaml
# (identified from Fig 5.9, docs/differential.md).
type: plate
ramp_angle_drive_deg: 30
ramp_angle_coast_deg: 40
friction_faces: 16
positive_preload: 20              # Nm
negative_preload_drive: 0         # Nm
preload_gradient: 0.05
transition_gain: 1.5
ramp_contact_radius_mm: 44.49     # vehicle clutch (vehicle_plate.yaml, identified)
clutch_inner_radius_mm: 10.89
clutch_outer_radius_mm: 13.91
