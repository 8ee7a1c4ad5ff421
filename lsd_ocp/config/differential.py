"""Schema of the ``differential:`` config section (a discriminated union on ``type``).

``type: open``      T_bias = 0.
``type: locked``    a stiff clutch (``capacity``, 1e5 Nm) and an exactly-locked flag.
``type: plate``     Salisbury plate LSD, thesis Sec 3.1-3.4 (ramps, preloads, friction, lag).
``type: viscous``   viscous coupling, thesis Sec 3.5 (Table 3.10).
``type: vcp``       plate + viscous coupling (``plate:`` and ``viscous:`` sub-sections), Sec 3.6.
``type: active``    hydraulic clutch driven by a pressure input, thesis Sec 5.7 (Eq 5.18-5.20).

Values are SI unless the key carries a unit suffix (``_deg``, ``_rpm``, ``_bar``, ``_degC``,
``_mm``, ``_kSt``); properties without the suffix return SI.  Torques are the full left/right
difference (``docs/differential.md``).  Each section's ``describe()`` lists the resolved SI
parameters, including the derived ramp gradients, preload gradient and preload torques
(values of the model equations, such as a coupling's torque, are
:func:`lsd_ocp.models.differential.derived_rows`).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationInfo, field_validator, model_validator

from lsd_ocp.config._base import Bounded, BoundedInt, Bounds, StrictModel, field_error
from lsd_ocp.config.clutch import (
    CLAMP_FORCE_FLOOR,
    LOCKED_CAPACITY,
    RPM,
    SLIP_SPEED_FLOOR_RPM,
    TABLE_3_2,
    ActiveParams,
    ClutchFriction,
    clutch_friction,
)
from lsd_ocp.config.plate_params import (
    PlateParams,
    contact_angles,
    negative_preload_from_clicks,
    preload_from_clicks,
    preload_gradient_from_geometry,
)
from lsd_ocp.config.viscous_params import KELVIN, ViscousParams

__all__ = [
    "ActiveConfig",
    "ClutchFrictionConfig",
    "DiffConfig",
    "LockedConfig",
    "NegativePreload",
    "OpenConfig",
    "PinionMateGeometry",
    "PlateConfig",
    "PositivePreload",
    "VCPConfig",
    "ViscousConfig",
]

Row = tuple[str, Any, str]

#: Backed out of Table 3.7 with Eq 3.51 (docs/differential.md), mm.
R_RR_MM = 44.49
#: Clutch radii consistent with Table 3.5 and the Table 3.2 friction at 40 rpm, mm.
R_C1_MM = 70.0
R_C2_MM = 89.4


def _even_faces(v: int) -> int:
    if v <= 0 or v % 2:
        raise ValueError(f"must be a positive even integer, got {v}")
    return v


#: A number of friction faces: a positive even integer (two faces per friction disc), 2..100.
_FACES = Bounds(2.0, 100.0, "1")
EvenFaces = Annotated[int, AfterValidator(_even_faces), _FACES, AfterValidator(_FACES.check)]
#: A clutch or ramp radius [mm].
RadiusMM = Bounded(1.0, 500.0, "mm")
#: A fluid or plate temperature [degC].
TemperatureDegC = Bounded(-50.0, 300.0, "degC")
#: A friction coefficient strictly between 0 and 1 [1].
FrictionCoefficient = Bounded(0.0, 1.0, "1", lo_open=True, hi_open=True)


# --------------------------------------------------------------------------------------------
# Clutch friction
# --------------------------------------------------------------------------------------------
class ClutchFrictionConfig(StrictModel):
    """Clutch-disc friction mu_p (thesis Sec 3.1.3, Eq 3.44-3.46, Table 3.2).

    ``model: speed`` (default) is Eq 3.44 with the slip speed in rpm; ``speed_load`` adds the
    clamp-load factor of Eq 3.45-3.46; ``constant`` uses ``mu_p``.
    """

    model: Literal["constant", "speed", "speed_load"] = Field(
        "speed", description="friction law: constant, speed (Eq 3.44) or speed_load (Eq 3.46)")
    mu_p: FrictionCoefficient | None = Field(
        None, description="constant clutch friction coefficient [1]")
    c1: Bounded(-1.0, 1.0, "1") = Field(TABLE_3_2[0], description="Eq 3.44 coefficient c1 [1]")
    c2: Bounded(-1000.0, 1000.0, "1/rpm") = Field(
        TABLE_3_2[1], description="Eq 3.44 coefficient c2 [1/rpm]")
    c3: Bounded(-1.0, 1.0, "1") = Field(TABLE_3_2[2], description="Eq 3.44 coefficient c3 [1]")
    c4: Bounded(-1.0, 1.0, "1") = Field(TABLE_3_2[3], description="Eq 3.44 coefficient c4 [1]")
    c5: Bounded(-1.0e4, 1.0e4, "1") = Field(
        TABLE_3_2[4], description="Eq 3.45 coefficient c5 [1]")
    c6: Bounded(-5.0, 5.0, "1") = Field(
        TABLE_3_2[5], description="Eq 3.45 exponent c6 (load in N) [1]")
    c7: Bounded(-100.0, 100.0, "1") = Field(
        TABLE_3_2[6], description="Eq 3.45 coefficient c7 [1]")
    clamp_force_ref: Bounded(1.0, 1.0e6, "N") = Field(
        7000.0, description="reference clamp load F_cref of Eq 3.46 [N]")
    clamp_force_floor: Bounded(1e-3, 1.0e5, "N") = Field(
        CLAMP_FORCE_FLOOR, description="load below which Eq 3.45 is held [N]")
    reference_slip_speed_rpm: Bounded(0.1, 1.0e4, "rpm") = Field(
        40.0, description="slip speed at which preload torques in Nm are stated")
    slip_speed_floor_rpm: Bounded(1e-3, 1000.0, "rpm") = Field(
        SLIP_SPEED_FLOOR_RPM,
        description="slip speed below which Eq 3.44 is not extrapolated")

    @model_validator(mode="after")
    def _check(self) -> ClutchFrictionConfig:
        if self.model == "constant" and self.mu_p is None:
            raise field_error("mu_p", "model 'constant' needs mu_p")
        if self.model != "constant" and self.mu_p is not None:
            raise field_error(
                "mu_p", f"mu_p is only used with model 'constant' (model is {self.model!r})",
                self.mu_p)
        if self.model != "constant":
            fr = self.to_params()
            for n in (0.0, 1.0, 10.0, 100.0, 1000.0, 5000.0):
                mu = float(clutch_friction(n * RPM, 1.0e4, fr))
                if not 0.0 < mu < 1.0:
                    key = self._changed_coefficient()
                    raise field_error(
                        key, f"the friction law gives mu_p = {mu:.3g} at {n:g} rpm; it must "
                        "stay between 0 and 1 for slip speeds up to 5000 rpm", getattr(self, key))
        return self

    def _changed_coefficient(self) -> str:
        """The first of c1..c7 (those the model uses) that differs from Table 3.2: the key
        an out-of-range friction law is reported at (c1 if none differs)."""
        used = 7 if self.model == "speed_load" else 4
        for i in range(used):
            if getattr(self, f"c{i + 1}") != TABLE_3_2[i]:
                return f"c{i + 1}"
        return "c1"

    def to_params(self) -> ClutchFriction:
        """The model-side friction law."""
        return ClutchFriction(
            model=self.model,
            mu_p=self.mu_p if self.mu_p is not None else 0.11,
            c=(self.c1, self.c2, self.c3, self.c4, self.c5, self.c6, self.c7),
            clamp_force_ref=self.clamp_force_ref,
            clamp_force_floor=self.clamp_force_floor,
            reference_slip_speed=self.reference_slip_speed_rpm * RPM,
            slip_speed_floor=self.slip_speed_floor_rpm * RPM,
        )


# --------------------------------------------------------------------------------------------
# Preloads and pinion-mate geometry
# --------------------------------------------------------------------------------------------
class _PreloadBase(StrictModel):
    """A preload given either as a torque or as adjuster clicks (thesis Sec 3.3.2)."""

    torque: Bounded(0.0, 1.0e4, "Nm") | None = Field(None, description="preload torque [Nm]")
    clicks: Bounded(0.0, 1000.0, "1") | None = Field(
        None, description="adjuster clicks n_c [1]")
    clicks_total: BoundedInt(1, 1000) = Field(24, description="clicks per adjuster turn n_ct [1]")
    thread_pitch_mm: Bounded(0.1, 10.0, "mm") = Field(
        1.25, description="adjuster thread pitch t_hp")

    @model_validator(mode="before")
    @classmethod
    def _number_is_torque(cls, data: Any) -> Any:
        if isinstance(data, int | float) and not isinstance(data, bool):
            return {"torque": data}
        return data

    @model_validator(mode="after")
    def _one_of(self) -> _PreloadBase:
        if self.torque is not None and self.clicks is not None:
            raise field_error("clicks", "give either torque (Nm) or clicks, not both",
                              self.clicks)
        if self.torque is None and self.clicks is None:
            raise ValueError("give either torque (Nm) or clicks, not both or neither")
        return self

    @property
    def thread_pitch(self) -> float:
        """Adjuster thread pitch [m]."""
        return self.thread_pitch_mm * 1e-3


class PositivePreload(_PreloadBase):
    """Static positive preload T_pp: a torque [Nm] or clicks (Eq 3.48-3.49, Table 3.5)."""

    spring_stiffness: Bounded(1.0e3, 1.0e10, "N/m") = Field(
        2.8e6, description="Belleville spring stiffness k_b [N/m]")
    clicks_offset: Bounded(0.0, 1000.0, "1") = Field(
        2.0,
        description="clicks of free travel before the spring bears on the pack (Table 3.5) [1]")

    @model_validator(mode="after")
    def _offset(self) -> PositivePreload:
        if self.clicks is not None and self.clicks < self.clicks_offset:
            raise field_error(
                "clicks",
                f"clicks ({self.clicks:g}) must be >= clicks_offset ({self.clicks_offset:g}), "
                "the clicks of free travel before the spring bears on the pack", self.clicks)
        return self


class NegativePreload(_PreloadBase):
    """Negative preload T_np of one ramp: a threshold torque [Nm] or clicks (Eq 3.50-3.51).

    A negative ``torque`` is allowed (the fitted coast values of Tables 5.6 and 7.4 are -250,
    -45 and -50 Nm): the ramp line ``nabla_r (T_d - T_np)`` is then shifted to smaller input
    torques, so the ramp already carries ``nabla_r |T_np|`` of locking torque at zero input, as
    if the ramps were pre-loaded towards each other.  Clicks stay non-negative.
    """

    torque: Bounded(-1.0e4, 1.0e4, "Nm") | None = Field(
        None, description="threshold input torque [Nm]; negative: the ramp engages before "
        "the input torque does (Tables 5.6, 7.4)")
    spring_stiffness: Bounded(1.0e3, 1.0e10, "N/m") = Field(
        19.6e6, description="negative-preload spring stiffness k_b [N/m]")


class PinionMateGeometry(StrictModel):
    """Pinion-mate back-face geometry for nabla_pp (thesis Sec 3.1.1, Eq 3.14-3.31).

    Defaults are a representative motorsport pinion (lsd-ocp choice, docs/differential.md);
    the contact angles follow from the radii by Eq 3.19.
    """

    pinion_mate_friction: FrictionCoefficient = Field(
        0.10,
        description="back-face friction mu_pm (the 0.10 of Tables 3.1, 3.3, 3.8) [1]")
    sphere_radius_mm: RadiusMM = Field(45.0, description="spherical back-face radius r_s")
    contact_inner_radius_mm: Bounded(0.1, 500.0, "mm") = Field(
        9.0, description="inner contact radius r_p1")
    contact_outer_radius_mm: Bounded(0.1, 500.0, "mm") = Field(
        20.0, description="outer contact radius r_p2")
    pitch_diameter_mm: Bounded(1.0, 1000.0, "mm") = Field(
        30.0, description="pinion-mate mean pitch-cone diameter d_m1")
    pressure_angle_deg: Bounded(0.0, 45.0, "deg", lo_open=True, hi_open=True) = Field(
        25.0, description="mesh pressure angle")
    pitch_cone_angle_deg: Bounded(0.0, 90.0, "deg", lo_open=True, hi_open=True) = Field(
        35.0, description="pinion pitch-cone angle delta_p")

    @model_validator(mode="after")
    def _radii(self) -> PinionMateGeometry:
        if not (self.contact_inner_radius_mm < self.contact_outer_radius_mm
                < self.sphere_radius_mm):
            key = ("contact_inner_radius_mm"
                   if self.contact_inner_radius_mm >= self.contact_outer_radius_mm
                   else "contact_outer_radius_mm")
            raise field_error(key,
                "need contact_inner_radius_mm < contact_outer_radius_mm < sphere_radius_mm, got "
                f"{self.contact_inner_radius_mm:g}, {self.contact_outer_radius_mm:g}, "
                f"{self.sphere_radius_mm:g}", getattr(self, key))
        g = self.gradient()
        if not 0.0 <= g < 1.0:
            raise ValueError(f"the geometry gives a preload gradient {g:.3g}; it must be in [0, 1)")
        return self

    def gradient(self) -> float:
        """nabla_pp of Eq 3.31 [1]."""
        r_s = self.sphere_radius_mm * 1e-3
        r1 = self.contact_inner_radius_mm * 1e-3
        r2 = self.contact_outer_radius_mm * 1e-3
        a1, a2 = contact_angles(r_s, r1, r2)
        return float(preload_gradient_from_geometry(
            self.pinion_mate_friction, r_s, a1, a2, r1, r2, self.pitch_diameter_mm * 1e-3,
            math.radians(self.pressure_angle_deg), math.radians(self.pitch_cone_angle_deg)))


# --------------------------------------------------------------------------------------------
# Differential types
# --------------------------------------------------------------------------------------------
class OpenConfig(StrictModel):
    """Open differential: equal torque to both wheels (T_bias = 0, Eq 4.21)."""

    type: Literal["open"] = "open"

    def describe(self) -> list[Row]:
        """(name, value, unit) rows for ``lsd-ocp check``."""
        return [("type", "open", "")]


class LockedConfig(StrictModel):
    """Locked axle (spool): a very stiff clutch law plus an exact-lock flag for builders."""

    type: Literal["locked"] = "locked"
    capacity: Bounded(1.0, 1.0e7, "Nm") = Field(
        LOCKED_CAPACITY, description="capacity of the stiff clutch law [Nm]")

    def describe(self) -> list[Row]:
        """(name, value, unit) rows for ``lsd-ocp check``."""
        return [("type", "locked", ""), ("capacity", self.capacity, "Nm")]


class PlateConfig(StrictModel):
    """Plate (Salisbury) LSD, thesis Sec 3.1-3.4 (defaults: Tables 3.1-3.2, 3.5, 3.7)."""

    type: Literal["plate"] = "plate"
    ramp_friction: FrictionCoefficient = Field(
        0.13, description="ramp-crosspin friction mu_r [1]")
    ramp_angle_drive_deg: Bounded(0.0, 90.0, "deg", lo_open=True, hi_open=True) = Field(
        description="drive ramp angle theta_rd")
    ramp_angle_coast_deg: Bounded(0.0, 90.0, "deg", lo_open=True, hi_open=True) = Field(
        description="coast ramp angle theta_rc")
    friction_faces: EvenFaces = Field(
        description="number of friction faces z_f (positive, even) [1]")
    positive_preload: PositivePreload = Field(
        default_factory=lambda: PositivePreload(torque=0.0),
        description="static positive preload T_pp: a torque [Nm] or clicks")
    preload_gradient: Bounded(0.0, 1.0, "1", hi_open=True) | None = Field(
        None,
        description="positive-preload gradient nabla_pp [1] (default 0.05, Table 3.1)")
    pinion_mate_geometry: PinionMateGeometry | None = Field(
        None, description="compute nabla_pp from the pinion mates instead (Eq 3.31)")
    negative_preload_drive: NegativePreload = Field(
        default_factory=lambda: NegativePreload(torque=0.0),
        description="drive-ramp negative preload T_np: a threshold torque [Nm] or clicks")
    negative_preload_coast: NegativePreload = Field(
        default_factory=lambda: NegativePreload(torque=0.0),
        description="coast-ramp negative preload T_np: a threshold torque [Nm] or clicks")
    transition_gain: Bounded(0.0, 100.0, "1", lo_open=True) = Field(
        1.5, description="transition preload gain T_pg [1]")
    ramp_contact_radius_mm: RadiusMM = Field(
        R_RR_MM, description="ramp-crosspin contact radius R_rr")
    clutch_inner_radius_mm: RadiusMM = Field(R_C1_MM, description="clutch inner radius")
    clutch_outer_radius_mm: RadiusMM = Field(R_C2_MM, description="clutch outer radius")
    clutch_friction: ClutchFrictionConfig = Field(
        default_factory=ClutchFrictionConfig, description="clutch friction law")
    lag_time_constant: Bounded(1e-4, 10.0, "s") = Field(
        0.05, description="locking lag time constant tau (Eq 3.52) [s]")

    @field_validator("ramp_angle_drive_deg", "ramp_angle_coast_deg")
    @classmethod
    def _not_self_locking(cls, v: float, info: ValidationInfo) -> float:
        mu_r = info.data.get("ramp_friction")
        if mu_r is not None:
            limit = math.degrees(math.atan(1.0 / mu_r))
            if v >= limit:
                raise ValueError(
                    f"must be below the self-locking angle atan(1/ramp_friction) = {limit:.1f} "
                    f"deg (the ramps would not separate), got {v:g}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> PlateConfig:
        if self.preload_gradient is not None and self.pinion_mate_geometry is not None:
            raise field_error("pinion_mate_geometry",
                              "give preload_gradient or pinion_mate_geometry, not both")
        if self.clutch_inner_radius_mm >= self.clutch_outer_radius_mm:
            raise field_error(
                "clutch_inner_radius_mm",
                "clutch_inner_radius_mm must be smaller than clutch_outer_radius_mm, got "
                f"{self.clutch_inner_radius_mm:g} and {self.clutch_outer_radius_mm:g}",
                self.clutch_inner_radius_mm)
        p = self.params()
        g_pp = p.preload_gradient
        for side, g_r in zip(("drive", "coast"), p.gradients(), strict=True):
            if float(g_r) <= g_pp:
                raise field_error(
                    f"ramp_angle_{side}_deg",
                    f"ramp_angle_{side}_deg gives a ramp gradient {float(g_r):.3g} that does not "
                    f"exceed the preload gradient {g_pp:.3g}; lower the ramp angle",
                    getattr(self, f"ramp_angle_{side}_deg"))
        return self

    # SI views -------------------------------------------------------------------------------
    @property
    def ramp_angle_drive(self) -> float:
        """Drive ramp angle [rad]."""
        return math.radians(self.ramp_angle_drive_deg)

    @property
    def ramp_angle_coast(self) -> float:
        """Coast ramp angle [rad]."""
        return math.radians(self.ramp_angle_coast_deg)

    @property
    def ramp_contact_radius(self) -> float:
        """R_rr [m]."""
        return self.ramp_contact_radius_mm * 1e-3

    @property
    def clutch_inner_radius(self) -> float:
        """r_c1 [m]."""
        return self.clutch_inner_radius_mm * 1e-3

    @property
    def clutch_outer_radius(self) -> float:
        """r_c2 [m]."""
        return self.clutch_outer_radius_mm * 1e-3

    def grad_pp(self) -> float:
        """Resolved positive-preload gradient nabla_pp [1]."""
        if self.pinion_mate_geometry is not None:
            return self.pinion_mate_geometry.gradient()
        return 0.05 if self.preload_gradient is None else self.preload_gradient

    def preload_torque(self) -> float:
        """Resolved T_pp at the reference friction [Nm] (Eq 3.49 for clicks)."""
        pp = self.positive_preload
        if pp.torque is not None:
            return pp.torque
        return float(preload_from_clicks(
            pp.clicks, pp.clicks_total, pp.thread_pitch, pp.spring_stiffness,
            self.friction_faces, self.clutch_friction.to_params().mu_ref,
            self.clutch_inner_radius, self.clutch_outer_radius, pp.clicks_offset))

    def negative_preload(self, side: Literal["drive", "coast"]) -> float:
        """Resolved T_np of a ramp [Nm] (Eq 3.51 with that ramp's angle for clicks)."""
        npl = self.negative_preload_drive if side == "drive" else self.negative_preload_coast
        if npl.torque is not None:
            return npl.torque
        angle = self.ramp_angle_drive if side == "drive" else self.ramp_angle_coast
        return float(negative_preload_from_clicks(
            npl.clicks, npl.clicks_total, npl.thread_pitch, npl.spring_stiffness,
            self.ramp_contact_radius, angle, self.ramp_friction))

    def params(self) -> PlateParams:
        """The model-side parameters (SI)."""
        return PlateParams(
            ramp_angle_drive=self.ramp_angle_drive,
            ramp_angle_coast=self.ramp_angle_coast,
            friction_faces=float(self.friction_faces),
            preload_torque=self.preload_torque(),
            negative_preload_drive=self.negative_preload("drive"),
            negative_preload_coast=self.negative_preload("coast"),
            preload_gradient=self.grad_pp(),
            transition_gain=self.transition_gain,
            ramp_friction=self.ramp_friction,
            ramp_contact_radius=self.ramp_contact_radius,
            clutch_inner_radius=self.clutch_inner_radius,
            clutch_outer_radius=self.clutch_outer_radius,
            friction=self.clutch_friction.to_params(),
            lag_time_constant=self.lag_time_constant,
        )

    def describe(self) -> list[Row]:
        """(name, value, unit) rows of the resolved SI parameters for ``lsd-ocp check``."""
        p = self.params()
        g_d, g_c = p.gradients()
        fr = p.friction
        rows: list[Row] = [
            ("type", "plate", ""),
            ("ramp_angle_drive", p.ramp_angle_drive, "rad"),
            ("ramp_angle_coast", p.ramp_angle_coast, "rad"),
            ("friction_faces", int(self.friction_faces), "1"),
            ("ramp_friction", p.ramp_friction, "1"),
            ("ramp_contact_radius", p.ramp_contact_radius, "m"),
            ("clutch_inner_radius", p.clutch_inner_radius, "m"),
            ("clutch_outer_radius", p.clutch_outer_radius, "m"),
            ("clutch_friction.model", fr.model, ""),
            ("clutch_friction.mu_ref", fr.mu_ref, "1"),
            ("clutch_friction.reference_slip_speed", fr.reference_slip_speed, "rad/s"),
            ("grad_r_drive", float(g_d), "1"),
            ("grad_r_coast", float(g_c), "1"),
            ("grad_pp", p.preload_gradient, "1"),
            ("T_pp", p.preload_torque, "Nm"),
            ("T_np_drive", p.negative_preload_drive, "Nm"),
            ("T_np_coast", p.negative_preload_coast, "Nm"),
            ("T_pg", p.transition_gain, "1"),
        ]
        rows += [(k, v, "Nm") for k, v in p.boundaries().items()]
        rows.append(("lag_time_constant", p.lag_time_constant, "s"))
        return rows


class ViscousConfig(StrictModel):
    """Viscous coupling between the output shafts, thesis Sec 3.5 (defaults: Table 3.10)."""

    type: Literal["viscous"] = "viscous"
    shear_faces: BoundedInt(1, 1000) = Field(28, description="number of shear surfaces z_s [1]")
    base_viscosity_kSt: Bounded(1e-3, 1.0e4, "kSt", lo_open=True) = Field(
        300.0, description="kinematic viscosity at reference temperature (above 0.001 kSt = "
        "1 mm^2/s: Eq 3.56 takes log10 of the viscosity in mm^2/s)")
    reference_temperature_degC: TemperatureDegC = Field(25.0, description="theta_s0 of Eq 3.56")
    plate_separation_mm: Bounded(1e-3, 10.0, "mm") = Field(0.13, description="shear gap s_v")
    geometry_factor: Bounded(0.0, 1.0, "1", lo_open=True) = Field(
        0.86, description="shearing share of the face area K_a [1]")
    temperature_viscosity_constant: Bounded(0.0, 10.0, "1") = Field(
        0.18, description="A_sv of Eq 3.56 [1]")
    critical_shear_rate_low: Bounded(1e-3, 1.0e6, "1/s") = Field(
        50.0, description="gamma_b at the low temperature [1/s]")
    critical_shear_rate_high: Bounded(1e-3, 1.0e6, "1/s") = Field(
        200.0, description="gamma_b at the high temperature [1/s]")
    critical_shear_temperature_low_degC: TemperatureDegC = Field(25.0)
    critical_shear_temperature_high_degC: TemperatureDegC = Field(80.0)
    shear_viscosity_slope: Bounded(-1.0, 0.0, "1", lo_open=True) = Field(
        -0.565, description="m_sf of Eq 3.57 [1]")
    density: Bounded(100.0, 5000.0, "kg/m^3") = Field(
        970.0, description="fluid density rho_v [kg/m^3]")
    fluid_mass: Bounded(1e-4, 10.0, "kg") = Field(0.043, description="fluid mass m_s [kg]")
    specific_heat: Bounded(100.0, 1.0e4, "J/(kg K)") = Field(
        1500.0, description="fluid c_s [J/(kg K)]")
    inner_radius_mm: RadiusMM = Field(30.0, description="inner shear radius R_i")
    outer_radius_mm: RadiusMM = Field(45.0, description="outer shear radius R_o")
    operating_temperature_degC: TemperatureDegC = Field(
        80.0, description="fluid temperature of the static model / initial state")

    @model_validator(mode="after")
    def _consistent(self) -> ViscousConfig:
        if self.inner_radius_mm >= self.outer_radius_mm:
            raise field_error(
                "inner_radius_mm",
                "inner_radius_mm must be smaller than outer_radius_mm, got "
                f"{self.inner_radius_mm:g} and {self.outer_radius_mm:g}", self.inner_radius_mm)
        if self.critical_shear_temperature_low_degC >= self.critical_shear_temperature_high_degC:
            raise field_error("critical_shear_temperature_low_degC",
                              "critical_shear_temperature_low_degC must be below "
                              "critical_shear_temperature_high_degC",
                              self.critical_shear_temperature_low_degC)
        return self

    def params(self) -> ViscousParams:
        """The model-side parameters (SI)."""
        return ViscousParams(
            shear_faces=float(self.shear_faces),
            base_viscosity=self.base_viscosity_kSt * 1e-3,
            reference_temperature=self.reference_temperature_degC + KELVIN,
            plate_separation=self.plate_separation_mm * 1e-3,
            geometry_factor=self.geometry_factor,
            temperature_viscosity_constant=self.temperature_viscosity_constant,
            critical_shear_rate_low=self.critical_shear_rate_low,
            critical_shear_rate_high=self.critical_shear_rate_high,
            critical_shear_temperature_low=self.critical_shear_temperature_low_degC + KELVIN,
            critical_shear_temperature_high=self.critical_shear_temperature_high_degC + KELVIN,
            shear_viscosity_slope=self.shear_viscosity_slope,
            density=self.density,
            fluid_mass=self.fluid_mass,
            specific_heat=self.specific_heat,
            inner_radius=self.inner_radius_mm * 1e-3,
            outer_radius=self.outer_radius_mm * 1e-3,
            operating_temperature=self.operating_temperature_degC + KELVIN,
        )

    def describe(self) -> list[Row]:
        """(name, value, unit) rows of the resolved SI parameters for ``lsd-ocp check``."""
        p = self.params()
        theta = p.operating_temperature
        return [
            ("type", "viscous", ""),
            ("shear_faces", int(self.shear_faces), "1"),
            ("base_viscosity", p.base_viscosity, "m^2/s"),
            ("reference_temperature", p.reference_temperature, "K"),
            ("plate_separation", p.plate_separation, "m"),
            ("geometry_factor", p.geometry_factor, "1"),
            ("temperature_viscosity_constant", p.temperature_viscosity_constant, "1"),
            ("critical_shear_rate_low", p.critical_shear_rate_low, "1/s"),
            ("critical_shear_rate_high", p.critical_shear_rate_high, "1/s"),
            ("critical_shear_temperature_low", p.critical_shear_temperature_low, "K"),
            ("critical_shear_temperature_high", p.critical_shear_temperature_high, "K"),
            ("shear_viscosity_slope", p.shear_viscosity_slope, "1"),
            ("density", p.density, "kg/m^3"),
            ("fluid_mass", p.fluid_mass, "kg"),
            ("specific_heat", p.specific_heat, "J/(kg K)"),
            ("inner_radius", p.inner_radius, "m"),
            ("outer_radius", p.outer_radius, "m"),
            ("operating_temperature", theta, "K"),
        ]


class VCPConfig(StrictModel):
    """Viscous combined plate: plate LSD + viscous coupling, thesis Sec 3.6 (Eq 3.69-3.70)."""

    type: Literal["vcp"] = "vcp"
    plate: PlateConfig = Field(description="the plate LSD (a plate section or file)")
    viscous: ViscousConfig = Field(default_factory=ViscousConfig,
                                   description="the viscous coupling (a viscous section or file)")

    def plate_params(self) -> PlateParams:
        """Plate parameters (SI)."""
        return self.plate.params()

    def viscous_params(self) -> ViscousParams:
        """Viscous-coupling parameters (SI)."""
        return self.viscous.params()

    def describe(self) -> list[Row]:
        """(name, value, unit) rows of the resolved SI parameters for ``lsd-ocp check``."""
        rows: list[Row] = [("type", "vcp", "")]
        rows += [(f"plate.{n}", v, u) for n, v, u in self.plate.describe() if n != "type"]
        rows += [(f"viscous.{n}", v, u) for n, v, u in self.viscous.describe() if n != "type"]
        return rows


class ActiveConfig(StrictModel):
    """Hydraulic clutch with the pressure as a control input, thesis Sec 5.7 (Eq 5.18-5.20)."""

    type: Literal["active"] = "active"
    piston_area: Bounded(1e-6, 0.1, "m^2") = Field(
        1.5e-3, description="hydraulic piston area H_a [m^2]")
    friction_faces: EvenFaces = Field(12, description="number of friction faces z_f [1]")
    clutch_inner_radius_mm: RadiusMM = Field(R_C1_MM, description="clutch inner radius")
    clutch_outer_radius_mm: RadiusMM = Field(R_C2_MM, description="clutch outer radius")
    clutch_friction: ClutchFrictionConfig = Field(default_factory=ClutchFrictionConfig,
                                                  description="clutch friction law")
    pressure_min_bar: Bounded(0.0, 1000.0, "bar") = Field(
        0.0, description="lowest clutch pressure")
    pressure_max_bar: Bounded(0.0, 1000.0, "bar", lo_open=True) = Field(
        200.0, description="highest clutch pressure H_pmax (Eq 5.20)")

    @model_validator(mode="after")
    def _consistent(self) -> ActiveConfig:
        if self.clutch_inner_radius_mm >= self.clutch_outer_radius_mm:
            raise field_error(
                "clutch_inner_radius_mm",
                "clutch_inner_radius_mm must be smaller than clutch_outer_radius_mm, got "
                f"{self.clutch_inner_radius_mm:g} and {self.clutch_outer_radius_mm:g}",
                self.clutch_inner_radius_mm)
        if self.pressure_min_bar >= self.pressure_max_bar:
            raise field_error("pressure_min_bar",
                              "pressure_min_bar must be below pressure_max_bar, got "
                              f"{self.pressure_min_bar:g} and {self.pressure_max_bar:g}",
                              self.pressure_min_bar)
        return self

    @property
    def pressure_min(self) -> float:
        """Lowest clutch pressure [Pa]."""
        return self.pressure_min_bar * 1e5

    @property
    def pressure_max(self) -> float:
        """Highest clutch pressure [Pa]."""
        return self.pressure_max_bar * 1e5

    def params(self) -> ActiveParams:
        """The model-side parameters (SI)."""
        return ActiveParams(
            piston_area=self.piston_area,
            friction_faces=float(self.friction_faces),
            clutch_inner_radius=self.clutch_inner_radius_mm * 1e-3,
            clutch_outer_radius=self.clutch_outer_radius_mm * 1e-3,
            friction=self.clutch_friction.to_params(),
            pressure_min=self.pressure_min,
            pressure_max=self.pressure_max,
        )

    def describe(self) -> list[Row]:
        """(name, value, unit) rows of the resolved SI parameters for ``lsd-ocp check``."""
        p = self.params()
        return [
            ("type", "active", ""),
            ("piston_area", p.piston_area, "m^2"),
            ("friction_faces", int(self.friction_faces), "1"),
            ("clutch_inner_radius", p.clutch_inner_radius, "m"),
            ("clutch_outer_radius", p.clutch_outer_radius, "m"),
            ("clutch_friction.model", p.friction.model, ""),
            ("pressure_min", p.pressure_min, "Pa"),
            ("pressure_max", p.pressure_max, "Pa"),
        ]


#: The ``differential:`` section: one of the types above, selected by ``type``.
DiffConfig = Annotated[
    OpenConfig | LockedConfig | PlateConfig | ViscousConfig | VCPConfig | ActiveConfig,
    Field(discriminator="type"),
]
