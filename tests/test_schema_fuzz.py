"""Every number of every config schema is finite, strictly typed and in a plausible range.

The schemas are walked (``model_fields`` recursively, from the top-level kinds of
``lsd_ocp.config.loader._kind_schemas``), not listed by hand.  For every numeric field and every
numeric list element / mapping value, a temporary YAML file -- a shipped section, as resolved,
with that one value replaced -- is checked by ``lsd_ocp.jobs.check.check_config`` (what
``lsd-ocp check`` runs) with NaN, +inf, -inf, 1e30, 0 and -1.  A value outside the field's range
must give a ConfigError of one line naming the file and the full key path; a value inside it is
a documented acceptance, listed in :data:`ACCEPTED` (checked against the schema's ranges) and
allowed to load or to fail on a cross-field rule with one line naming a key.

Each case file holds one shipped section with the other required sections referenced by path,
so that a case parses in milliseconds (the loader's YAML parse dominates).
"""

from __future__ import annotations

import copy
import json
import math
import re
import types
import typing
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import yaml
from click.testing import CliRunner
from pydantic import BaseModel

from lsd_ocp.cli import main
from lsd_ocp.config._base import Bounds, bounds_of
from lsd_ocp.config.loader import _kind_schemas, detect_kind, load, load_data, validate
from lsd_ocp.errors import ConfigError
from lsd_ocp.jobs.check import check_config

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
TRACKS = ROOT / "tracks"
DOC = ROOT / "docs" / "parameters.md"

#: The values tried in every numeric slot.
FUZZ = (math.nan, math.inf, -math.inf, 1e30, 0, -1)

Target = tuple[str, str]  # (model class name, field name)


# --------------------------------------------------------------------------------------------
# Walking the schema
# --------------------------------------------------------------------------------------------
def _strip(tp: Any) -> tuple[Any, list[Any]]:
    """``tp`` without ``Annotated`` layers, and the metadata they carried."""
    meta: list[Any] = []
    while typing.get_origin(tp) is typing.Annotated:
        args = typing.get_args(tp)
        tp, meta = args[0], [*meta, *args[1:]]
    return tp, meta


def _union_args(tp: Any) -> list[Any]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [a for a in typing.get_args(tp) if a is not type(None)]
    return [tp]


def _numeric_slots(annotation: Any, metadata: list[Any]) -> list[tuple[str, Bounds | None, type]]:
    """The numeric slots of a field: ("scalar" | "list" | "dict", bounds, int or float)."""
    out = []
    tp, meta = _strip(annotation)
    meta = [*metadata, *meta]
    for arg in _union_args(tp):
        arg, m = _strip(arg)
        origin = typing.get_origin(arg)
        if arg in (int, float):
            out.append(("scalar", bounds_of([*meta, *m]), arg))
        elif origin in (list, dict):
            inner, im = _strip(typing.get_args(arg)[-1])
            if inner in (int, float):
                out.append(("list" if origin is list else "dict", bounds_of(im), inner))
    return out


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    tp, _ = _strip(annotation)
    found = []
    for arg in _union_args(tp):
        arg, _ = _strip(arg)
        if typing.get_origin(arg) in (list, dict):
            arg, _ = _strip(typing.get_args(arg)[-1])
        for a in _union_args(arg):
            a, _ = _strip(a)
            if isinstance(a, type) and issubclass(a, BaseModel):
                found.append(a)
    return found


@cache
def schema_targets() -> dict[Target, tuple[str, Bounds | None, type]]:
    """Every numeric field of every model reachable from the top-level kinds."""
    out: dict[Target, tuple[str, Bounds | None, type]] = {}
    seen: set[type] = set()
    todo = [m for s in _kind_schemas().values() for m in _models_in(s)]
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, f in model.model_fields.items():
            for slot in _numeric_slots(f.annotation, list(f.metadata)):
                out[(model.__name__, name)] = slot
            todo.extend(_models_in(f.annotation))
    return out


