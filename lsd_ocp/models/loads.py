"""Normal tyre loads: static, longitudinal and lateral load transfer, aero downforce, lift floor.

Thesis Sec 4.1.2, Eq 4.4-4.11, written with the CG accelerations ``a_x`` and ``a_y`` (the
thesis uses ``U_dot`` and ``U r``; see ``docs/vehicle.md``), plus an optional downforce
``0.5 rho C_L A_f U^2`` split front/rear by ``downforce_balance_front`` (the thesis car has none,
Sec 4.1.10).  SAE axes: ``a_x > 0`` accelerating moves load to the rear; ``a_y > 0`` (a right
turn) moves load to the left wheels 1 and 3.

The raw loads can go negative when a wheel lifts; the model floors them at
``min_wheel_load`` (1e-3 N, Sec 4.1.2) with a smooth maximum of width :data:`EPS_FZ`
(:func:`normal_loads`); :func:`normal_loads_exact` keeps the exact ``max`` for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import casadi as ca

from lsd_ocp.smooth import EPS_FZ, smooth_max

#: Standard gravity [m/s^2].
G = 9.80665

__all__ = [
    "EPS_FZ",
    "G",
    "LoadParams",
    "build_loads",
    "downforce",
    "lateral_transfer",
    "load_params",
    "longitudinal_transfer",
    "normal_loads",
    "normal_loads_exact",
    "normal_loads_raw",
    "static_loads",
]


@dataclass(frozen=True)
class LoadParams:
    """SI parameters of the load-transfer model.

    Attributes
    ----------
    m : float
        Mass [kg].
    a, b : float
        CG to front / rear axle [m]; ``l = a + b``.
    h_g : float
        CG height [m].
    t_f, t_r : float
        Front / rear track [m].
    h_rf, h_rr, h_rc : float
        Front, rear roll-centre heights and roll-axis height at the CG [m].
    R_sf, R_sr : float
        Front / rear roll-stiffness shares [-].
    rho, C_L, A_f : float
        Air density [kg/m^3], downforce coefficient [-], reference area [m^2].
    beta_f : float
        Front share of downforce [-].
    Fz_min : float
        Wheel-lift floor [N].
    g : float
        Gravity [m/s^2].
    """

    m: float
    a: float
    b: float
    h_g: float
    t_f: float
    t_r: float
    h_rf: float
    h_rr: float
    h_rc: float
    R_sf: float
    R_sr: float
    rho: float
    C_L: float
    A_f: float
    beta_f: float
    Fz_min: float
    g: float = G

    @property
    def l(self) -> float:  # noqa: E743 - thesis symbol
        """Wheelbase [m]."""
        return self.a + self.b


def load_params(car, **values: Any) -> LoadParams:
    """Collect :class:`LoadParams` from a :class:`~lsd_ocp.config.car.CarConfig`.

    ``values`` replace fields by name (SI; numbers or CasADi symbols), e.g. ``m=m_sym`` for the
    transient OCP's car parameters (:func:`lsd_ocp.models.transient.transient_params`).
    """
    ch, ae = car.vehicle, car.aero
    p = LoadParams(
        m=ch.mass, a=ch.a, b=ch.b, h_g=ch.cg_height, t_f=ch.track_front, t_r=ch.track_rear,
        h_rf=ch.roll_centre_height_front, h_rr=ch.roll_centre_height_rear, h_rc=ch.h_rc,
        R_sf=ch.roll_distribution_front, R_sr=ch.roll_distribution_rear,
        rho=ae.air_density, C_L=ae.downforce_coefficient, A_f=ae.frontal_area,
        beta_f=ae.downforce_balance_front, Fz_min=ch.min_wheel_load,
    )
    return replace(p, **values) if values else p


def static_loads(p: LoadParams) -> list[float]:
    """Static wheel loads ``F_z0n`` [N]: ``m g b / (2 l)`` front, ``m g a / (2 l)`` rear."""
    f = p.m * p.g * p.b / (2.0 * p.l)
    r = p.m * p.g * p.a / (2.0 * p.l)
    return [f, f, r, r]


def longitudinal_transfer(ax, p: LoadParams):
    """Longitudinal load transfer per wheel, Eq 4.5: ``h_g m a_x / (2 l)`` [N].

    Added to each rear wheel and subtracted from each front wheel (Eq 4.8-4.11); ``ax`` [m/s^2].
    """
    return p.h_g * p.m * ax / (2.0 * p.l)


def lateral_transfer(ay, p: LoadParams):
    """Front and rear lateral load transfer, Eq 4.6-4.7 [N].

    ``F_zayf = m a_y / t_f (b h_rf / l + R_sf (h_g - h_rc))`` and
    ``F_zayr = m a_y / t_r (a h_rr / l + R_sr (h_g - h_rc))``, with ``ay`` [m/s^2] positive in a
    right turn; added to the left wheels (1, 3) and subtracted from the right wheels (2, 4).
    """
    f = p.m * ay / p.t_f * (p.b * p.h_rf / p.l + p.R_sf * (p.h_g - p.h_rc))
    r = p.m * ay / p.t_r * (p.a * p.h_rr / p.l + p.R_sr * (p.h_g - p.h_rc))
    return f, r


def downforce(U, p: LoadParams):
    """Aerodynamic downforce ``0.5 rho C_L A_f U^2`` [N] (zero for the thesis car)."""
    return 0.5 * p.rho * p.C_L * p.A_f * U * U


def normal_loads_raw(ax, ay, U, p: LoadParams) -> list:
    """Unfloored normal loads F_z1..F_z4, Eq 4.4 and 4.8-4.11 plus downforce [N].

    Parameters
    ----------
    ax, ay : symbol
        CG accelerations used for the quasi-static transfer [m/s^2] (SAE: ``ax`` forward,
        ``ay`` to the right).
    U : symbol
        Forward speed for the downforce [m/s].
    p : LoadParams
        Parameters.
    """
    z0 = static_loads(p)
    dx = longitudinal_transfer(ax, p)
    dyf, dyr = lateral_transfer(ay, p)
    L = downforce(U, p)
    Lf = p.beta_f * L / 2.0
    Lr = (1.0 - p.beta_f) * L / 2.0
    return [
        z0[0] - dx + dyf + Lf,
        z0[1] - dx - dyf + Lf,
        z0[2] + dx + dyr + Lr,
        z0[3] + dx - dyr + Lr,
    ]


def normal_loads(ax, ay, U, p: LoadParams, eps: float = EPS_FZ) -> list:
    """Normal loads with the smooth wheel-lift floor ``smooth_max(F_z, F_zmin, eps)`` [N].

    Over-estimates the exact floor by at most ``eps / 2`` at the lift point and by
    ``~eps^2 / (4 F_z)`` on a loaded wheel (below 0.01 N for 3 kN and ``eps`` = 10 N).
    """
    return [smooth_max(fz, p.Fz_min, eps) for fz in normal_loads_raw(ax, ay, U, p)]


def normal_loads_exact(ax, ay, U, p: LoadParams) -> list:
    """Normal loads with the exact floor ``max(F_z, F_zmin)`` [N] (for comparison)."""
    return [ca.fmax(fz, p.Fz_min) for fz in normal_loads_raw(ax, ay, U, p)]


def build_loads(car, eps: float = EPS_FZ) -> ca.Function:
    """Wrap the load model in a ``casadi.Function`` named ``"loads"``.

    Inputs ``ax``, ``ay`` [m/s^2] and ``U`` [m/s]; outputs ``Fz`` (4, smooth floor) and
    ``Fz_raw`` (4, unfloored) [N], wheel order FL, FR, RL, RR.
    """
    p = load_params(car)
    ax, ay, U = ca.SX.sym("ax"), ca.SX.sym("ay"), ca.SX.sym("U")
    f = ca.Function(
        "loads",
        [ax, ay, U],
        [ca.vertcat(*normal_loads(ax, ay, U, p, eps)), ca.vertcat(*normal_loads_raw(ax, ay, U, p))],
        ["ax", "ay", "U"],
        ["Fz", "Fz_raw"],
    )
    if f.has_free():
        raise RuntimeError(f"loads Function has free symbols: {f.get_free()}")
    return f
