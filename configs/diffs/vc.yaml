# Viscous coupling of thesis Table 3.10 (Sec 3.5). R_i and R_o are not given in the thesis;
# 30/45 mm give 310 Nm at 50 rpm and 80 degC, over the 250 Nm of Sec 3.6 (docs/differential.md).
type: viscous
shear_faces: 28                   # z_s
base_viscosity_kSt: 300           # nu_0 at reference_temperature
reference_temperature_degC: 25    # theta_s0 (Eq 3.56 uses kelvin; converted)
plate_separation_mm: 0.13         # s_v
geometry_factor: 0.86             # K_a
temperature_viscosity_constant: 0.18   # A_sv (Table 3.10; the 2.12 of Fig 3.19 clashes)
critical_shear_rate_low: 50       # 1/s at 25 degC (Fig 3.19)
critical_shear_rate_high: 200     # 1/s at 80 degC (Fig 3.19)
critical_shear_temperature_low_degC: 25
critical_shear_temperature_high_degC: 80
shear_viscosity_slope: -0.565     # m_sf
density: 970                      # kg/m^3
fluid_mass: 0.043                 # kg
specific_heat: 1500               # J/(kg K)
inner_radius_mm: 30               # R_i (lsd-ocp default)
outer_radius_mm: 45               # R_o (lsd-ocp default)
operating_temperature_degC: 80    # static model; initial fluid temperature of the dynamic one
