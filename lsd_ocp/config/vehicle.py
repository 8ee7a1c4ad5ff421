"""Schema of the vehicle sections: chassis, drivetrain (engine + gearbox), brakes, aero, limits.

Values default to the RWD touring car of thesis Table D.2 where the thesis gives them; every
other default is documented in ``docs/parameters.md``.  All values are SI unless the key carries
a unit suffix (``_rpm``, ``_deg``).
"""

from __future__ import annotations

import math
from itertools import pairwise
from typing import Any, Literal

from pydantic import Field, model_validator

from lsd_ocp.config._base import Bounded, Fraction, Speed, StrictModel, field_error

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm


class Chassis(StrictModel):
    """Rigid-body and geometry data (thesis Sec 4.1.1-4.1.2, Tables D.1/D.2)."""

    mass: Bounded(50.0, 5.0e4, "kg") = Field(1200.0, description="total vehicle mass m [kg]")
    a: Bounded(0.05, 10.0, "m") = Field(1.35, description="front axle to CG distance a [m]")
    b: Bounded(0.05, 10.0, "m") = Field(1.40, description="rear axle to CG distance b [m]")
    wheelbase: Bounded(0.1, 20.0, "m") | None = Field(
        None, description="wheelbase l [m]; optional, must equal a + b if given"
    )
    track_front: Bounded(0.3, 5.0, "m") = Field(1.65, description="front track t_f [m]")
    track_rear: Bounded(0.3, 5.0, "m") = Field(1.65, description="rear track t_r [m]")
    cg_height: Bounded(0.01, 5.0, "m") = Field(0.45, description="CG height h_g [m]")
    roll_centre_height_front: Bounded(0.0, 5.0, "m") = Field(0.02, description="h_rf [m]")
    roll_centre_height_rear: Bounded(0.0, 5.0, "m") = Field(0.09, description="h_rr [m]")
    roll_centre_height_cg: Bounded(0.0, 5.0, "m") | None = Field(
        None,
        description="roll-axis height below the CG h_rc [m] (Eq 4.6-4.7); default: linear "
        "interpolation of the roll axis between the axles, h_rf + (h_rr - h_rf) a / l",
    )
    roll_distribution_front: Fraction = Field(
        0.6, description="R_sf, front share of roll stiffness"
    )
    roll_distribution_rear: Fraction = Field(0.4, description="R_sr, rear share of roll stiffness")
    yaw_inertia: Bounded(1.0, 1.0e6, "kg m^2") = Field(1700.0, description="I_zz [kg m^2]")
    wheel_inertia: Bounded(0.01, 100.0, "kg m^2") = Field(
        1.75, description="J_w per wheel [kg m^2]"
    )
    rolling_radius_front: Bounded(0.1, 2.0, "m") = Field(
        0.30,
        description="effective rolling radius R_f [m] (Tables D.1/D.2 print 0.6 m as a diameter)",
    )
    rolling_radius_rear: Bounded(0.1, 2.0, "m") = Field(0.30, description="R_r [m]")
    min_wheel_load: Bounded(1e-6, 1000.0, "N") = Field(
        1e-3, description="wheel-lift floor on normal load [N] (Sec 4.1.2: 1e-3 N)"
    )

    @model_validator(mode="after")
    def _consistent(self) -> Chassis:
        # Runs only when every field passed its own range, so each message can name the key
        # that is inconsistent (field_error) rather than the section.
        if self.wheelbase is not None and abs(self.wheelbase - (self.a + self.b)) > 1e-3:
            raise field_error(
                "wheelbase",
                f"wheelbase {self.wheelbase} m must equal a + b = {self.a + self.b:.4f} m",
                self.wheelbase,
            )
        total = self.roll_distribution_front + self.roll_distribution_rear
        if abs(total - 1.0) > 1e-6:
            raise field_error(
                "roll_distribution_rear",
                f"roll_distribution_front + roll_distribution_rear must be 1, got {total:g}",
                self.roll_distribution_rear,
            )
        for key in ("roll_centre_height_front", "roll_centre_height_rear"):
            h = getattr(self, key)
            if h >= self.cg_height:
                raise field_error(
                    key,
                    f"must be below cg_height ({self.cg_height:g} m), got {h:g} m",
                    h,
                )
        return self

    @property
    def l(self) -> float:  # noqa: E743 - thesis symbol
        """Wheelbase l = a + b [m]."""
        return self.a + self.b

    @property
    def h_rc(self) -> float:
        """Roll-axis height at the CG [m]."""
        if self.roll_centre_height_cg is not None:
            return self.roll_centre_height_cg
        hf, hr = self.roll_centre_height_front, self.roll_centre_height_rear
        return hf + (hr - hf) * self.a / self.l


