"""``lsd-ocp check``: validate a config file and list its resolved parameters with units."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from lsd_ocp.config._base import is_file
from lsd_ocp.config.loader import (
    Source,
    _display,
    _kind_schemas,
    detect_kind,
    load_data,
    validate,
)
from lsd_ocp.errors import ConfigError

Row = tuple[str, str, str]

#: Optional fields whose default is derived from others, and the property giving it.
_DERIVED = {"roll_centre_height_cg": "h_rc", "wheelbase": "l"}

_UNIT_SUFFIX = {
    "_deg": "deg",
    "_rpm": "rpm",
    "_bar": "bar",
    "_degC": "degC",
    "_mm": "mm",
    "_kSt": "kSt",
}


def _unit_of(name: str, field: Any) -> str:
    for suffix, unit in _UNIT_SUFFIX.items():
        if name.endswith(suffix):
            return unit
    desc = getattr(field, "description", None) or ""
    match = re.search(r"\[([^\]]+)\]", desc)
    return match.group(1) if match else ""


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def describe_model(model: BaseModel, prefix: str = "") -> list[Row]:
    """(key path, value, unit) rows for every field of a validated config, recursively.

    A model that defines ``describe()`` (the tyre and differential sections do) contributes
    its own rows instead, which include derived SI quantities, followed by the values of the
    model equations for it (:func:`_model_rows`).
    """
    if hasattr(model, "describe") and callable(model.describe):
        last = prefix.rstrip(".").rsplit(".", 1)[-1] + "." if prefix else ""
        return [
            (f"{prefix}{n[len(last) :] if last and n.startswith(last) else n}", _fmt(v), u)
            for n, v, u in [*model.describe(), *_model_rows(model)]
        ]
    rows: list[Row] = []
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        key = f"{prefix}{name}"
        if isinstance(value, BaseModel):
            rows.extend(describe_model(value, key + "."))
        elif value is None:
            derived = getattr(model, _DERIVED.get(name, ""), None)
            shown = f"{_fmt(derived)} (derived)" if derived is not None else "(default)"
            rows.append((key, shown, _unit_of(name, field)))
        else:
            rows.append((key, _fmt(value), _unit_of(name, field)))
    return rows


def _model_rows(model: BaseModel) -> list[tuple[str, Any, str]]:
    """Rows computed with the models for a section that has ``describe()`` (the configs do not
    import the models): a tyre's pure-slip peaks, a viscous coupling's torque, an active
    clutch's capacity."""
    from lsd_ocp.config.tyre import MFTyreConfig, SimplifiedTyreConfig

    if isinstance(model, SimplifiedTyreConfig | MFTyreConfig):
        from lsd_ocp.models.tyre import peak_rows

        return peak_rows(model)
    from lsd_ocp.models.differential import derived_rows

    return derived_rows(model) if hasattr(model, "type") else []


def check_config(path: str | Path) -> tuple[str, list[Row]]:
    """Validate ``path`` as whatever config it is; returns its kind and resolved rows.

    The kind comes from the file's top-level keys (:func:`~lsd_ocp.config.loader.detect_kind`;
    a ``.tir`` file is a tyre); a file whose keys match no kind is one error line.
    """
    path = Path(path)
    if path.suffix.lower() == ".tir":
        if not is_file(path):
            raise ConfigError(f"{_display(path)}: file not found")
        data: Any = {"model": "mf", "tir": str(path.resolve())}
        src = Source(files={(): path})
        kind: str | None = "tyre"
    else:
        data, src = load_data(path)
        kind = detect_kind(data)
    if kind is None:
        keys = ", ".join(str(k) for k in list(data)[:6]) or "none"
        raise ConfigError(
            f"{_display(path)}: cannot tell what kind of file this is from its top-level keys "
            f"({keys}); `check` takes a car, track, differential, tyre, manoeuvre, sweep or "
            "track source file"
        )
    if kind == "sweep":
        from lsd_ocp.sweeps.spec import load_sweep

        return kind, describe_model(load_sweep(path).spec)
    cfg = validate(data, _kind_schemas()[kind], src)
    rows = describe_model(cfg)
    if kind == "car":
        rows.extend(_car_derived(cfg))
    if kind in ("track", "track source"):  # the geometry, built exactly as `lap` builds it
        from lsd_ocp.config.track_file import build_lap_track, build_source_track

        track = (build_lap_track(path, cfg, src) if kind == "track"
                 else build_source_track(path, cfg, path.stem, prefix=(), src=src))
        rows.append(("derived.track_length", _fmt(float(track.length)), "m"))
        if kind == "track" and cfg.method == "transient":  # lap's check of its mesh step
            from lsd_ocp.api.lap import check_mesh_step

            check_mesh_step(path, track, cfg.transient)
    if kind == "manoeuvre":  # what `sim` refuses before its run: run length, path geometry
        from lsd_ocp.api.sim import check_manoeuvre

        track = check_manoeuvre(path, cfg)
        rows.append(("derived.path_length", _fmt(float(track.length)), "m"))
    return kind, rows


def _car_derived(car: Any) -> list[Row]:
    """A few derived quantities a race engineer checks first."""
    g = 9.81
    v = car.vehicle
    static_front = v.mass * g * v.b / v.l
    return [
        ("derived.wheelbase", _fmt(v.l), "m"),
        ("derived.roll_axis_height_at_cg", _fmt(v.h_rc), "m"),
        ("derived.static_load_front_axle", _fmt(static_front), "N"),
        ("derived.static_load_rear_axle", _fmt(v.mass * g - static_front), "N"),
        ("derived.weight_distribution_front", _fmt(v.b / v.l), "1"),
        ("derived.rev_limit", _fmt(car.drivetrain.engine.max_speed), "rad/s"),
    ]
