"""Top-level car configuration: one validated object with every part of the vehicle.

A car YAML file holds the sections below.  Any section may be given inline or as the path of
another YAML file (relative to the file that names it); the tyre may be a ``.tir`` file.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from lsd_ocp.config._base import StrictModel
from lsd_ocp.config.differential import DiffConfig
from lsd_ocp.config.gg import GGSettings
from lsd_ocp.config.handling import HandlingSettings
from lsd_ocp.config.tir import warn_static_loads
from lsd_ocp.config.tyre import TyreConfig
from lsd_ocp.config.vehicle import Aero, Brakes, Chassis, Drivetrain, Limits


class CarConfig(StrictModel):
    """A complete car: chassis, drivetrain, brakes, aero, tyre, differential, limits, and the
    settings of the GG-V envelope computed for it."""

    name: str = Field("car", description="a short name used in tables and plot legends")
    description: str = Field("", description="free text")
    vehicle: Chassis = Field(default_factory=Chassis)
    drivetrain: Drivetrain = Field(default_factory=Drivetrain)
    brakes: Brakes = Field(default_factory=Brakes)
    aero: Aero = Field(default_factory=Aero)
    tyre: TyreConfig
    differential: DiffConfig
    limits: Limits = Field(default_factory=Limits)
    gg: GGSettings = Field(default_factory=GGSettings)
    handling: HandlingSettings = Field(default_factory=HandlingSettings)

    @model_validator(mode="after")
    def _tyre_fits_the_car(self) -> CarConfig:
        """Warn (not fail) when the static wheel loads are far from the tyre's nominal load."""
        warn_static_loads(self)
        return self