def _member(annotation: Any, data: Any) -> type[BaseModel] | None:
    """The model of a (discriminated-union) field that ``data`` selects."""
    models = _models_in(annotation)
    if len(models) == 1 or not isinstance(data, dict):
        return models[0] if models else None
    for m in models:
        for fname, f in m.model_fields.items():
            if typing.get_origin(f.annotation) is typing.Literal and data.get(
                fname
            ) in typing.get_args(f.annotation):
                return m
    return None


def data_targets(model: type[BaseModel], data: Any, path: tuple = ()):
    """(target, key path, slot) of every numeric slot present in ``data`` (first list element,
    first mapping value), walking ``data`` with ``model``; referenced files are skipped."""
    if not isinstance(data, dict):
        return
    for name, f in model.model_fields.items():
        value = data.get(name)
        for kind, bounds, typ in _numeric_slots(f.annotation, list(f.metadata)):
            if kind == "scalar" and name in data:
                yield (model.__name__, name), (*path, name), (kind, bounds, typ)
            elif kind == "list" and isinstance(value, list) and value:
                yield (model.__name__, name), (*path, name, 0), (kind, bounds, typ)
            elif kind == "dict" and isinstance(value, dict) and value:
                yield (model.__name__, name), (*path, name, next(iter(value))), (kind, bounds, typ)
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            sub = _member(f.annotation, item)
            if sub is not None and isinstance(item, dict):
                sub_path = (*path, name, i) if isinstance(value, list) else (*path, name)
                yield from data_targets(sub, item, sub_path)


# --------------------------------------------------------------------------------------------
# The case files: shipped sections, resolved
# --------------------------------------------------------------------------------------------
def _dump(path: Path, schema: Any) -> dict[str, Any]:
    from pydantic import TypeAdapter

    return TypeAdapter(schema).dump_python(load(path, schema), mode="json")


