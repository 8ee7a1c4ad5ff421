"""Schema of a track file: the car, the method, the track source and the lap settings.

A track file names the vehicle config (``vehicle:``, usually a path to a car YAML), the method
(``qss`` or ``transient``), the track geometry (``source:``, see ``config/track.py``) and the
road friction scale of thesis Sec 7.3.1 (``friction``, multiplying both tyre friction peaks).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from lsd_ocp.config._base import Bounded, BoundedInt, IncreasingSpeeds, Speed, StrictModel
from lsd_ocp.config.car import CarConfig
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.config.track import TrackSource


class QSSLapSettings(StrictModel):
    """The QSS lap of thesis Sec 5.3: GG-V map speeds and the start of an open track."""

    speeds: IncreasingSpeeds | None = Field(
        None,
        description="speeds of the GG-V map used along the lap [m/s]; default: 10 m/s up to "
        "98 % of the rev-limited top speed, in 7 steps",
    )
    points: BoundedInt(9, 1441) = Field(
        37, description="boundary points per envelope of the lap's map"
    )
    start_speed: Speed | None = Field(
        None, description="open tracks: speed at the start [m/s]; default: the cornering limit"
    )


class LapConfig(StrictModel):
    """A track file."""

    name: str = Field("track", description="a short name for tables and plots")
    description: str = Field("", description="free text")
    vehicle: CarConfig
    method: Literal["qss", "transient"] = Field("qss", description="QSS (Sec 5.3) or transient")
    source: TrackSource
    friction: Bounded(0.05, 2.0, "1") = Field(
        1.0, description="road friction scale (λμ, Sec 7.3.1) [-]"
    )
    qss: QSSLapSettings = Field(default_factory=QSSLapSettings)
    transient: TransientSettings = Field(default_factory=TransientSettings)
