"""A track of the study API: a validated track file, its geometry and the car it names.

A track file (``tracks/*.yaml``) names the vehicle, the method, the geometry source, the road
friction scale and the QSS and transient settings; :class:`Track` keeps all of them with the
built geometry (:class:`lsd_ocp.track.Track`: centreline, curvature, widths).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lsd_ocp.api.car import Car
from lsd_ocp.config.lap import LapConfig
from lsd_ocp.config.loader import Source, load_data
from lsd_ocp.config.track_file import build_lap_track, load_lap_config
from lsd_ocp.track import Track as Geometry

__all__ = ["Track"]


@dataclass(frozen=True, eq=False)
class Track:
    """A track file: ``config`` (:class:`~lsd_ocp.config.lap.LapConfig`), its ``geometry``,
    the resolved YAML text and the file it came from."""

    config: LapConfig
    geometry: Geometry
    yaml_text: str
    path: Path

    @classmethod
    def load(cls, path: str | Path, *, friction: float | None = None) -> Track:
        """Read and validate a track file and build its geometry.

        ``friction`` replaces the file's road friction scale (as ``lap --friction``).  Raises
        ConfigError / InputError naming the file (or its source file) and the key.
        """
        cfg, text = load_lap_config(path, friction=friction)
        return cls(cfg, build_lap_track(path, cfg), text, Path(path))

    @property
    def name(self) -> str:
        """The track file's ``name``."""
        return self.config.name

    @property
    def car(self) -> Car:
        """The car the track file names (its ``vehicle:``)."""
        data, src = load_data(self.path)
        vehicle = data.get("vehicle") if isinstance(data, dict) else None
        files = {k[1:]: f for k, f in src.files.items() if k[:1] == ("vehicle",)}
        files.setdefault((), src.locate(("vehicle",))[0])
        lines = {k[1:]: v for k, v in src.lines.items() if k[:1] == ("vehicle",)}
        return Car.from_config(self.config.vehicle, path=files[()], data=vehicle,
                               source=Source(files=files, lines=lines))

    @property
    def friction(self) -> float:
        """The road friction scale of the file (thesis Sec 7.3.1) [1]; with friction sectors,
        their base (``friction_scale``; λμ(s) is ``config.friction_at(s)``)."""
        return self.config.friction_base

    @property
    def length(self) -> float:
        """Centreline length [m]."""
        return float(self.geometry.length)

    @property
    def closed(self) -> bool:
        """Whether the track is a closed circuit."""
        return bool(self.geometry.closed)

    @property
    def settings(self) -> Any:
        """The file's ``transient:`` settings (:class:`~lsd_ocp.config.ocp.TransientSettings`)."""
        return self.config.transient

    def __repr__(self) -> str:
        kind = "closed" if self.closed else "open"
        return f"Track({self.name!r}, {self.length:.0f} m, {kind}, from {self.path})"
