"""Schema of a sweep file and its expansion into points (thesis Sec 5.4-5.6 studies).

A sweep file names a base car (``base:``), fixed overrides (``set:``), the parameters to vary
(``parameters:``, config key path -> a grid ``{start, stop, step}`` or a list of values), the
metric (``metric:``, one of ``gg_area``, ``qss_lap``, ``transient``) and how to run it
(``workers``, ``scheduler``, ``batch_size``, ``output``).  The file is read with the shared
loader, so ``base:``, ``metric.track:`` and list values may be paths of YAML files.

Key paths are dotted paths into the car config (``differential.ramp_angle_drive_deg``);
with a lap metric, paths starting with ``track.`` go into the track file
(``track.friction``, ``track.transient.step``).  Integer segments index lists
(``drivetrain.gearbox.ratios.5``).  The transient metric's ``settings`` are merged into the
track file's ``transient:`` section before the points are made, so a ``track.transient.*``
parameter overrides them.  A point is the base with its values set; it is validated with the
car (and track) schema, so an unknown key path or a value out of range is reported against the
sweep file's line.

Bad points are refused up front, never run: a sweep of more than ``MAX_POINTS`` points, a
parameter value or a point that fails the schema (one line per parameter: its first bad value),
and a track geometry that ``lap`` would reject (``track.source.*`` parameters: the first
``MAX_GEOMETRY_CHECKS`` distinct geometries are built before any point runs).  Only what shows
when a point is solved (a solver that does not converge, a geometry past that count) is a
failed point, stored with its reason in the result file (``--retry-failed``).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator

from lsd_ocp.config._base import (
    Bounded,
    BoundedInt,
    IncreasingSpeeds,
    StrictModel,
    field_error,
)
from lsd_ocp.config.loader import Source, _display, load_data, read_yaml, validate
from lsd_ocp.errors import ConfigError

__all__ = [
    "GGAreaMetric",
    "Point",
    "QSSLapMetric",
    "Sweep",
    "SweepSpec",
    "TransientMetric",
    "grid_values",
    "load_sweep",
    "point_key",
    "set_path",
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


@dataclass(frozen=True)
class Point:
    """One sweep point: its index in grid order, its values by key path, and its key."""

    index: int
    values: dict[str, Any]
    key: str


@dataclass
class Sweep:
    """A loaded sweep: the spec, its resolved base data and the points of its grid."""

    spec: SweepSpec
    path: Path
    car_data: dict[str, Any]
    track_data: dict[str, Any] | None
    labels: dict[str, list[str]]
    points: list[Point] = field(default_factory=list)

    @property
    def parameters(self) -> list[str]:
        return list(self.spec.parameters)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.spec.parameters.values())

    def point_data(self, point: Point) -> tuple[dict[str, Any], dict[str, Any] | None]:
        """The car data and track data (``None`` for ``gg_area``) of ``point``."""
        return _apply(self.car_data, self.track_data, point.values)

    def base_hash(self) -> str:
        """SHA-256 of everything besides the parameters that decides a point's result: the
        resolved base car, the fixed overrides, the metric (with the track) and the content
        of every data file (``.tir``, ``.csv``) they reference."""
        metric = self.spec.metric.model_dump(mode="json")
        blob = {"car": self.car_data, "track": self.track_data, "set": self.spec.set,
                "metric": metric}
        text = json.dumps(blob, sort_keys=True, default=str)
        h = hashlib.sha256(text.encode())
        for f in sorted(_data_files(blob)):
            h.update(f.encode())
            h.update(hashlib.sha256(Path(f).read_bytes()).digest())
        return h.hexdigest()

    def resolved_yaml(self) -> str:
        """The resolved sweep (base, set, parameters as value lists, metric) as YAML."""
        import yaml

        data = self.spec.model_dump(mode="json")
        data["base"] = self.car_data
        return yaml.safe_dump(data, sort_keys=False)


def point_key(values: dict[str, Any]) -> str:
    """A canonical text key of a point's values (JSON, keys in order, floats as repr)."""
    return json.dumps([[k, _canon(v)] for k, v in values.items()], sort_keys=False)


def _canon(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int | float):
        f = float(v)
        return int(f) if f.is_integer() and abs(f) < 2**53 else f
    if isinstance(v, dict):
        return {str(k): _canon(x) for k, x in sorted(v.items(), key=lambda kv: str(kv[0]))}
    if isinstance(v, list | tuple):
        return [_canon(x) for x in v]
    return str(v)


def _data_files(data: Any) -> set[str]:
    out: set[str] = set()
    if isinstance(data, dict):
        for v in data.values():
            out |= _data_files(v)
    elif isinstance(data, list):
        for v in data:
            out |= _data_files(v)
    elif isinstance(data, str) and data.lower().endswith((".tir", ".csv")) and Path(
            data).is_absolute() and Path(data).is_file():
        out.add(data)
    return out


