"""Shared job steps: loading cars with their resolved YAML text, building models."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lsd_ocp.config.loader import dump_resolved, load_data, validate


@dataclass(frozen=True)
class LoadedCar:
    """A validated car config, the file it came from and its resolved YAML text."""

    car: Any
    path: Path
    yaml_text: str


def load_car(path: str | Path, diff: str | Path | None = None) -> LoadedCar:
    """Load a car config; ``diff`` (a differential file) replaces its differential."""
    from lsd_ocp.config.car import CarConfig

    path = Path(path)
    data, src = load_data(path)
    if diff is not None:
        ddata, _ = load_data(diff)
        if isinstance(data, dict):
            data = {**data, "differential": ddata}
            src.files[("differential",)] = Path(diff).resolve()
    car = validate(data, CarConfig, src)
    return LoadedCar(car=car, path=path, yaml_text=dump_resolved(data))


def build_models(car: Any, *, dynamic_diff: bool = False):
    """(vehicle model, tyre Function) for ``car``; a locked diff gets the exact constraint."""
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.tyre import build_tyre_function
    from lsd_ocp.models.vehicle import build_vehicle

    tyre = build_tyre_function(car.tyre)
    diff = build_differential(car.differential, dynamic=dynamic_diff)
    bias = "input" if diff.is_locked else "model"
    return build_vehicle(car, tyre, diff, bias=bias), tyre