class TorqueCurve(StrictModel):
    """Full-throttle engine torque against engine speed (a table; interpolated smoothly)."""

    speed_rpm: list[Bounded(0.0, 3.0e4, "rpm", lo_open=True)] = Field(
        min_length=3, max_length=1000, description="engine speeds of the table [rpm]"
    )
    torque: list[Bounded(0.0, 2.0e4, "Nm")] = Field(
        min_length=3, max_length=1000, description="full-load torque [Nm]"
    )

    @model_validator(mode="before")
    @classmethod
    def _points(cls, data: Any) -> Any:
        """Too few points in both lists is one problem of the curve (one message)."""
        if isinstance(data, dict):
            n = [len(v) for v in (data.get("speed_rpm"), data.get("torque")) if isinstance(v, list)]
            if len(n) == 2 and max(n) < 3:
                raise ValueError(
                    f"a torque curve needs at least 3 points (speed_rpm and torque), got "
                    f"{n[0]} and {n[1]}"
                )
        return data

    @model_validator(mode="after")
    def _shape(self) -> TorqueCurve:
        if len(self.speed_rpm) != len(self.torque):
            raise field_error(
                "torque",
                f"speed_rpm ({len(self.speed_rpm)}) and torque ({len(self.torque)}) "
                "must have the same length",
            )
        if any(b <= a for a, b in pairwise(self.speed_rpm)):
            raise field_error("speed_rpm", "speed_rpm must be strictly increasing")
        return self


def _default_torque_curve() -> TorqueCurve:
    # Representative 2.0 l turbocharged touring-car engine: a 430 Nm plateau, then a flat
    # 215 kW (thesis Table 7.1) from 5000 rpm to the rev limit (docs/parameters.md).
    return TorqueCurve(
        speed_rpm=[1000, 2000, 3000, 4000, 5000, 6000, 7000, 7500],
        torque=[180, 290, 390, 430, 411, 342, 293, 274],
    )


class Engine(StrictModel):
    """Engine torque map and inertia (Sec 4.1.3, Eq 4.12-4.13)."""

    inertia: Bounded(1e-3, 10.0, "kg m^2") = Field(
        0.05, description="engine rotational inertia J_e [kg m^2]"
    )
    torque_curve: TorqueCurve = Field(default_factory=_default_torque_curve)
    max_speed_rpm: Bounded(500.0, 3.0e4, "rpm") = Field(
        7500.0, description="rev limit omega_emax [rpm]"
    )
    idle_speed_rpm: Bounded(100.0, 3.0e4, "rpm") = Field(
        1000.0, description="lowest modelled engine speed [rpm]"
    )

    @model_validator(mode="after")
    def _speeds(self) -> Engine:
        if self.idle_speed_rpm >= self.max_speed_rpm:
            raise field_error(
                "idle_speed_rpm",
                f"must be below max_speed_rpm ({self.max_speed_rpm:g} rpm), "
                f"got {self.idle_speed_rpm:g} rpm",
                self.idle_speed_rpm,
            )
        return self

    @property
    def max_speed(self) -> float:
        """Rev limit [rad/s]."""
        return self.max_speed_rpm * RPM

    @property
    def idle_speed(self) -> float:
        """Lowest modelled engine speed [rad/s]."""
        return self.idle_speed_rpm * RPM


