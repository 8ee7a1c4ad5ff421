"""``lsd-ocp check``: validate a config file and list its resolved parameters with units."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from lsd_ocp.config.loader import load_data, validate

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
    its own rows instead, which include derived SI quantities.
    """
    if hasattr(model, "describe") and callable(model.describe):
        last = prefix.rstrip(".").rsplit(".", 1)[-1] + "." if prefix else ""
        return [
            (f"{prefix}{n[len(last) :] if last and n.startswith(last) else n}", _fmt(v), u)
            for n, v, u in model.describe()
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


def _kind_of(path: Path, data: Any) -> str:
    if path.suffix.lower() == ".tir":
        return "tyre"
    if isinstance(data, dict):
        if "source" in data and "vehicle" in data:
            return "track"
        if "type" in data and "vehicle" not in data:
            return "differential"
        if "model" in data and "vehicle" not in data:
            return "tyre"
    return "car"


def check_config(path: str | Path) -> tuple[str, list[Row]]:
    """Validate ``path`` as whatever config it is; returns its kind and resolved rows."""
    path = Path(path)
    if path.suffix.lower() == ".tir":
        data: Any = {"model": "mf", "tir": str(path.resolve())}
        from lsd_ocp.config.loader import Source

        src = Source(files={(): path})
        if not path.is_file():
            from lsd_ocp.errors import ConfigError

            raise ConfigError(f"{path}: file not found")
    else:
        data, src = load_data(path)
    kind = _kind_of(path, data)
    schema = _schema(kind)
    cfg = validate(data, schema, src)
    rows = describe_model(cfg)
    if kind == "car":
        rows.extend(_car_derived(cfg))
    return kind, rows


def _schema(kind: str) -> Any:
    if kind == "differential":
        from lsd_ocp.config.differential import DiffConfig

        return DiffConfig
    if kind == "tyre":
        from lsd_ocp.config.tyre import TyreConfig

        return TyreConfig
    if kind == "track":
        from lsd_ocp.config.lap import LapConfig

        return LapConfig
    from lsd_ocp.config.car import CarConfig

    return CarConfig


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
