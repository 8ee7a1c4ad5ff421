"""Reading a sweep file and its expansion into points (thesis Sec 5.4-5.6 studies).

A sweep file (its schema: :class:`lsd_ocp.config.sweep.SweepSpec`) names a base car
(``base:``), fixed overrides (``set:``), the parameters to vary (``parameters:``, config key
path -> a grid ``{start, stop, step}`` or a list of values), the metric (``metric:``, one of
``gg_area``, ``qss_lap``, ``transient``) and how to run it (``workers``, ``scheduler``,
``batch_size``, ``output``).  The file is read with the shared loader, so ``base:``,
``metric.track:`` and list values may be paths of YAML files.

Key paths are dotted paths into the car config (``differential.ramp_angle_drive_deg``,
:func:`lsd_ocp.config.overrides.set_path`); with a lap metric, paths starting with ``track.``
go into the track file (``track.friction``, ``track.transient.step``).  Integer segments index
lists (``drivetrain.gearbox.ratios.5``).  The transient metric's ``settings`` are merged into
the track file's ``transient:`` section before the points are made, so a ``track.transient.*``
parameter overrides them.  A point is the base with its values set; it is validated with the
car (and track) schema, so an unknown key path or a value out of range is reported against the
sweep file's line.

Bad points are refused up front, never run: a sweep of more than
:data:`~lsd_ocp.config.sweep.MAX_POINTS` points, a parameter value or a point that fails the
schema (one line per parameter: its first bad value), and a track geometry that ``lap`` would
reject (``track.source.*`` parameters: the first ``MAX_GEOMETRY_CHECKS`` distinct geometries
are built before any point runs).  Only what shows when a point is solved (a solver that does
not converge, a geometry past that count) is a failed point, stored with its reason in the
result file (``--retry-failed``).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.config.loader import Source, _display, load_data, read_yaml, validate
from lsd_ocp.config.overrides import set_path
from lsd_ocp.config.sweep import TRACK_PREFIX, SweepSpec, TransientMetric
from lsd_ocp.errors import ConfigError

__all__ = ["Point", "Sweep", "load_sweep", "point_key"]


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