class Gearbox(StrictModel):
    """Overall gear ratios and the smooth speed-scheduled shift of Eq 4.14."""

    ratios: list[Bounded(0.1, 100.0, "1")] = Field(
        default_factory=lambda: [10.22, 7.63, 6.06, 4.97, 4.20, 3.64],
        min_length=1,
        max_length=20,
        description="overall ratios G_r,m (gearbox x final drive), first gear first [-]",
    )
    shift_speeds: list[Speed] = Field(
        default_factory=lambda: [21.0, 28.5, 35.5, 43.5, 51.5],
        description="vehicle speed U_g,m at which gear m-1 shifts to gear m [m/s]",
    )
    shift_gain: Bounded(0.01, 1000.0, "s/m") = Field(
        10.0, description="sharpness of the smooth step in Eq 4.14 [s/m]"
    )

    @model_validator(mode="after")
    def _shape(self) -> Gearbox:
        if len(self.shift_speeds) != len(self.ratios) - 1:
            raise field_error(
                "shift_speeds",
                f"shift_speeds needs len(ratios) - 1 = {len(self.ratios) - 1} entries, "
                f"got {len(self.shift_speeds)}",
            )
        if any(b >= a for a, b in pairwise(self.ratios)):
            raise field_error("ratios", "ratios must decrease strictly from first to top gear")
        if any(b <= a for a, b in pairwise(self.shift_speeds)):
            raise field_error("shift_speeds", "shift_speeds must be strictly increasing")
        return self


class Drivetrain(StrictModel):
    """Driven axle, engine and gearbox."""

    layout: Literal["rwd", "fwd"] = Field("rwd", description="driven axle")
    engine: Engine = Field(default_factory=Engine)
    gearbox: Gearbox = Field(default_factory=Gearbox)


class Brakes(StrictModel):
    """Brake system (Sec 4.1.5, Eq 4.15-4.17)."""

    max_torque: Bounded(100.0, 1.0e6, "Nm") = Field(
        5000.0, description="total maximum brake torque T_bmax [Nm]"
    )
    front_bias: Fraction = Field(0.65, description="front brake balance B_f [-]")


class Aero(StrictModel):
    """Aerodynamic drag (Eq 4.46) and optional downforce."""

    drag_coefficient: Bounded(0.0, 3.0, "1") = Field(0.36, description="C_d [-]")
    frontal_area: Bounded(0.1, 50.0, "m^2") = Field(2.4, description="A_f [m^2]")
    air_density: Bounded(0.5, 2.0, "kg/m^3") = Field(
        1.225, description="rho_a [kg/m^3] (ISA sea level)"
    )
    downforce_coefficient: Bounded(0.0, 10.0, "1") = Field(
        0.0, description="C_L, downforce = 0.5 rho C_L A_f U^2 [-] (the thesis car has none)"
    )
    downforce_balance_front: Fraction = Field(0.5, description="front share of downforce [-]")


class Limits(StrictModel):
    """Driver and actuator limits of the transient problem (thesis Table 7.1).

    ``max_bias_rate`` is in lsd-ocp's locking-torque convention (the full left/right torque
    difference), i.e. twice the 10 kNm/s of Table 7.1, whose T_lock is half the difference
    (Eq 7.3).
    """

    load_lag: Bounded(1e-3, 10.0, "s") = Field(
        0.2, description="suspension time lag tau_z [s] (Eq 7.1)"
    )
    max_power: Bounded(1.0e3, 1.0e7, "W") = Field(
        215e3, description="P_max at the driven wheels [W] (Eq 7.12)"
    )
    max_torque_rate: Bounded(10.0, 1.0e7, "Nm/s") = Field(
        10e3, description="|d gamma_t/dt| max [Nm/s] (Eq 7.11)"
    )
    max_bias_rate: Bounded(10.0, 1.0e7, "Nm/s") = Field(
        20e3, description="|d T_bias/dt| max [Nm/s] (Eq 7.13)"
    )
    max_steer_deg: Bounded(0.0, 90.0, "deg", lo_open=True, hi_open=True) = Field(
        20.0, description="|delta| max [deg] (Eq 7.9)"
    )
    max_steer_rate_deg: Bounded(0.1, 3600.0, "deg/s") = Field(
        100.0, description="|d delta/dt| max [deg/s] (Eq 7.10)"
    )
    drive_split_rear: Fraction = Field(
        1.0, description="k_p on drive: rear share of gamma_t (1 for RWD, 0 for FWD) (Eq 7.2-7.3)"
    )
    brake_split_rear: Fraction | None = Field(
        None,
        description="k_p on braking; default 1 - front_bias (Table 7.1 prints 0.48, the text "
        "gives 1 - B_f; lsd-ocp follows the text)",
    )

    @property
    def max_steer(self) -> float:
        """[rad]"""
        return math.radians(self.max_steer_deg)

    @property
    def max_steer_rate(self) -> float:
        """[rad/s]"""
        return math.radians(self.max_steer_rate_deg)
