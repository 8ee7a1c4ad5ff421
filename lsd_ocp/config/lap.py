"""Schema of a track file: the car, the method, the track source and the lap settings.

A track file names the vehicle config (``vehicle:``, usually a path to a car YAML), the method
(``qss`` or ``transient``), the track geometry (``source:``, see ``config/track.py``) and the
road friction scale of thesis Sec 7.3.1 (``friction``, multiplying both tyre friction peaks):
a number (the whole lap), or a list of sectors ``[{from_m, to_m, scale}, ...]`` on a base of 1,
blended over :data:`FRICTION_BLEND` metres; ``friction_scale`` (what ``--friction`` sets on a
file with sectors) multiplies either form.  :meth:`LapConfig.friction_at` gives λμ(s).
Optional ``sectors: [s1, s2, ...]``: the sector boundaries [m] along the centreline that
``lsd-ocp compare`` times (default: thirds of the lap); :func:`check_sectors` checks them
against the track's length once the geometry is built.
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, Discriminator, Field, Tag, model_validator

from lsd_ocp.config._base import (
    Bounded,
    BoundedInt,
    IncreasingSpeeds,
    Speed,
    StrictModel,
    field_error,
)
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


#: Blend length of a friction sector's edges [m]: the scale changes as
#: ``0.5 * (tanh((s - from_m) / FRICTION_BLEND) - tanh((s - to_m) / FRICTION_BLEND))``, so the
#: step is smooth (C-infinity, for the transient OCP) and complete, in float64, 200 m away.
FRICTION_BLEND = 5.0


class FrictionSector(StrictModel):
    """A stretch of road with its own friction scale (a wet or a grippy sector)."""

    from_m: Bounded(0.0, 1.0e6, "m") = Field(
        description="start of the sector along the centreline [m]"
    )
    to_m: Bounded(0.0, 1.0e6, "m", lo_open=True) = Field(
        description="end of the sector along the centreline [m] (after from_m)"
    )
    scale: Bounded(0.05, 2.0, "1") = Field(
        description="road friction scale in the sector (λμ, Sec 7.3.1) [-]; 1 outside"
    )

    @model_validator(mode="after")
    def _ordered(self) -> FrictionSector:
        if self.to_m <= self.from_m:
            raise field_error("to_m", f"expected the end of the sector after its start "
                              f"(from_m: {self.from_m:g} m), got to_m: {self.to_m:g} m",
                              self.to_m)
        return self


def _sectors_apart(values: list[FrictionSector]) -> list[FrictionSector]:
    if not values:
        raise ValueError("expected a list of sectors {from_m, to_m, scale}, got an empty list "
                         "(give a number for one friction scale over the whole lap)")
    for a, b in pairwise(values):
        if b.from_m < a.to_m:
            raise ValueError(f"expected sectors in order along the track, not overlapping: "
                             f"from_m: {b.from_m:g} m starts before the previous sector ends "
                             f"(to_m: {a.to_m:g} m)")
    return values


def _friction_form(value: Any) -> str:
    return "friction[sectors]" if isinstance(value, list) else "friction[number]"


#: ``friction``: one scale for the whole lap, or sectors on a base of 1 (tags name the forms
#: inside brackets, which the loader drops from error locations).
FrictionField = Annotated[
    Annotated[Bounded(0.05, 2.0, "1"), Tag("friction[number]")]
    | Annotated[list[FrictionSector], AfterValidator(_sectors_apart), Tag("friction[sectors]")],
    Discriminator(_friction_form),
]


def friction_profile(
    s: Any, friction: float | list[FrictionSector], scale: float = 1.0
) -> np.ndarray:
    """Road friction scale λμ(s) [-] at centreline distances ``s`` [m]: ``scale`` times the
    number ``friction``, or times 1 plus each sector's ``scale - 1`` over its smooth box of
    edge width :data:`FRICTION_BLEND` (sectors do not overlap, so the boxes add)."""
    s = np.asarray(s, dtype=float)
    if not isinstance(friction, list):
        return np.full(s.shape, float(scale) * float(friction))
    out = np.ones(s.shape)
    for sec in friction:
        box = 0.5 * (np.tanh((s - sec.from_m) / FRICTION_BLEND)
                     - np.tanh((s - sec.to_m) / FRICTION_BLEND))
        out = out + (sec.scale - 1.0) * box
    return float(scale) * out


class LapConfig(StrictModel):
    """A track file."""

    name: str = Field("track", description="a short name for tables and plots")
    description: str = Field("", description="free text")
    vehicle: CarConfig
    method: Literal["qss", "transient"] = Field("qss", description="QSS (Sec 5.3) or transient")
    source: TrackSource
    friction: FrictionField = Field(
        1.0, description="road friction scale (λμ, Sec 7.3.1) [-]: a number for the whole "
        "lap, or a list of sectors {from_m, to_m, scale} on a base of 1 (docs/tracks.md)"
    )
    friction_scale: Bounded(0.05, 2.0, "1") = Field(
        1.0, description="multiplies the friction profile (what --friction sets when "
        "friction is a sector list) [-]"
    )
    sectors: SectorList | None = Field(
        None, description="sector boundaries along the centreline [m] (strictly increasing, "
        "inside the lap) for the sector times of lsd-ocp compare; default: thirds of the lap"
    )
    qss: QSSLapSettings = Field(default_factory=QSSLapSettings)
    transient: TransientSettings = Field(default_factory=TransientSettings)

    @property
    def friction_sectors(self) -> bool:
        """The road friction is given by sectors (not one number for the lap)."""
        return isinstance(self.friction, list)

    @property
    def friction_base(self) -> float:
        """The scalar friction scale [-]: the number times ``friction_scale``, or
        ``friction_scale`` alone for sectors (their base is 1)."""
        base = 1.0 if self.friction_sectors else float(self.friction)
        return float(self.friction_scale) * base

    def friction_at(self, s: Any) -> np.ndarray:
        """λμ(s) [-] at centreline distances ``s`` [m] (see :func:`friction_profile`)."""
        return friction_profile(s, self.friction, self.friction_scale)
