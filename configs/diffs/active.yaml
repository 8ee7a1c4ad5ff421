# Active (hydraulically actuated) clutch LSD, thesis Sec 5.7 (Eq 5.18-5.20): the clutch
# pressure is a control input, bounded to 0..200 bar. The thesis gives no clutch data; the
# clutch is the plate.yaml one and the piston gives 3.1 kNm at 200 bar (docs/differential.md).
type: active
piston_area: 1.5e-3               # H_a, m^2 (lsd-ocp default)
friction_faces: 12                # z_f
clutch_inner_radius_mm: 70.0
clutch_outer_radius_mm: 89.4
clutch_friction:
  model: speed                    # Eq 3.44 (Table 3.2); capacity stays linear in pressure
pressure_min_bar: 0
pressure_max_bar: 200             # H_pmax (Eq 5.20)
