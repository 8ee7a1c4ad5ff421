"""Viscous coupling (VC): silicone-fluid viscosity, shear torque and heating, thesis Sec 3.5.

Pure functions of CasADi symbols (SX, MX or floats): Eq 3.56 (viscosity against temperature),
Eq 3.57 (shear thinning), Eq 3.58 and 3.66 (shear rate and torque), Eq 3.67-3.68 (adiabatic
heating of the fluid), with the parameters of :class:`lsd_ocp.config.viscous_params.ViscousParams`.
The Function factory lives in :mod:`lsd_ocp.models.differential`.

The VC is taken to couple the two output shafts, so its slip speed is the differential speed
``dw = omega_left - omega_right`` [rad/s].  :func:`vc_torque` returns ``T_vc`` with the sign of
``dw`` (the torque the fluid exerts *against* the relative motion); the differential delivers
``T_bias = -T_vc``.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp.config.viscous_params import ViscousParams
from lsd_ocp.smooth import smooth_max, smooth_min

__all__ = [
    "EPS_VC_TEMPERATURE",
    "vc_critical_shear_rate",
    "vc_effective_radius",
    "vc_shear_rate",
    "vc_temperature_rate",
    "vc_torque",
    "vc_torque_quadrature",
    "vc_viscosity",
    "vc_viscosity_temperature",
]

#: Temperature width of the rounded corners where the critical shear rate stops following the
#: linear 25-80 degC interpolation and is held constant, K.
EPS_VC_TEMPERATURE = 0.25
#: mm^2/s (cSt) per m^2/s: Eq 3.56 is written for viscosities in mm^2/s (Fig 3.19).
_CST = 1.0e6


def vc_viscosity_temperature(theta: Any, params: ViscousParams) -> Any:
    """Zero-shear kinematic viscosity against fluid temperature, Eq 3.56 [m^2/s].

    ``log10(nu) / log10(nu_0) = (theta / theta_0) ** -A_sv`` with nu in mm^2/s and theta in
    kelvin (the relation is not unit-invariant; Fig 3.19 states mm^2/s).

    Parameters
    ----------
    theta : SX, MX or float
        Fluid temperature theta_s [K].
    params : ViscousParams
        Fluid parameters.
    """
    nu0 = params.base_viscosity * _CST
    ln_nu0 = math.log(nu0) if isinstance(nu0, float | int) else ca.log(nu0)  # symbol: ca.log
    ratio = theta / params.reference_temperature
    return ca.exp(ln_nu0 * ratio ** (-params.temperature_viscosity_constant)) / _CST


def vc_critical_shear_rate(theta: Any, params: ViscousParams) -> Any:
    """Critical shear rate gamma_b against fluid temperature [1/s].

    The thesis gives gamma_b at two temperatures only (50 /s at 25 degC and 200 /s at 80 degC,
    Fig 3.19).  lsd-ocp interpolates linearly between them and holds the end values outside
    (corners rounded over :data:`EPS_VC_TEMPERATURE`): extrapolating the rise would make the
    high-shear torque grow as the fluid heats, against the behaviour of Sec 3.5.3.

    Parameters
    ----------
    theta : SX, MX or float
        Fluid temperature [K].
    params : ViscousParams
        Fluid parameters.
    """
    t_lo, t_hi = params.critical_shear_temperature_low, params.critical_shear_temperature_high
    e = EPS_VC_TEMPERATURE / (t_hi - t_lo)
    u = smooth_min(smooth_max((theta - t_lo) / (t_hi - t_lo), 0.0, e), 1.0, e)
    lo, hi = params.critical_shear_rate_low, params.critical_shear_rate_high
    return lo + (hi - lo) * u


def vc_viscosity(shear_rate: Any, theta: Any, params: ViscousParams) -> Any:
    """Apparent kinematic viscosity with shear thinning, Eq 3.56-3.57 [m^2/s].

    ``nu = nu(theta) * (sqrt(gamma^2 + gamma_b^2) / gamma_b) ** m_sf``: even and smooth in the
    shear rate (gamma_b > 0), constant below gamma_b and a power law of slope m_sf above.

    Parameters
    ----------
    shear_rate : SX, MX or float
        Shear rate gamma [1/s] (sign ignored).
    theta : SX, MX or float
        Fluid temperature [K].
    params : ViscousParams
        Fluid parameters.
    """
    g_b = vc_critical_shear_rate(theta, params)
    thinning = (ca.sqrt(shear_rate * shear_rate + g_b * g_b) / g_b) ** params.shear_viscosity_slope
    return vc_viscosity_temperature(theta, params) * thinning


def vc_effective_radius(R_i: float, R_o: float) -> float:
    """Radius at which the shear rate of Eq 3.57 is evaluated [m].

    The r^3-weighted (torque-weighted) mean radius of the annulus,
    ``4/5 (R_o^5 - R_i^5) / (R_o^4 - R_i^4)``; with a single viscosity (Eq 3.66) this matches
    the radially integrated torque to within 1 % for Table 3.10 (see
    :func:`vc_torque_quadrature`).
    """
    return 0.8 * (R_o**5 - R_i**5) / (R_o**4 - R_i**4)


def vc_shear_rate(dw: Any, params: ViscousParams) -> Any:
    """Shear rate ``gamma = dw r_eff / s_v`` of Eq 3.58 at the effective radius [1/s]."""
    r_eff = vc_effective_radius(params.inner_radius, params.outer_radius)
    return dw * r_eff / params.plate_separation


def vc_torque(dw: Any, theta: Any, params: ViscousParams) -> Any:
    """Viscous shear torque T_vc, Eq 3.66 [Nm]; odd in dw and smooth at dw = 0.

    ``T_vc = K_a z_s pi nu rho_v dw / (2 s_v) (R_o^4 - R_i^4)`` with nu from
    :func:`vc_viscosity` at the shear rate of :func:`vc_shear_rate` (which enters only
    squared, so no |.| is needed).

    Parameters
    ----------
    dw : SX, MX or float
        Slip speed of the coupling, omega_left - omega_right [rad/s].
    theta : SX, MX or float
        Fluid temperature [K].
    params : ViscousParams
        Coupling parameters.

    Returns
    -------
    SX, MX or float
        T_vc [Nm] with the sign of dw (the differential delivers ``T_bias = -T_vc``).
    """
    p = params
    nu = vc_viscosity(vc_shear_rate(dw, p), theta, p)
    return (p.geometry_factor * p.shear_faces * math.pi * nu * p.density * dw
            / (2.0 * p.plate_separation) * (p.outer_radius**4 - p.inner_radius**4))


def vc_torque_quadrature(dw: float, theta: float, params: ViscousParams,
                         n_nodes: int = 24) -> float:
    """Shear torque integrated over the radius with the local shear rate, numpy [Nm].

    ``T = K_a z_s 2 pi rho_v dw / s_v * int_Ri^Ro nu(dw r / s_v, theta) r^3 dr`` (Eq 3.62-3.64
    before the single-viscosity step of Eq 3.65) by Gauss-Legendre quadrature; used to check
    the effective-radius choice of :func:`vc_torque`.
    """
    p = params
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    r = 0.5 * (p.outer_radius - p.inner_radius) * x + 0.5 * (p.outer_radius + p.inner_radius)
    nu = np.array([float(vc_viscosity(dw * ri / p.plate_separation, theta, p)) for ri in r])
    integral = 0.5 * (p.outer_radius - p.inner_radius) * np.sum(w * nu * r**3)
    return float(p.geometry_factor * p.shear_faces * 2.0 * math.pi * p.density * dw
                 / p.plate_separation * integral)


def vc_temperature_rate(dw: Any, theta: Any, params: ViscousParams) -> Any:
    """Adiabatic fluid heating ``d theta / dt = dw T_vc / (m_s c_s)``, Eq 3.67-3.68 [K/s].

    ``dw T_vc >= 0`` (shear power), so the fluid only heats; no heat leaves the fluid (valid
    for runs shorter than about 15 s, Sec 3.5.2).
    """
    return dw * vc_torque(dw, theta, params) / (params.fluid_mass * params.specific_heat)