@cache
def roots(tmp: Path) -> dict[str, dict[str, Any]]:
    """Base data of each case family (valid), keyed by a label."""
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.differential import DiffConfig
    from lsd_ocp.config.lap import LapConfig
    from lsd_ocp.config.manoeuvre import Manoeuvre
    from lsd_ocp.config.track import TrackSource
    from lsd_ocp.config.tyre import TyreConfig

    # the shipped slick and open differential, inline: a case file references no other file
    slick = _dump(CONFIGS / "tyres" / "racing_slick.yaml", TyreConfig)
    open_diff = _dump(CONFIGS / "diffs" / "open.yaml", DiffConfig)
    small_car = tmp / "small_car.yaml"
    small_car.write_text(yaml.safe_dump({"tyre": slick, "differential": open_diff}))
    out: dict[str, dict[str, Any]] = {}
    car = _dump(CONFIGS / "rwd_touring_car.yaml", CarConfig)
    # seeds: list slots that are empty in the shipped car
    car["handling"]["bode_points"] = [{"speed": 20.0, "ax": 0.0, "ay": 5.0}]
    car["handling"]["speeds"] = [20.0, 40.0]
    for section in ("vehicle", "drivetrain", "brakes", "aero", "limits", "gg", "handling"):
        out[f"car.{section}"] = {section: car[section], "tyre": slick, "differential": open_diff}
    out["tyre.slick"] = slick
    out["tyre.mf"] = {
        "model": "mf",
        "tir": str(CONFIGS / "tyres" / "sample.tir"),
        "scaling": {"LMUX": 1.0},
    }
    for name in ("plate", "vc", "vcp", "active", "locked"):
        out[f"diff.{name}"] = _dump(CONFIGS / "diffs" / f"{name}.yaml", DiffConfig)
    pinion = dict(out["diff.plate"], preload_gradient=None, pinion_mate_geometry={})
    out["diff.plate_pinion"] = _dump_data(tmp, pinion, DiffConfig)
    clicks = dict(out["diff.plate"], positive_preload={"clicks": 4.0})
    clicks["negative_preload_drive"] = {"clicks": 1.0}
    out["diff.plate_clicks"] = _dump_data(tmp, clicks, DiffConfig)
    for name in ("bend_90", "brands_hatch", "logged_example"):
        out[f"source.{name}"] = _dump(TRACKS / "sources" / f"{name}.yaml", TrackSource)
    lap = _dump(TRACKS / "bend_90.yaml", LapConfig)
    lap["transient"].update(homotopy_eps_dw=[0.5], homotopy_friction=[1.0], mesh_sequence=[8.0])
    lap["qss"]["speeds"] = [10.0, 30.0]
    out["lap"] = {
        "vehicle": {"tyre": slick, "differential": open_diff},
        "source": str(TRACKS / "sources" / "bend_90.yaml"),
        **{k: lap[k] for k in ("method", "friction", "qss", "transient")},
        "sectors": [40.0, 80.0],  # seed: the shipped bend has none
    }
    # seed: road friction as a list of sectors, with the scale --friction sets on it
    out["lap.friction_sectors"] = {
        **{k: v for k, v in out["lap"].items() if k != "friction"},
        "friction": [{"from_m": 20.0, "to_m": 60.0, "scale": 0.8}],
        "friction_scale": 0.9,
    }
    for name in ("skid_pan", "qss_replay"):
        m = _dump(TRACKS / "manoeuvres" / f"{name}.yaml", Manoeuvre)
        m["vehicle"] = {"tyre": slick, "differential": open_diff}
        m["path"] = str(TRACKS / "sources" / "skid_pan.yaml")
        if m["speed"]["kind"] == "qss_lap":
            m["speed"]["map_speeds"] = [10.0, 30.0]
        out[f"manoeuvre.{name}"] = m
    small_lap = tmp / "small_lap.yaml"
    small_lap.write_text(
        yaml.safe_dump({"vehicle": str(small_car), "source": out["lap"]["source"]})
    )
    out["sweep.gg_area"] = {
        "base": str(small_car),
        "parameters": {"vehicle.mass": [1200]},
        "metric": {"type": "gg_area", "speeds": [20.0, 40.0], "points": 17, "friction": 1.0},
        "workers": 1,
        "batch_size": 1,
    }
    out["sweep.qss_lap"] = {
        "parameters": {"track.friction": [1.0]},
        "metric": {"type": "qss_lap", "track": str(small_lap), "points": 25, "speeds": [10, 30]},
    }
    return out


def _dump_data(tmp: Path, data: dict[str, Any], schema: Any) -> dict[str, Any]:
    path = tmp / "seed.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return _dump(path, schema)


def _set(data: Any, path: tuple, value: Any) -> Any:
    data = copy.deepcopy(data)
    cur = data
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    return data


