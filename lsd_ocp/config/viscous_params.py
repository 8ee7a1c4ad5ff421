"""Viscous-coupling parameters (thesis Sec 3.5, defaults: Table 3.10).

The resolved SI parameters a viscous config gives (:class:`ViscousParams`); the viscosity,
shear torque and heating laws that use them are :mod:`lsd_ocp.models.viscous`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["KELVIN", "ViscousParams"]

#: 0 degC in kelvin.
KELVIN = 273.15

@dataclass(frozen=True)
class ViscousParams:
    """Resolved SI parameters of a viscous coupling (defaults: thesis Table 3.10).

    Attributes
    ----------
    shear_faces : float
        Number of shear surfaces z_s [1].
    base_viscosity : float
        Kinematic viscosity nu_0 at the reference temperature [m^2/s] (300 kSt = 0.3 m^2/s).
    reference_temperature : float
        theta_s0 of Eq 3.56 [K] (25 degC).
    plate_separation : float
        s_v [m].
    geometry_factor : float
        K_a, the share of the face area that shears fluid [1].
    temperature_viscosity_constant : float
        A_sv of Eq 3.56 [1].
    critical_shear_rate_low, critical_shear_rate_high : float
        gamma_b at ``critical_shear_temperature_low/high`` [1/s] (50 and 200, Fig 3.19).
    critical_shear_temperature_low, critical_shear_temperature_high : float
        Temperatures of those two values [K] (25 and 80 degC).
    shear_viscosity_slope : float
        m_sf of Eq 3.57 [1] (-0.565).
    density : float
        rho_v [kg/m^3].
    fluid_mass : float
        m_s [kg].
    specific_heat : float
        c_s [J/(kg K)].
    inner_radius, outer_radius : float
        R_i, R_o of the shear faces [m] (not in the thesis; see docs/differential.md).
    operating_temperature : float
        Fluid temperature of the quasi-static model and initial state of the dynamic one [K].
    """

    shear_faces: float = 28.0
    base_viscosity: float = 0.3
    reference_temperature: float = 25.0 + KELVIN
    plate_separation: float = 0.13e-3
    geometry_factor: float = 0.86
    temperature_viscosity_constant: float = 0.18
    critical_shear_rate_low: float = 50.0
    critical_shear_rate_high: float = 200.0
    critical_shear_temperature_low: float = 25.0 + KELVIN
    critical_shear_temperature_high: float = 80.0 + KELVIN
    shear_viscosity_slope: float = -0.565
    density: float = 970.0
    fluid_mass: float = 0.043
    specific_heat: float = 1500.0
    inner_radius: float = 0.030
    outer_radius: float = 0.045
    operating_temperature: float = 80.0 + KELVIN
