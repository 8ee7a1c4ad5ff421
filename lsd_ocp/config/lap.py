"""Schema of a track file: the car, the method, the track source and the lap settings.

A track file names the vehicle config (``vehicle:``, usually a path to a car YAML), the method
(``qss`` or ``transient``), the track geometry (``source:``, see ``config/track.py``) and the
road friction scale of thesis Sec 7.3.1 (``friction``, multiplying both tyre friction peaks).
Optional ``sectors: [s1, s2, ...]``: the sector boundaries [m] along the centreline that
``lsd-ocp compare`` times (default: thirds of the lap); :func:`check_sectors` checks them
against the track's length once the geometry is built.
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, Field

from lsd_ocp.config._base import Bounded, BoundedInt, IncreasingSpeeds, Speed, StrictModel
from lsd_ocp.config.car import CarConfig
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.config.track import TrackSource
from lsd_ocp.errors import ConfigError


class QSSLapSettings(StrictModel):
    """The QSS lap of thesis Sec 5.3: GG-V map speeds, the start of an open track and the
    line driven."""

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
    line: Literal["centreline", "min_curvature"] | None = Field(
        None,
        description="the line the QSS lap drives: centreline, or min_curvature (the "
        "minimum-curvature line 1.2 m inside the edges, docs/tracks.md); default: "
        "min_curvature on a closed circuit, centreline on an open track",
    )

    def line_on(self, closed: bool) -> str:
        """The line driven on a ``closed`` circuit or an open track (the default resolved)."""
        if self.line is not None:
            return self.line
        return "min_curvature" if closed else "centreline"


def _sector_list(values: list[float]) -> list[float]:
    if not values:
        raise ValueError("expected a list of increasing sector boundaries in metres along the "
                         "track, got an empty list (leave the key out for thirds of the lap)")
    if any(b <= a for a, b in pairwise(values)):
        raise ValueError(f"expected strictly increasing sector boundaries in metres, got "
                         f"{[float(v) for v in values]}")
    return values


#: Sector boundaries [m] along the centreline: positive, strictly increasing, not empty.
SectorList = Annotated[list[Bounded(0.0, 1.0e6, "m", lo_open=True)],
                       AfterValidator(_sector_list)]


def check_sectors(sectors: list[float] | None, length: float, path: str | Path) -> None:
    """The ``sectors`` of the track file ``path`` lie inside (0, ``length``) [m]; raises the
    one-line ConfigError ``<path>: sectors: ...`` otherwise (the schema checks the rest)."""
    if sectors is None:
        return
    bad = [float(s) for s in sectors if not 0.0 < float(s) < float(length)]
    if bad:
        raise ConfigError(f"{path}: sectors: expected sector boundaries inside the lap, 0 < s < "
                         f"{float(length):.6g} m (the centreline length), got {bad[0]:g} m")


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
    sectors: SectorList | None = Field(
        None, description="sector boundaries along the centreline [m] (strictly increasing, "
        "inside the lap) for the sector times of lsd-ocp compare; default: thirds of the lap"
    )
    qss: QSSLapSettings = Field(default_factory=QSSLapSettings)
    transient: TransientSettings = Field(default_factory=TransientSettings)
