"""Schema of a sweep file (thesis Sec 5.4-5.6 studies): :class:`SweepSpec` and its metrics.

A sweep file names a base car (``base:``), fixed overrides (``set:``), the parameters to vary
(``parameters:``, config key path -> a grid ``{start, stop, step}`` or a list of values), the
metric (``metric:``, one of ``gg_area``, ``qss_lap``, ``transient``) and how to run it
(``workers``, ``scheduler``, ``batch_size``, ``output``).  This module is what such a file may
hold; :mod:`lsd_ocp.sweeps.spec` reads one (:func:`~lsd_ocp.sweeps.spec.load_sweep`), expands it
into points and validates each point against the car and track schemas.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator

from lsd_ocp.config._base import (
    Bounded,
    BoundedInt,
    IncreasingSpeeds,
    StrictModel,
    field_error,
)

__all__ = [
    "DEFAULT_MAP_POINTS",
    "MAX_GRID_MAGNITUDE",
    "MAX_GRID_VALUES",
    "MAX_POINTS",
    "TRACK_PREFIX",
    "GGAreaMetric",
    "Metric",
    "QSSLapMetric",
    "SweepSpec",
    "TransientMetric",
    "grid_values",
]

#: Default boundary points per envelope of a sweep's GG-V map (the lap job uses 37).  25 needs
#: 2/3 of the NLP solves; on Brands Hatch its lap time differed from the 37-point one by 0.1 s
#: (0.1 %), a bias shared by all points of a sweep but as large as some setup effects.
DEFAULT_MAP_POINTS = 25
#: Values per parameter above which a grid is refused as a probable typo.
MAX_GRID_VALUES = 10_000
#: Most points of one sweep (the product of the parameters' value counts), refused before any
#: point is built: at about a second per GG-area point this is a day of one core.
MAX_POINTS = 100_000
TRACK_PREFIX = "track."
#: Largest magnitude of a grid's start, stop and step, and of a listed number: beyond it no
#: config value is plausible (the schema's ranges are far narrower), so it is a typo.
MAX_GRID_MAGNITUDE = 1.0e12


def grid_values(start: float, stop: float, step: float) -> list[float | int]:
    """Values ``start, start + step, ...`` up to ``stop`` inclusive (within 1e-9 of a step).

    Integers when ``start`` and ``step`` are integers; values are rounded to 12 significant
    digits so that ``0.1``-steps give the numbers the user wrote.
    """
    for name, v in (("start", start), ("stop", stop), ("step", step)):
        if not math.isfinite(v) or abs(v) > MAX_GRID_MAGNITUDE:
            raise ValueError(f"grid {name} must be a finite number of magnitude at most "
                             f"{MAX_GRID_MAGNITUDE:g}, got {v!r}")
    if not step > 0:
        raise ValueError(f"step must be > 0, got {step!r}")
    if stop < start:
        raise ValueError(f"empty grid: stop ({stop:g}) is below start ({start:g})")
    n = math.floor((stop - start) / step + 1e-9) + 1
    if n > MAX_GRID_VALUES:
        raise ValueError(f"grid of {n} values (more than {MAX_GRID_VALUES}); check the step")
    as_int = all(float(v).is_integer() for v in (start, step))
    out: list[float | int] = []
    for i in range(n):
        v = start + i * step
        out.append(round(v) if as_int else float(f"{v:.12g}"))
    return out


def _values(v: Any) -> list[Any]:
    """A parameter's values: a list as given, or a ``{start, stop, step}`` grid expanded."""
    if isinstance(v, dict):
        keys = {"start", "stop", "step"}
        unknown = sorted(set(v) - keys, key=str)
        if unknown:
            raise ValueError(f"unknown grid key {unknown[0]!r}; a grid has start, stop and step")
        missing = sorted(keys - set(v))
        if missing:
            raise ValueError(f"a grid needs start, stop and step; {missing[0]} is missing")
        for k in ("start", "stop", "step"):
            if isinstance(v[k], bool) or not isinstance(v[k], int | float):
                raise ValueError(f"grid {k} must be a number, got {v[k]!r}")
        return grid_values(v["start"], v["stop"], v["step"])
    if isinstance(v, list | tuple):
        if not v:
            raise ValueError("empty list of values")
        for i, x in enumerate(v):
            bad = _bad_number(x)
            if bad is not None:
                raise ValueError(f"value [{i}]: {bad}")
        return list(v)
    raise ValueError(
        f"expected a grid {{start, stop, step}} or a list of values, got {type(v).__name__}"
    )


def _bad_number(x: Any) -> str | None:
    """Why a listed value (or a number inside a listed mapping or list) is not a plausible
    number, or None."""
    if isinstance(x, float) and (not math.isfinite(x) or abs(x) > MAX_GRID_MAGNITUDE):
        return (f"numbers must be finite and of magnitude at most {MAX_GRID_MAGNITUDE:g}, "
                f"got {x!r}")
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) > MAX_GRID_MAGNITUDE:
        return f"numbers must be of magnitude at most {MAX_GRID_MAGNITUDE:g}, got {x!r}"
    if isinstance(x, dict):
        return next((b for b in map(_bad_number, x.values()) if b is not None), None)
    if isinstance(x, list | tuple):
        return next((b for b in map(_bad_number, x) if b is not None), None)
    return None


Values = Annotated[list[Any], BeforeValidator(_values)]