def set_path(data: dict[str, Any], key_path: str, value: Any) -> None:
    """Set ``key_path`` (dotted; integer segments index lists) in ``data`` in place.

    Missing mappings on the way are created (so a section left at its defaults can be
    varied); raises ``ValueError`` where the path runs into a value that is not a section.
    """
    parts = key_path.split(".")
    cur: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "(top level)"
        if isinstance(cur, dict):
            if last:
                cur[part] = copy.deepcopy(value)
                return
            if part not in cur or cur[part] is None:
                cur[part] = {}
            cur = cur[part]
        elif isinstance(cur, list):
            if not part.lstrip("-").isdigit():
                raise ValueError(f"{where} is a list; index it with a number, not {part!r}")
            k = int(part)
            if not -len(cur) <= k < len(cur):
                raise ValueError(f"index {k} is out of range for {where} ({len(cur)} items)")
            if last:
                cur[k] = copy.deepcopy(value)
                return
            cur = cur[k]
        else:
            raise ValueError(f"{where} is a value ({cur!r}), not a section with keys")


def _apply(car: dict[str, Any], track: dict[str, Any] | None,
           values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any] | None]:
    car = copy.deepcopy(car)
    track = copy.deepcopy(track)
    for kp, v in values.items():
        if kp.startswith(TRACK_PREFIX):
            assert track is not None
            set_path(track, kp[len(TRACK_PREFIX):], v)
        else:
            set_path(car, kp, v)
    if track is not None:
        track["vehicle"] = car
    return car, track


def _label(raw: Any, value: Any) -> str:
    if isinstance(raw, str):
        return Path(raw).stem if raw.lower().endswith((".yaml", ".yml")) else raw
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return str(value.get("name") or value.get("type") or json.dumps(value)[:20])
    return str(value)


def load_sweep(path: str | Path, *, check_points: int = 2000) -> Sweep:
    """Read and validate a sweep file; every parameter value (and every point, for grids of
    up to ``check_points`` points) is validated against the car / track schema.

    Raises
    ------
    ConfigError
        One line per problem, located in the sweep file.
    """
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.lap import LapConfig

    path = Path(path)
    raw, raw_lines = read_yaml(path)
    sweep_file = _display(path)
    out = raw.get("output") if isinstance(raw, dict) else None
    if isinstance(out, str) and not out.lower().endswith(".h5"):
        # checked on the raw text: the loader would embed a .yaml output as a section
        line = raw_lines.get(("output",))
        raise ConfigError(f"{sweep_file}{f':{line}' if line else ''}: output: expected an HDF5 "
                          f"file name ending in .h5, got {out!r}")
    data, src = load_data(path)
    spec: SweepSpec = validate(data, SweepSpec, src)

    def where(section: str, kp: str) -> str:
        line = src.lines.get((section, kp))
        return f"{sweep_file}{f':{line}' if line else ''}: {section}.{kp}"

    track = copy.deepcopy(spec.metric.track) if hasattr(spec.metric, "track") else None
    if isinstance(spec.metric, TransientMetric) and track is not None:
        own = track.get("transient")
        track["transient"] = _merge(own if isinstance(own, dict) else {},
                                    spec.metric.settings)
    if spec.base is not None:
        car = copy.deepcopy(spec.base)
    else:
        car = copy.deepcopy(track.get("vehicle")) if track is not None else None
        if not isinstance(car, dict):
            raise ConfigError(f"{sweep_file}: base: the track file has no vehicle section; "
                              "give base (the car file)")
    errors: list[str] = []
    for kp, v in spec.set.items():
        try:
            car, track = _apply(car, track, {kp: v})
        except ValueError as exc:
            errors.append(f"{where('set', kp)}: {exc}")
    if errors:
        raise ConfigError(errors)

    raw_params = raw.get("parameters", {}) if isinstance(raw, dict) else {}
    labels: dict[str, list[str]] = {}
    for kp, vals in spec.parameters.items():
        rv = raw_params.get(kp)
        rv = rv if isinstance(rv, list) and len(rv) == len(vals) else [None] * len(vals)
        labels[kp] = [_label(r, v) for r, v in zip(rv, vals, strict=True)]

    sweep = Sweep(spec=spec, path=path, car_data=car, track_data=track, labels=labels)
    names = list(spec.parameters)
    combos = list(itertools.product(*spec.parameters.values()))
    sweep.points = [
        Point(i, dict(zip(names, c, strict=True)), point_key(dict(zip(names, c, strict=True))))
        for i, c in enumerate(combos)
    ]

    # validate: the base with the fixed overrides, each value alone, then every point
    def check(values: dict[str, Any], section: str, kp: str | None) -> list[str]:
        try:
            c, t = _apply(car, track, values)
        except ValueError as exc:
            return [f"{where(section, kp)}: {exc}" if kp else f"{sweep_file}: {exc}"]
        out: list[str] = []
        for schema, d, prefix in ((CarConfig, c, ""), (LapConfig, t, TRACK_PREFIX)):
            if d is None or (schema is LapConfig and values
                             and not any(k.startswith(TRACK_PREFIX) for k in values)):
                continue
            try:
                validate(d, schema, Source(files={(): path}))
            except ConfigError as exc:
                for m in exc.messages:
                    out.append(_relocate(m, values, prefix, where, section, kp, sweep_file))
        return out

    if spec.base is not None:  # the base car alone first: its errors name its own file and line
        validate(copy.deepcopy(spec.base), CarConfig, _sub_source(src, ("base",)))
    errors = check({}, "set", None)
    if errors:
        raise ConfigError(errors)
    for kp, vals in spec.parameters.items():  # one line per parameter: its first bad value
        bad = [m for v in vals if (m := check({kp: v}, "parameters", kp))]
        if bad:
            more = f" (and {len(bad) - 1} more of its {len(vals)} values)" if len(bad) > 1 else ""
            errors.append(bad[0][0] + more)
    if not errors and len(sweep.points) <= check_points:
        seen: set[str] = set()
        for p in sweep.points:
            for m in check(p.values, "parameters", next(iter(p.values))):
                if m not in seen:
                    seen.add(m)
                    errors.append(f"{m} (point {p.index + 1}: {_point_text(p.values)})")
            if len(errors) >= 10:
                break
    if not errors and track is not None:
        errors = _check_geometries(sweep, car, track, where, sweep_file)
    if errors:
        raise ConfigError(list(dict.fromkeys(errors)))
    return sweep


