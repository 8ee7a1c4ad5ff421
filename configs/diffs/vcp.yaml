# Viscous combined plate (thesis Sec 3.6, Fig 3.22): the plate LSD of Table 3.1 with the
# Table 3.2 friction, plus the viscous coupling of Table 3.10. Self-contained; with the loader
# the sections may also be given as files (plate: plate.yaml, viscous: vc.yaml).
type: vcp
plate:
  ramp_angle_drive_deg: 30
  ramp_angle_coast_deg: 45
  friction_faces: 12
  positive_preload: 150           # Nm
  preload_gradient: 0.05
  negative_preload_drive: 50      # Nm
  transition_gain: 1.5
  ramp_friction: 0.13
  clutch_friction:
    model: speed
viscous:
  shear_faces: 28
  base_viscosity_kSt: 300
  plate_separation_mm: 0.13
  geometry_factor: 0.86
  temperature_viscosity_constant: 0.18
  critical_shear_rate_low: 50
  critical_shear_rate_high: 200
  shear_viscosity_slope: -0.565
  density: 970
  fluid_mass: 0.043
  specific_heat: 1500
  inner_radius_mm: 30
  outer_radius_mm: 45
  operating_temperature_degC: 80