class GGAreaMetric(StrictModel):
    """GG envelope area per speed (thesis Sec 5.2, Table 5.2); the objective is the mean area
    over the speeds (maximised)."""

    type: Literal["gg_area"]
    speeds: IncreasingSpeeds | None = Field(
        None, min_length=1, description="envelope speeds [m/s]; default: the car's gg.speeds")
    points: BoundedInt(9, 1441) = Field(
        DEFAULT_MAP_POINTS, description="boundary points per envelope")
    friction: Bounded(0.05, 2.0, "1") = Field(1.0, description="road friction scale [-]")



class QSSLapMetric(StrictModel):
    """QSS lap time on a track file (thesis Sec 5.3); minimised."""

    type: Literal["qss_lap"]
    track: dict[str, Any] = Field(description="the track file (a path to a track YAML)")
    points: BoundedInt(9, 1441) = Field(
        DEFAULT_MAP_POINTS, description="boundary points per envelope of the GG-V map")
    speeds: IncreasingSpeeds | None = Field(
        None, min_length=2,
        description="GG-V map speeds [m/s]; default: the track file's qss.speeds, else 7 "
        "speeds from 10 m/s to 98 % of the rev-limited top speed")


class TransientMetric(StrictModel):
    """Minimum time of the transient OCP (thesis Ch. 7) on a track file (a manoeuvre such as
    the 90-degree bend of Sec 7.2.1); minimised.

    ``settings`` are keys of :class:`lsd_ocp.config.ocp.TransientSettings`; they are merged
    into the track file's ``transient:`` section (key by key, ``ipopt`` too), so the settings
    the file leaves out keep the track file's values, and a ``track.transient.<key>`` parameter
    varies one of them.
    """

    type: Literal["transient"]
    track: dict[str, Any] = Field(description="the track file (a path to a track YAML)")
    settings: dict[str, Any] = Field(
        default_factory=dict,
        description="transient problem settings (config/ocp.py TransientSettings) merged "
        "over the track file's transient section")

    @field_validator("settings")
    @classmethod
    def _settings(cls, v: dict[str, Any]) -> dict[str, Any]:
        if v:
            from pydantic import ValidationError

            from lsd_ocp.config.ocp import TransientSettings

            try:
                TransientSettings.model_validate(v)
            except ValidationError as exc:
                err = exc.errors(include_url=False)[0]
                where = ".".join(str(x) for x in err.get("loc", ()))
                msg = err.get("msg", "invalid")
                if err.get("type") == "extra_forbidden" and len(err.get("loc", ())) == 1:
                    msg = ("unknown key; valid keys here: "
                           + ", ".join(sorted(TransientSettings.model_fields)))
                raise ValueError(f"{where}: {msg}") from None
        return v


Metric = Annotated[GGAreaMetric | QSSLapMetric | TransientMetric, Field(discriminator="type")]


class SweepSpec(StrictModel):
    """A sweep file."""

    name: str = Field("sweep", description="a short name for tables, plots and the output")
    description: str = Field("", description="free text")
    base: dict[str, Any] | None = Field(
        None, description="the base car (a path to a car YAML); default: the track's vehicle")
    set: dict[str, Any] = Field(
        default_factory=dict, description="fixed overrides of the base: key path -> value")
    parameters: dict[str, Values] = Field(
        min_length=1, description="key path -> grid {start, stop, step} or list of values")
    metric: Metric
    scheduler: str | None = Field(
        None, description="Dask scheduler address (tcp://HOST:PORT); default: local processes")
    workers: BoundedInt(1, 4096) | None = Field(
        None, description="local processes; default: all cores")
    batch_size: BoundedInt(1, 1_000_000) = Field(1, description="points per task")
    output: str | None = Field(
        None, description="HDF5 file (relative to the working directory); default "
        "results/<name>_sweep.h5")

    @field_validator("parameters", "set")
    @classmethod
    def _paths(cls, v: dict[str, Any]) -> dict[str, Any]:
        for kp in v:
            if not isinstance(kp, str) or not kp or any(not s for s in kp.split(".")):
                raise ValueError(f"invalid key path {kp!r}; use dotted names like "
                                 "differential.friction_faces")
        return v

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        if self.base is None and not hasattr(self.metric, "track"):
            raise ValueError("base (the car file) is required with the gg_area metric")
        if not hasattr(self.metric, "track"):
            for kp in (*self.parameters, *self.set):
                if kp.startswith(TRACK_PREFIX):
                    raise ValueError(f"{kp}: track parameters need a lap metric with a track")
        for kp in self.parameters:
            if kp in self.set:
                raise ValueError(f"{kp} is both fixed (set) and varied (parameters)")
        n = math.prod(len(v) for v in self.parameters.values())
        if n > MAX_POINTS:
            counts = " x ".join(str(len(v)) for v in self.parameters.values())
            raise field_error("parameters", f"{counts} = {n:,} points; at most {MAX_POINTS:,} "
                              "per sweep (coarser grids, or several sweeps)")
        if self.scheduler is not None and "://" not in self.scheduler:
            raise ValueError(f"scheduler must be an address like tcp://HOST:PORT, got "
                             f"{self.scheduler!r}")
        return self

    @property
    def objective(self) -> tuple[str, str, str]:
        """(name, units, 'min' or 'max') of the sweep's objective."""
        if self.metric.type == "gg_area":
            return "gg_area_mean", "(m/s^2)^2", "max"
        return "lap_time", "s", "min"