#: Distinct track geometries of a sweep built before any point runs (each takes 0.1-1 s);
#: the points of further geometries report a bad one as a failed point.
MAX_GEOMETRY_CHECKS = 20


def _check_geometries(sweep: Sweep, car: dict[str, Any], track: dict[str, Any], where: Any,
                      sweep_file: str) -> list[str]:
    """Build each distinct track geometry of the sweep (``track.source.*`` parameters, or the
    track file's own) as ``lap`` would; what ``lap`` would reject is one line naming the
    parameter and the point, so that no point is run on a track that cannot be built."""
    from lsd_ocp.config.lap import LapConfig
    from lsd_ocp.track import TrackError

    src_keys = [k for k in sweep.spec.parameters if k.startswith(f"{TRACK_PREFIX}source")]
    seen: set[str] = set()
    for p in sweep.points:
        values = {k: p.values[k] for k in src_keys}
        _, t = _apply(car, track, values)
        key = json.dumps(t.get("source"), sort_keys=True, default=str)
        if key in seen:
            continue
        seen.add(key)
        if len(seen) > MAX_GEOMETRY_CHECKS:
            break
        try:
            cfg = LapConfig.model_validate(t)
            cfg.source.build(cfg.name)
        except TrackError as exc:
            msg = str(exc)
            if msg.startswith(f"{cfg.name}: "):
                msg = msg[len(cfg.name) + 2:]
            field = f"source.{exc.key}" if exc.key else "source"
            if not values:
                return [f"{sweep_file}: metric.track: {field}: {msg}"]
            named = f"{TRACK_PREFIX}{field}"
            kp, what = (named, "") if named in values else (src_keys[0], f"{field}: ")
            return [f"{where('parameters', kp)}: {what}{msg} (point {p.index + 1}: "
                    f"{_point_text(values)})"]
        except Exception:  # the point's own run reports anything else
            continue
    return []


def _sub_source(src: Source, key: tuple[str, ...]) -> Source:
    """The files and lines of the subtree ``key`` of a loaded file, keyed from that subtree."""
    n = len(key)
    files = {k[n:]: f for k, f in src.files.items() if k[:n] == key}
    files.setdefault((), src.locate(key)[0])
    lines = {k[n:]: v for k, v in src.lines.items() if k[:n] == key}
    return Source(files=files, lines=lines)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with the keys of ``over`` set, mappings merged key by key (copies)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _point_text(values: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in values.items())


def _relocate(msg: str, values: dict[str, Any], prefix: str, where, section: str,
              kp: str | None, sweep_file: str) -> str:
    """Re-locate a loader message about a point onto the sweep file's key."""
    parts = msg.split(": ", 2)
    if len(parts) < 3:
        return f"{sweep_file}: {msg}"
    _, key, text = parts
    if prefix:
        key = key[len("vehicle."):] if key.startswith("vehicle.") else TRACK_PREFIX + key
    if key in values:
        return f"{where(section, key)}: {text}"
    for k in values:
        if key.startswith(k + ".") or key.startswith(k + "["):
            return f"{where(section, k)}: {key[len(k):].lstrip('.')}: {text}"
    if kp is not None and values:
        v = values.get(kp)
        return f"{where(section, kp)}: with {kp} = {v!r}: {key}: {text}"
    return f"{sweep_file}: base: {key}: {text}"
