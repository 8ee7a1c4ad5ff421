"""Schema of the ``handling:`` section: feasibility grid, phase points, handling weights
(thesis Chapter 6, Sec 6.1-6.5)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from lsd_ocp.config._base import PositiveFloat, StrictModel


class PhasePoint(StrictModel):
    """One cornering-phase point close to the envelope edge (Sec 6.4.1, Fig 6.18a).

    The point is placed relative to the envelope at the speed of the comparison, so that it
    stays inside the envelope of any car: ``ax = ax_fraction * |ax_limit|`` where ``ax_limit`` is
    the envelope's extreme ax on that side (braking for ``ax_fraction < 0``), and
    ``ay = ay_fraction * ay_edge(ax)``.  Alternatively an absolute ``ax`` [m/s^2] may be given.
    """

    name: str
    ax_fraction: float | None = Field(
        None, ge=-1.0, le=1.0, description="ax as a fraction of the envelope's extreme ax [-]"
    )
    ax: float | None = Field(None, description="absolute longitudinal acceleration [m/s^2]")
    ay_fraction: float = Field(
        0.9, gt=0.0, le=1.0, description="ay as a fraction of the envelope edge at that ax [-]"
    )

    @model_validator(mode="after")
    def _one_ax(self) -> PhasePoint:
        if (self.ax_fraction is None) == (self.ax is None):
            raise ValueError("give exactly one of ax_fraction and ax")
        return self


def _default_phases() -> list[PhasePoint]:
    # lsd-ocp defaults shaped after Table 6.6 (20 m/s): braking at about 90 % of the peak
    # deceleration, entry at about half of it, apex at a light brake, exit at 60 % of the peak
    # drive; all at 90 % of the edge's lateral acceleration ("close to the envelope edge").
    return [
        PhasePoint(name="braking", ax_fraction=-0.9, ay_fraction=0.9),
        PhasePoint(name="entry", ax_fraction=-0.5, ay_fraction=0.9),
        PhasePoint(name="apex", ax_fraction=-0.08, ay_fraction=0.9),
        PhasePoint(name="exit", ax_fraction=0.6, ay_fraction=0.9),
    ]


class Weights(StrictModel):
    """Stability/agility weights of the handling objective J = Ws lambda_max - Wa f (Eq 6.37).

    ``schedule = "linear"`` is Eq 6.38-6.39: ``Ws = ay / ay_max(ax)`` rising from
    ``ws_min`` (agile, low ay) to ``ws_max`` (stable, at the edge), ``Wa = 1 - Ws``.  The thesis
    uses ``ws_min = 0``, ``ws_max = 1``; ``schedule = "constant"`` holds ``Ws = ws_max``.
    """

    schedule: Literal["linear", "constant"] = "linear"
    ws_min: float = Field(0.0, ge=0.0, le=1.0, description="Ws at ay = 0 [-]")
    ws_max: float = Field(1.0, ge=0.0, le=1.0, description="Ws at the envelope edge [-]")
    stability_scale: PositiveFloat = Field(
        1.0, description="divides lambda_max in J [1/s]; 1 reproduces Eq 6.37 as printed"
    )
    agility_scale: PositiveFloat = Field(
        1.0, description="divides the normalised bandwidth in J [-]; 1 reproduces Eq 6.37"
    )


class BodePoint(StrictModel):
    """A point at which the steer -> yaw-rate frequency response is plotted (Figs 6.14-6.15)."""

    speed: PositiveFloat = Field(description="[m/s]")
    ax: float = Field(description="[m/s^2]")
    ay: float = Field(ge=0.0, description="[m/s^2]")


class HandlingSettings(StrictModel):
    """How the handling maps inside the GG envelope are computed (Chapter 6)."""

    grid_step: PositiveFloat = Field(
        0.2, le=5.0, description="spacing of the (ax, ay) feasibility grid [m/s^2] (Sec 6.3.2)"
    )
    speeds: list[PositiveFloat] | None = Field(
        None, description="speeds of the maps [m/s]; default: the gg speeds"
    )
    edge_margin: float = Field(
        0.0, ge=0.0, description="grid points closer than this to the envelope edge are skipped "
        "[m/s^2]"
    )
    freq_min: PositiveFloat = Field(0.01, description="lowest frequency of the Bode grid [Hz]")
    freq_max: PositiveFloat = Field(50.0, description="highest frequency of the Bode grid [Hz]")
    freq_points: int = Field(200, ge=20, description="points of the log frequency grid")
    phases: list[PhasePoint] = Field(default_factory=_default_phases, min_length=1)
    phase_speeds: list[PositiveFloat] = Field(
        default_factory=lambda: [20.0, 60.0], description="speeds of Tables 6.6-6.7 [m/s]"
    )
    weights: Weights = Field(default_factory=Weights)
    pressure_levels: int = Field(
        9, ge=3, description="clutch-pressure levels searched per point by the handling-optimal "
        "active LSD before the golden-section refinement"
    )
    bode_points: list[BodePoint] = Field(default_factory=list)
    max_sideslip_deg: PositiveFloat = Field(
        8.0, lt=45.0, description="beta_max of the feasibility NLP [deg] (as gg)"
    )

    @field_validator("grid_step")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError(f"must be a finite positive number of m/s^2, got {v}")
        return v

    @model_validator(mode="after")
    def _freqs(self) -> HandlingSettings:
        if self.freq_max <= self.freq_min:
            raise ValueError(
                f"freq_max ({self.freq_max} Hz) must exceed freq_min ({self.freq_min} Hz)"
            )
        return self

    @property
    def max_sideslip(self) -> float:
        """[rad]"""
        return math.radians(self.max_sideslip_deg)
