"""Schema of the ``handling:`` section: feasibility grid, phase points, handling weights
(thesis Chapter 6, Sec 6.1-6.5)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from lsd_ocp.config._base import Bounded, BoundedInt, Speed, StrictModel, field_error


class PhasePoint(StrictModel):
    """One cornering-phase point close to the envelope edge (Sec 6.4.1, Fig 6.18a).

    The point is placed relative to the envelope at the speed of the comparison, so that it
    stays inside the envelope of any car: ``ax = ax_fraction * |ax_limit|`` where ``ax_limit`` is
    the envelope's extreme ax on that side (braking for ``ax_fraction < 0``), and
    ``ay = ay_fraction * ay_edge(ax)``.  Alternatively an absolute ``ax`` [m/s^2] may be given.
    """

    name: str
    ax_fraction: Bounded(-1.0, 1.0, "1") | None = Field(
        None, description="ax as a fraction of the envelope's extreme ax [-]"
    )
    ax: Bounded(-100.0, 100.0, "m/s^2") | None = Field(
        None, description="absolute longitudinal acceleration [m/s^2]"
    )
    ay_fraction: Bounded(0.0, 1.0, "1", lo_open=True) = Field(
        0.9, description="ay as a fraction of the envelope edge at that ax [-]"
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
    ws_min: Bounded(0.0, 1.0, "1") = Field(0.0, description="Ws at ay = 0 [-]")
    ws_max: Bounded(0.0, 1.0, "1") = Field(1.0, description="Ws at the envelope edge [-]")
    stability_scale: Bounded(1e-6, 1e6, "1/s") = Field(
        1.0, description="divides lambda_max in J [1/s]; 1 reproduces Eq 6.37 as printed"
    )
    agility_scale: Bounded(1e-6, 1e6, "1") = Field(
        1.0, description="divides the normalised bandwidth in J [-]; 1 reproduces Eq 6.37"
    )


class BodePoint(StrictModel):
    """A point at which the steer -> yaw-rate frequency response is plotted (Figs 6.14-6.15)."""

    speed: Speed = Field(description="[m/s]")
    ax: Bounded(-100.0, 100.0, "m/s^2") = Field(description="[m/s^2]")
    ay: Bounded(0.0, 100.0, "m/s^2") = Field(description="[m/s^2]")


class HandlingSettings(StrictModel):
    """How the handling maps inside the GG envelope are computed (Chapter 6)."""

    grid_step: Bounded(0.01, 5.0, "m/s^2") = Field(
        0.2, description="spacing of the (ax, ay) feasibility grid [m/s^2] (Sec 6.3.2)"
    )
    speeds: list[Speed] | None = Field(
        None, description="speeds of the maps [m/s]; default: the gg speeds"
    )
    edge_margin: Bounded(0.0, 100.0, "m/s^2") = Field(
        0.0, description="grid points closer than this to the envelope edge are skipped [m/s^2]"
    )
    freq_min: Bounded(1e-4, 1e4, "Hz") = Field(
        0.01, description="lowest frequency of the Bode grid [Hz]"
    )
    freq_max: Bounded(1e-4, 1e4, "Hz") = Field(
        50.0, description="highest frequency of the Bode grid [Hz]"
    )
    freq_points: BoundedInt(20, 100_000) = Field(
        200, description="points of the log frequency grid"
    )
    phases: list[PhasePoint] = Field(default_factory=_default_phases, min_length=1)
    phase_speeds: list[Speed] = Field(
        default_factory=lambda: [20.0, 60.0], description="speeds of Tables 6.6-6.7 [m/s]"
    )
    weights: Weights = Field(default_factory=Weights)
    pressure_levels: BoundedInt(3, 1000) = Field(
        9,
        description="clutch-pressure levels searched per point by the handling-optimal "
        "active LSD before the golden-section refinement",
    )
    bode_points: list[BodePoint] = Field(default_factory=list)
    max_sideslip_deg: Bounded(0.0, 45.0, "deg", lo_open=True, hi_open=True) = Field(
        8.0, description="beta_max of the feasibility NLP [deg] (as gg)"
    )

    @model_validator(mode="after")
    def _freqs(self) -> HandlingSettings:
        if self.freq_max <= self.freq_min:
            raise field_error(
                "freq_max",
                f"freq_max ({self.freq_max} Hz) must exceed freq_min ({self.freq_min} Hz)",
                self.freq_max,
            )
        return self

    @property
    def max_sideslip(self) -> float:
        """[rad]"""
        return math.radians(self.max_sideslip_deg)
