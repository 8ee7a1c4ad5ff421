"""Schema of the ``source:`` section of a track file: where the track geometry comes from.

Three kinds, chosen by ``type`` (a discriminated union, :data:`TrackSource`):

``csv``
    A centreline in the TUMFTM racetrack-database format (``file``), smoothed by a cubic
    smoothing spline (``smoothing``: wavelength in m halved by the smoothing).
``segments``
    Straights and circular arcs, e.g.
    ``[{straight: 100}, {arc: {radius: 30, angle_deg: 90, direction: right}}, {straight: 100}]``,
    with an optional clothoid-like easing length ``transition`` (m).
``logged``
    Logged speed and lateral acceleration (``file``), turned into curvature by thesis
    Eq 4.51 after a Chebyshev type II low-pass filter (``filter``).

Each source has ``build(name=None) -> Track`` (geometry errors raise
:class:`lsd_ocp.track.TrackError`).  Lengths are in m; angles carry ``_deg``.  Conventions
(curvature positive for right-hand turns, lateral offset positive to the right) are in
``docs/tracks.md``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from lsd_ocp import track as _track
from lsd_ocp.config._base import (
    Bounded,
    BoundedInt,
    FilePath,
    StrictModel,
    field_error,
    is_file,
)
from lsd_ocp.track import Track

__all__ = [
    "Arc",
    "CsvSource",
    "LoggedFilter",
    "LoggedSource",
    "SegmentSpec",
    "SegmentsSource",
    "TrackSource",
]


def _existing(path: Path) -> Path:
    if not is_file(path):
        raise ValueError(f"file not found: {path}")
    return Path(path)


class _Widths(StrictModel):
    """Constant widths: ``width`` (total, split equally) or ``width_left`` and ``width_right``."""

    width: Bounded(1.0, 200.0, "m") | None = Field(
        None, description="total track width [m], split equally left and right"
    )
    width_left: Bounded(0.2, 100.0, "m") | None = Field(
        None, description="centreline to left edge t_l [m] (thesis Eq 7.15-7.16)"
    )
    width_right: Bounded(0.2, 100.0, "m") | None = Field(
        None, description="centreline to right edge t_r [m] (thesis Eq 7.15-7.16)"
    )

    @model_validator(mode="after")
    def _one_width(self) -> Any:
        sides = (self.width_left is not None, self.width_right is not None)
        if self.width is not None and any(sides):
            raise ValueError("give either width or width_left and width_right, not both")
        if self.width is None and not all(sides):
            raise ValueError(
                "give the track width: width (total) or both width_left and width_right"
            )
        return self

    @property
    def half_widths(self) -> tuple[float, float]:
        """(left, right) distances from the centreline to the edges [m]."""
        if self.width is not None:
            return 0.5 * self.width, 0.5 * self.width
        return float(self.width_left or 0.0), float(self.width_right or 0.0)


class CsvSource(StrictModel):
    """A TUMFTM-format centreline CSV (``# x_m,y_m,w_tr_right_m,w_tr_left_m``)."""

    type: Literal["csv"]
    file: FilePath = Field(description="the centreline CSV (path relative to the YAML file)")
    closed: bool = Field(True, description="the file holds a closed loop stored open")
    reverse: bool = Field(False, description="drive the track in the opposite direction")
    smoothing: Bounded(0.0, 1000.0, "m") = Field(
        _track.CSV_SMOOTHING,
        description="smoothing-spline wavelength [m] whose wiggles are halved; 0 interpolates",
    )
    step: Bounded(0.01, 100.0, "m") = Field(_track.DEFAULT_STEP, description="output grid step [m]")
    allow_self_crossing: bool = Field(
        False, description="accept a centreline that crosses itself (figure-of-eight circuit)"
    )

    @field_validator("file")
    @classmethod
    def _file_exists(cls, v: Path) -> Path:
        return _existing(v)

    def build(self, name: str | None = None) -> Track:
        """The track (raises :class:`~lsd_ocp.track.TrackError` on bad file contents)."""
        return _track.track_from_csv(
            self.file,
            closed=self.closed,
            reverse=self.reverse,
            smoothing=self.smoothing,
            step=self.step,
            name=name,
            allow_self_crossing=self.allow_self_crossing,
        )


class Arc(StrictModel):
    """A circular arc: ``radius`` [m], ``angle_deg`` [deg] and ``direction``."""

    radius: Bounded(1.0, 1.0e5, "m") = Field(description="radius of the centreline [m]")
    angle_deg: Bounded(0.0, 3600.0, "deg", lo_open=True) = Field(
        description="angle turned [deg], up to ten full turns"
    )
    direction: Literal["left", "right"] = Field(description="turn direction")

    @property
    def angle(self) -> float:
        """Angle turned [rad]."""
        return math.radians(self.angle_deg)


class SegmentSpec(StrictModel):
    """One piece: ``{straight: LENGTH}`` or ``{arc: {radius, angle_deg, direction}}``."""

    straight: Bounded(1e-3, 1.0e5, "m") | None = Field(
        None, description="length of a straight [m]"
    )
    arc: Arc | None = Field(None, description="a circular arc")

    @model_validator(mode="after")
    def _exactly_one(self) -> SegmentSpec:
        if (self.straight is None) == (self.arc is None):
            raise ValueError(
                "each segment must be {straight: LENGTH} or "
                "{arc: {radius: R, angle_deg: A, direction: left|right}}"
            )
        return self

    def segment(self) -> _track.Segment:
        """As a (length [m], curvature [1/m, + right]) piece."""
        if self.arc is not None:
            return _track.arc(self.arc.radius, self.arc.angle, self.arc.direction)
        return _track.straight(float(self.straight or 0.0))


class SegmentsSource(_Widths):
    """Straights and arcs; piecewise-constant curvature (optionally eased by clothoids)."""

    type: Literal["segments"]
    segments: list[SegmentSpec] = Field(min_length=1, description="the pieces, in driving order")
    closed: bool = Field(False, description="the pieces form a loop (checked)")
    transition: Bounded(0.0, 1.0e4, "m") = Field(
        0.0,
        description="clothoid easing length [m]: curvature steps become linear ramps of this "
        "length centred on each joint (0: exact steps)",
    )
    step: Bounded(0.01, 100.0, "m") = Field(_track.DEFAULT_STEP, description="output grid step [m]")
    closure_tolerance: Bounded(1e-6, 1000.0, "m") = Field(
        _track.CLOSURE_TOLERANCE, description="closed loops: largest end-to-start gap [m]"
    )
    closure_tolerance_deg: Bounded(1e-6, 180.0, "deg") = Field(
        math.degrees(_track.CLOSURE_TOLERANCE_ANGLE),
        description="closed loops: largest heading mismatch [deg] from a multiple of 360",
    )
    allow_self_crossing: bool = Field(False, description="accept a self-crossing centreline")

    @model_validator(mode="after")
    def _transition_fits(self) -> SegmentsSource:
        shortest = min(self._pieces(), key=lambda p: p.length)
        if self.transition > shortest.length:
            raise field_error(
                "transition",
                f"transition {self.transition:g} m is longer than the shortest segment "
                f"({shortest.length:g} m)",
                self.transition,
            )
        return self

    def _pieces(self) -> list[_track.Segment]:
        return [seg.segment() for seg in self.segments]

    @property
    def closure_tolerance_angle(self) -> float:
        """Closure heading tolerance [rad]."""
        return math.radians(self.closure_tolerance_deg)

    def build(self, name: str | None = None) -> Track:
        """The track (raises :class:`~lsd_ocp.track.TrackError` if a closed loop does not
        close)."""
        left, right = self.half_widths
        return _track.track_from_segments(
            self._pieces(),
            width_left=left,
            width_right=right,
            closed=self.closed,
            transition=self.transition,
            step=self.step,
            closure_tolerance=self.closure_tolerance,
            closure_tolerance_angle=self.closure_tolerance_angle,
            name=name or "segments",
            allow_self_crossing=self.allow_self_crossing,
        )


class LoggedFilter(StrictModel):
    """Chebyshev type II low-pass filter, applied forwards and backwards along the distance."""

    order: BoundedInt(1, 12) = Field(_track.LOGGED_FILTER_ORDER, description="filter order")
    attenuation_db: Bounded(1.0, 200.0, "dB") = Field(
        _track.LOGGED_ATTENUATION_DB, description="minimum stopband attenuation [dB]"
    )
    stopband_wavelength: Bounded(0.1, 1.0e4, "m") = Field(
        _track.LOGGED_STOPBAND_WAVELENGTH,
        description="stopband edge as a wavelength along the track [m]; shorter features "
        "are removed",
    )


class LoggedSource(_Widths):
    """Logged speed and lateral acceleration -> curvature kappa = a_y / U^2 (thesis Eq 4.51).

    The CSV has a header row naming ``speed_m_s``, ``ay_m_s2`` and ``time_s`` or
    ``distance_m``; ``#`` lines are comments.
    """

    type: Literal["logged"]
    file: FilePath = Field(description="the log CSV (path relative to the YAML file)")
    closed: bool = Field(False, description="the log covers exactly one closed lap")
    step: Bounded(0.01, 100.0, "m") = Field(_track.DEFAULT_STEP, description="output grid step [m]")
    ay_positive: Literal["right", "left"] = Field(
        "right", description="direction of positive lateral acceleration in the log (SAE: right)"
    )
    filter: LoggedFilter = Field(default_factory=LoggedFilter)
    allow_self_crossing: bool = Field(False, description="accept a self-crossing line")

    @field_validator("file")
    @classmethod
    def _file_exists(cls, v: Path) -> Path:
        return _existing(v)

    def build(self, name: str | None = None) -> Track:
        """The reconstructed line (raises :class:`~lsd_ocp.track.TrackError` on bad data)."""
        left, right = self.half_widths
        return _track.track_from_logged_csv(
            self.file,
            width_left=left,
            width_right=right,
            closed=self.closed,
            step=self.step,
            ay_positive=self.ay_positive,
            filter_order=self.filter.order,
            attenuation_db=self.filter.attenuation_db,
            stopband_wavelength=self.filter.stopband_wavelength,
            name=name,
            allow_self_crossing=self.allow_self_crossing,
        )


#: The ``source:`` section of a track file (discriminated on ``type``).
TrackSource = Annotated[CsvSource | SegmentsSource | LoggedSource, Field(discriminator="type")]

