"""Schema of a manoeuvre file for ``lsd-ocp sim`` (closed-loop time simulation, thesis
Sec 4.1.11 and Sec 6.3.2).

A manoeuvre names the car (``vehicle:``), the path the driver follows (``path:``, a track
source section as in track files, usually a path to ``tracks/sources/*.yaml``), the target
speed (``speed:``: a time history, or the speed profile of the car's QSS lap on the path),
and the driver and integrator settings.
"""

from __future__ import annotations

import itertools
import math
from typing import Literal

from pydantic import Field, model_validator

from lsd_ocp.config._base import Bounded, BoundedInt, Speed, StrictModel, field_error
from lsd_ocp.config.car import CarConfig
from lsd_ocp.config.track import TrackSource


class SpeedProfile(StrictModel):
    """Target speed.  ``kind: time``: piecewise linear through (``time``, ``speed``) points,
    held after the last one.  ``kind: qss_lap``: the QSS lap speed of the car along the path
    (thesis Sec 5.3), as a function of the distance travelled."""

    kind: Literal["time", "qss_lap"] = "time"
    time: list[Bounded(0.0, 1.0e5, "s")] | None = Field(
        None, max_length=100_000, description="breakpoints [s], increasing, from 0"
    )
    speed: list[Speed] | None = Field(None, max_length=100_000, description="target speeds [m/s]")
    map_points: BoundedInt(9, 1441) = Field(25, description="qss_lap: boundary points per envelope")
    map_speeds: list[Speed] | None = Field(
        None, description="qss_lap: speeds of the GG-V map [m/s] (default as lsd-ocp lap)"
    )

    @model_validator(mode="after")
    def _check(self) -> SpeedProfile:
        if self.kind == "time":
            if not self.time or not self.speed:
                raise ValueError("kind 'time' needs both 'time' and 'speed' lists")
            if len(self.time) != len(self.speed):
                raise field_error(
                    "speed",
                    f"'time' has {len(self.time)} values but 'speed' has {len(self.speed)}",
                )
            if self.time[0] != 0.0:
                raise field_error(
                    ("time", 0), f"'time' must start at 0 s, got {self.time[0]}", self.time[0]
                )
            if any(b <= a for a, b in itertools.pairwise(self.time)):
                raise field_error("time", "'time' must be strictly increasing")
        elif self.time is not None or self.speed is not None:
            raise ValueError("kind 'qss_lap' takes no 'time'/'speed' lists")
        return self


class DriverSettings(StrictModel):
    """Preview-steer and PI speed driver (Eq 4.47-4.50).

    Steer: ``delta = K_psi e_psi + sum_i K_i e_i`` (Eq 4.47) with the lateral errors e_i of the
    path at preview distances ``d_i = max(U t_i, min_preview)`` ahead of the car.  The gains
    ``K_i = w_i 2 l / d_i^2`` [rad/m] follow from the pure-pursuit geometry (a path offset e at
    distance d needs the curvature 2 e / d^2), so one set of weights w_i works at every speed
    (lsd-ocp default; the thesis cites Sharp's model without gains).
    """

    preview_times: list[Bounded(1e-3, 100.0, "s")] = Field(
        default_factory=lambda: [0.6], min_length=1, description="t_i [s]"
    )
    preview_weights: list[Bounded(1e-6, 100.0, "1")] = Field(
        default_factory=lambda: [1.0], min_length=1, description="w_i [-]"
    )
    min_preview: Bounded(0.01, 1000.0, "m") = Field(
        4.0, description="shortest preview distance [m]"
    )
    heading_gain: Bounded(0.0, 100.0, "rad/rad") = Field(0.0, description="K_psi [rad/rad]")
    speed_kp: Bounded(1e-6, 1000.0, "1/(m/s)") = Field(1.0, description="K_vp of Eq 4.48 [1/(m/s)]")
    speed_ki: Bounded(0.0, 1000.0, "1/m") = Field(1.0, description="K_vi of Eq 4.48 [1/m]")
    slip_limit: Bounded(0.0, 1.0, "1", lo_open=True) = Field(
        0.12, description="kappa_nl of Eq 4.49, largest slip ratio the driver uses [-]"
    )
    slip_gain: Bounded(1e-3, 1.0e6, "1") = Field(
        100.0, description="gain of the saturation step of Eq 4.49 [-] (see docs/handling.md)"
    )

    @model_validator(mode="after")
    def _lengths(self) -> DriverSettings:
        if len(self.preview_times) != len(self.preview_weights):
            raise field_error(
                "preview_weights",
                f"preview_times has {len(self.preview_times)} values but preview_weights has "
                f"{len(self.preview_weights)}",
            )
        return self


class SimSettings(StrictModel):
    """Integration settings."""

    integrator: Literal["idas"] = Field(
        "idas", description="CasADi DAE integrator (the load-transfer loop is algebraic)"
    )
    step: Bounded(1e-5, 0.1, "s") = Field(
        0.01, description="driver sample time (zero-order hold) [s]"
    )
    linearise_every: Bounded(1e-3, 100.0, "s") = Field(
        0.1, description="linearisation interval [s] (Sec 6.3.2: 0.1 s)"
    )
    duration: Bounded(1e-3, 1.0e5, "s") | None = Field(
        None, description="[s]; default: the end of the time profile, or one lap"
    )
    check_times: list[Bounded(0.0, 1.0e5, "s")] = Field(
        default_factory=list, description="times at which the run is compared with QSS trims [s]"
    )
    rtol: Bounded(1e-14, 0.1, "1") = Field(1e-6, description="integrator relative tolerance")
    atol: Bounded(1e-14, 1.0, "1") = Field(1e-6, description="integrator absolute tolerance")


class Manoeuvre(StrictModel):
    """A manoeuvre file."""

    name: str = Field("manoeuvre", description="short name for files and plots")
    description: str = ""
    vehicle: CarConfig
    path: TrackSource
    speed: SpeedProfile
    start_speed: Speed | None = Field(
        None, description="initial speed [m/s]; default: the first target speed"
    )
    friction: Bounded(0.05, 2.0, "1") = Field(
        1.0, description="road friction scale (λμ, Sec 7.3.1) [-]"
    )
    clutch_pressure_bar: Bounded(0.0, 200.0, "bar") = Field(
        0.0, description="active LSD only: constant clutch pressure [bar]"
    )
    driver: DriverSettings = Field(default_factory=DriverSettings)
    sim: SimSettings = Field(default_factory=SimSettings)

    @model_validator(mode="after")
    def _duration(self) -> Manoeuvre:
        d = self.sim.duration
        if d is not None and not math.isfinite(d):
            raise ValueError("sim.duration must be finite")
        return self

    @property
    def clutch_pressure(self) -> float:
        """[Pa]"""
        return self.clutch_pressure_bar * 1e5