def key_str(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


#: Fuzz values inside a field's range: (class, field) -> values.  Each is checked against the
#: schema's bounds (so the table cannot drift) and docs/parameters.md states the ranges.
ACCEPTED: dict[Target, tuple[float, ...]] = {
    ("Chassis", "roll_centre_height_front"): (0,),
    ("Chassis", "roll_centre_height_rear"): (0,),
    ("Chassis", "roll_centre_height_cg"): (0,),
    ("Chassis", "roll_distribution_front"): (0,),
    ("Chassis", "roll_distribution_rear"): (0,),
    ("TorqueCurve", "torque"): (0,),
    ("Brakes", "front_bias"): (0,),
    ("Aero", "drag_coefficient"): (0,),
    ("Aero", "downforce_coefficient"): (0,),
    ("Aero", "downforce_balance_front"): (0,),
    ("Limits", "drive_split_rear"): (0,),
    ("Limits", "brake_split_rear"): (0,),
    ("PhasePoint", "ax_fraction"): (0, -1),
    ("PhasePoint", "ax"): (0, -1),
    ("Weights", "ws_min"): (0,),
    ("Weights", "ws_max"): (0,),
    ("BodePoint", "ax"): (0, -1),
    ("BodePoint", "ay"): (0,),
    ("HandlingSettings", "edge_margin"): (0,),
    ("SimplifiedTyreConfig", "pKx3"): (0, -1),
    ("SimplifiedTyreConfig", "pDx2"): (0, -1),
    ("SimplifiedTyreConfig", "pDy2"): (0, -1),
    ("SimplifiedTyreConfig", "pEx1"): (0, -1),
    ("SimplifiedTyreConfig", "pEy1"): (0, -1),
    ("MFTyreConfig", "scaling"): (0,),
    ("ClutchFrictionConfig", "c1"): (0, -1),
    ("ClutchFrictionConfig", "c2"): (0, -1),
    ("ClutchFrictionConfig", "c3"): (0, -1),
    ("ClutchFrictionConfig", "c4"): (0, -1),
    ("ClutchFrictionConfig", "c5"): (0, -1),
    ("ClutchFrictionConfig", "c6"): (0, -1),
    ("ClutchFrictionConfig", "c7"): (0, -1),
    ("PositivePreload", "torque"): (0,),
    ("PositivePreload", "clicks"): (0,),
    ("PositivePreload", "clicks_offset"): (0,),
    ("NegativePreload", "torque"): (0, -1),
    ("NegativePreload", "clicks"): (0,),
    ("PlateConfig", "preload_gradient"): (0,),
    ("ViscousConfig", "reference_temperature_degC"): (0, -1),
    ("ViscousConfig", "temperature_viscosity_constant"): (0,),
    ("ViscousConfig", "critical_shear_temperature_low_degC"): (0, -1),
    ("ViscousConfig", "critical_shear_temperature_high_degC"): (0, -1),
    ("ViscousConfig", "shear_viscosity_slope"): (0,),
    ("ViscousConfig", "operating_temperature_degC"): (0, -1),
    ("ActiveConfig", "pressure_min_bar"): (0,),
    ("CsvSource", "smoothing"): (0,),
    ("SegmentsSource", "transition"): (0,),
    ("SpeedProfile", "time"): (0,),
    ("DriverSettings", "heading_gain"): (0,),
    ("DriverSettings", "speed_ki"): (0,),
    ("SimSettings", "check_times"): (0,),
    ("Manoeuvre", "clutch_pressure_bar"): (0,),
    ("IpoptSettings", "print_level"): (0,),
    ("TransientSettings", "initial_offset"): (0, -1),
    ("TransientSettings", "regularisation"): (0,),
    ("FrictionSector", "from_m"): (0,),  # a sector from the start line
}


@cache
def cases(tmp: Path) -> dict[Target, tuple[str, tuple, tuple]]:
    """One (root label, key path, slot) per numeric target (the first place it occurs)."""
    out: dict[Target, tuple[str, tuple, tuple]] = {}
    schemas = _kind_schemas()
    for label, data in roots(tmp).items():
        kind = {
            "car": "car",
            "tyre": "tyre",
            "diff": "differential",
            "source": "track source",
            "lap": "track",
            "manoeuvre": "manoeuvre",
            "sweep": "sweep",
        }[label.split(".")[0]]
        model = _member(schemas[kind], data)
        for target, path, slot in data_targets(model, data):
            out.setdefault(target, (label, path, slot))
    return out


@pytest.fixture(scope="module")
def tmp(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


# --------------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------------
def test_every_numeric_field_has_finite_bounds_and_a_case(tmp):
    targets = schema_targets()
    assert len(targets) > 150  # the walk reached the whole schema
    unbounded = sorted(t for t, (_, b, _) in targets.items() if b is None)
    assert not unbounded, f"numeric fields without a Bounded range: {unbounded}"
    for b in (s[1] for s in targets.values()):
        assert math.isfinite(b.lo) and math.isfinite(b.hi) and b.lo < b.hi
    missing = sorted(set(targets) - set(cases(tmp)))
    assert not missing, f"numeric fields no case file reaches (add a seed): {missing}"


def test_accepted_table_matches_the_schema():
    targets = schema_targets()
    for target, values in ACCEPTED.items():
        assert target in targets, target
        _, bounds, _ = targets[target]
        for v in values:
            assert bounds.contains(v), (target, v, bounds.text())
    # and every in-range fuzz value is listed
    for target, (_, bounds, _) in targets.items():
        inside = {v for v in FUZZ if bounds.contains(v)}
        assert inside <= set(ACCEPTED.get(target, ())), (target, inside)


def _case_ids() -> list[str]:
    return [f"{c}.{f}" for c, f in sorted(schema_targets())]


def yaml_text(v: Any, indent: int = 0) -> str:
    """``v`` as YAML in flow style, one key per line (JSON-like, so it is written fast; the
    loader's YAML parse is the cost of a case).  Floats are YAML floats: ``.nan``, ``.inf``,
    ``-.inf``, ``1e+30`` -> ``1.0e+30`` (PyYAML's YAML 1.1 needs the point)."""
    pad = " " * (indent + 1)
    if isinstance(v, dict):
        if not v:
            return "{}"
        items = [f"{pad}{json.dumps(str(k))}: {yaml_text(x, indent + 1)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(v, list):
        if not v:
            return "[]"
        return (
            "[\n"
            + ",\n".join(pad + yaml_text(x, indent + 1) for x in v)
            + "\n"
            + " " * indent
            + "]"
        )
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        r = repr(v)
        mant, _, exp = r.partition("e")
        return f"{mant}.0e{exp}" if exp and "." not in mant else r
    return json.dumps(str(v))


def _write(tmp: Path, label: str, data: dict[str, Any]) -> Path:
    path = tmp / f"{label.replace('.', '_')}.yaml"
    path.write_text(yaml_text(data) + "\n")
    return path


def check_file(path: Path) -> Any:
    """Validate ``path`` as ``lsd-ocp check`` does (:func:`check_config` without printing the
    resolved rows, whose tyre peak search costs a second per car)."""
    data, src = load_data(path)
    kind = detect_kind(data)
    if kind == "sweep":
        from lsd_ocp.sweeps.spec import load_sweep

        return load_sweep(path)
    return validate(data, _kind_schemas()[kind], src)


def test_root_files_are_valid(tmp):
    for label, data in roots(tmp).items():
        check_file(_write(tmp, label, data))
    check_config(_write(tmp, "root", roots(tmp)["car.vehicle"]))  # the real check, once


@pytest.mark.parametrize("target", _case_ids())
def test_bad_numbers_name_file_and_key(tmp, target):
    cls, field = target.split(".")
    label, path, (_kind, bounds, typ) = cases(tmp)[(cls, field)]
    base = roots(tmp)[label]
    key = key_str(path)
    problems = []
    values: tuple[float, ...] = FUZZ
    if bounds.contains(-1):  # also just below the lower limit, which -1 does not reach
        values += (bounds.lo if bounds.lo_open else bounds.lo - max(1.0, abs(bounds.lo)),)
    for v in values:
        value = int(v) if typ is int and float(v).is_integer() else float(v)
        file = _write(tmp, label, _set(base, path, value))
        try:
            check_file(file)
        except ConfigError as exc:
            lines = exc.messages
            ok_line = len(lines) == 1 and re.match(rf"^\S*{re.escape(file.name)}:\d+: \S", lines[0])
            if not ok_line:
                problems.append(f"{v!r}: not one located line: {lines}")
            elif bounds.contains(value):  # accepted by the range, refused by a cross-field rule
                continue
            elif f": {key}: " not in lines[0]:
                problems.append(f"{v!r}: key {key} not named: {lines[0]}")
            continue
        if not bounds.contains(value):
            problems.append(f"{v!r}: accepted (exit 0), outside {bounds.text()} {bounds.unit}")
        elif v not in ACCEPTED.get((cls, field), ()):
            problems.append(f"{v!r}: accepted but not listed in ACCEPTED")
    assert not problems, f"{target} at {label}:{key}: " + "; ".join(problems)


def test_strict_types(tmp):
    base = roots(tmp)["car.vehicle"]
    for bad, word in ((True, "expected a number"), ("1200", "expected a number")):
        file = _write(tmp, "strict", _set(base, ("vehicle", "mass"), bad))
        with pytest.raises(ConfigError) as exc:
            check_config(file)
        assert len(exc.value.messages) == 1 and ": vehicle.mass: " in exc.value.messages[0]
        assert word in exc.value.messages[0]
    # an int for a float field is fine, and keeps its value
    file = _write(tmp, "strict", _set(base, ("vehicle", "mass"), 1300))
    from lsd_ocp.config.car import CarConfig

    assert load(file, CarConfig).vehicle.mass == 1300.0
    # a bool field takes only true/false
    lap = roots(tmp)["source.brands_hatch"]
    file = _write(tmp, "strict_bool", _set(lap, ("reverse",), 1))
    with pytest.raises(ConfigError, match=r": reverse: expected true or false"):
        check_config(file)


# --------------------------------------------------------------------------------------------
# Cross-field messages name the key that is wrong (issue 15 item 9)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("label", "path", "value", "key"),
    [
        (
            "car.vehicle",
            ("vehicle", "roll_centre_height_rear"),
            math.inf,
            "vehicle.roll_centre_height_rear",
        ),
        (
            "car.vehicle",
            ("vehicle", "roll_centre_height_rear"),
            0.6,
            "vehicle.roll_centre_height_rear",
        ),
        ("car.vehicle", ("vehicle", "wheelbase"), 3.5, "vehicle.wheelbase"),
        ("diff.plate", ("ramp_contact_radius_mm",), math.inf, "ramp_contact_radius_mm"),
        (
            "diff.plate",
            ("clutch_friction", "reference_slip_speed_rpm"),
            math.inf,
            "clutch_friction.reference_slip_speed_rpm",
        ),
        ("diff.plate", ("clutch_friction", "c1"), math.nan, "clutch_friction.c1"),
        ("diff.plate", ("clutch_friction", "c1"), -0.5, "clutch_friction.c1"),
        ("diff.plate", ("clutch_inner_radius_mm",), 95.0, "clutch_inner_radius_mm"),
        ("diff.active", ("pressure_min_bar",), 250.0, "pressure_min_bar"),
        ("tyre.slick", ("pDx2",), -0.9, "pDx2"),
        ("tyre.mf", ("scaling", "LMUX"), 0.0, "scaling.LMUX"),
        (
            "car.drivetrain",
            ("drivetrain", "engine", "idle_speed_rpm"),
            8000.0,
            "drivetrain.engine.idle_speed_rpm",
        ),
    ],
)
def test_cross_field_errors_name_the_key(tmp, label, path, value, key):
    file = _write(tmp, "cross", _set(roots(tmp)[label], path, value))
    with pytest.raises(ConfigError) as exc:
        check_config(file)
    assert len(exc.value.messages) == 1, exc.value.messages
    assert f": {key}: " in exc.value.messages[0], exc.value.messages[0]


# --------------------------------------------------------------------------------------------
# Shipped configs: unchanged values, and the docs table
# --------------------------------------------------------------------------------------------
def _shipped() -> list[Path]:
    files = [*CONFIGS.glob("*.yaml"), *CONFIGS.glob("diffs/*.yaml"), *CONFIGS.glob("tyres/*.yaml")]
    files += [
        *TRACKS.glob("*.yaml"),
        *TRACKS.glob("sources/*.yaml"),
        *TRACKS.glob("manoeuvres/*.yaml"),
    ]
    return sorted(files)


def _leaves(data: Any, path: tuple = ()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, (*path, i))
    else:
        yield path, data


@pytest.mark.parametrize("path", _shipped(), ids=lambda p: str(p.relative_to(ROOT)))
def test_shipped_configs_round_trip_unchanged(tmp, path):
    """A shipped file validates; every number it states is the validated value (nothing was
    coerced or clipped); the resolved dump written back validates to the same dump."""
    from pydantic import TypeAdapter

    data, src = load_data(path)
    schema = _kind_schemas()[detect_kind(data)]
    cfg = validate(data, schema, src)
    dumped = TypeAdapter(schema).dump_python(cfg, mode="json")
    for key, raw in _leaves(data):
        if isinstance(raw, int | float) and not isinstance(raw, bool):
            cur: Any = dumped
            try:
                for k in key:
                    cur = cur[k]
            except (KeyError, IndexError, TypeError):
                continue  # a shorthand (a tyre given as a path, ...)
            if isinstance(cur, dict):
                continue  # a shorthand (a preload given as a number of Nm)
            assert cur == raw, (key, raw, cur)
    again = tmp / "round_trip.yaml"
    again.write_text(yaml.safe_dump(dumped, sort_keys=False))
    assert TypeAdapter(schema).dump_python(load(again, schema), mode="json") == dumped


def test_sweep_files_still_load():
    from lsd_ocp.sweeps.spec import load_sweep

    for path in sorted(CONFIGS.glob("sweeps/*.yaml")):
        sweep = load_sweep(path)
        assert sweep.points


_DOC_ROW = re.compile(r"^\| `(\w+)\.(\w+)` \| ([\[(][^|]*[\])]) \| ([^|]*) \|")


def test_docs_table_agrees_with_the_schema():
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = _DOC_ROW.match(line)
        if m:
            rows[(m[1], m[2])] = (m[3].strip(), m[4].strip())
    for target, (_, bounds, _) in schema_targets().items():
        assert target in rows, f"docs/parameters.md lacks the range of {target}"
        assert rows[target] == (bounds.text(), bounds.unit), (target, rows[target])
    assert set(rows) <= set(schema_targets()), set(rows) - set(schema_targets())


# --------------------------------------------------------------------------------------------
# Sweep grids and the command line
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("slot", ["start", "stop", "step"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e30])
def test_sweep_grid_numbers(tmp, slot, value):
    from lsd_ocp.sweeps.spec import load_sweep

    data = dict(roots(tmp)["sweep.gg_area"])
    grid = {"start": 1100.0, "stop": 1300.0, "step": 100.0, slot: value}
    data["parameters"] = {"vehicle.mass": grid}
    file = _write(tmp, "sweep", data)
    with pytest.raises(ConfigError) as exc:
        load_sweep(file)
    assert len(exc.value.messages) == 1, exc.value.messages
    assert re.match(r"^\S*sweep\.yaml:\d+: parameters\.vehicle\.mass: ", exc.value.messages[0])


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e30])
def test_sweep_value_lists(tmp, value):
    from lsd_ocp.sweeps.spec import load_sweep

    data = dict(roots(tmp)["sweep.gg_area"], parameters={"vehicle.mass": [1200.0, value]})
    file = _write(tmp, "sweep", data)
    with pytest.raises(ConfigError) as exc:
        load_sweep(file)
    assert len(exc.value.messages) == 1, exc.value.messages
    assert ": parameters.vehicle.mass: " in exc.value.messages[0]


@pytest.mark.parametrize(
    ("label", "path", "value", "key"),
    [
        ("car.vehicle", ("vehicle", "mass"), True, "vehicle.mass"),
        (
            "car.drivetrain",
            ("drivetrain", "engine", "inertia"),
            math.inf,
            "drivetrain.engine.inertia",
        ),
        ("tyre.mf", ("scaling", "LMUX"), 1e30, "scaling.LMUX"),
        ("diff.locked", ("capacity",), math.inf, "capacity"),
        ("car.gg", ("gg", "solver", "tol"), math.nan, "gg.solver.tol"),
    ],
)
def test_cli_check_bad_file(tmp, label, path, value, key):
    file = _write(tmp, "cli", _set(roots(tmp)[label], path, value))
    result = CliRunner().invoke(main, ["check", str(file)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert "cli.yaml:" in lines[0] and f": {key}: " in lines[0], lines[0]
    assert "Traceback" not in result.output
