"""Config validation: shipped files load; bad input gives one clear line per problem.

The foundation issue lists the cases: unknown key, wrong type, out-of-range value, missing
referenced file -- each a one-line error naming the file, the key path and what was
expected, exit code 2, no traceback.  Hypothesis fuzzes mutations of the shipped car.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS, ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsd_ocp.cli import main
from lsd_ocp.config import load_car, load_diff
from lsd_ocp.config.loader import load_data
from lsd_ocp.errors import ConfigError

CAR_FILES = sorted(CONFIGS.glob("*.yaml"))
DIFF_FILES = sorted((CONFIGS / "diffs").glob("*.yaml"))
LINE = re.compile(r"^error: (?P<file>[^:]+\.ya?ml)(:(?P<line>\d+))?: (?P<key>[^:]+): (?P<msg>.+)$")


@pytest.mark.parametrize("path", CAR_FILES, ids=lambda p: p.name)
def test_shipped_car_configs_load(path):
    car = load_car(path)
    assert car.vehicle.mass > 0 and car.vehicle.l == pytest.approx(car.vehicle.a + car.vehicle.b)


@pytest.mark.parametrize("path", DIFF_FILES, ids=lambda p: p.name)
def test_shipped_diff_configs_load(path):
    diff = load_diff(path)
    assert diff.type == path.stem.split("_")[0].replace("vc", "viscous") or diff.type in (
        "vcp",
        "viscous",
        "plate",
    )


def test_tables_d1_d2_values_and_radius_typo():
    rwd, fwd = (
        load_car(CONFIGS / "rwd_touring_car.yaml"),
        load_car(CONFIGS / "fwd_touring_car.yaml"),
    )
    # Table D.2 / D.1 values (a, b, tracks, Cd) and the 0.6 m "diameter" read as a 0.3 m radius.
    assert (rwd.vehicle.a, rwd.vehicle.b, rwd.vehicle.track_front) == (1.35, 1.40, 1.65)
    assert (fwd.vehicle.a, fwd.vehicle.b, fwd.vehicle.track_rear) == (1.022, 1.620, 1.50)
    assert rwd.aero.drag_coefficient == 0.36 and fwd.aero.drag_coefficient == 0.35
    assert rwd.vehicle.rolling_radius_rear == pytest.approx(0.3)
    assert fwd.drivetrain.layout == "fwd" and rwd.drivetrain.layout == "rwd"


def _check(path: Path):
    result = CliRunner().invoke(main, ["check", str(path)])
    return result, [ln for ln in result.output.splitlines() if ln.startswith("error:")]


def _write_car(tmp_path: Path, edit) -> Path:
    data, _ = load_data(CONFIGS / "rwd_touring_car.yaml")
    edit(data)
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize(
    ("edit", "key", "expect"),
    [
        (lambda d: d["vehicle"].__setitem__("mas", 1200), "vehicle.mas", "unknown key"),
        (lambda d: d["vehicle"].__setitem__("mass", "heavy"), "vehicle.mass", "expected a number"),
        (lambda d: d["vehicle"].__setitem__("mass", 0.0), "vehicle.mass", "must be > 0"),
        (lambda d: d["vehicle"].__setitem__("mass", -5.0), "vehicle.mass", "must be > 0"),
        (
            lambda d: d["differential"].__setitem__("ramp_angle_drive_deg", 95.0),
            "differential.ramp_angle_drive_deg",
            "must be < 90",
        ),
        (
            lambda d: d["differential"].__setitem__("ramp_angle_coast_deg", 0.0),
            "differential.ramp_angle_coast_deg",
            "must be > 0",
        ),
        (
            lambda d: d["differential"].__setitem__("friction_faces", 7),
            "differential.friction_faces",
            "even",
        ),
        (
            lambda d: d["differential"].__setitem__("friction_faces", -2),
            "differential.friction_faces",
            "positive",
        ),
        (
            lambda d: d.__setitem__(
                "differential", {"type": "viscous", "base_viscosity_kSt": -1.0}
            ),
            "differential.base_viscosity_kSt",
            "must be > 0",
        ),
        (
            lambda d: d.__setitem__("differential", {"type": "warp"}),
            "differential",
            "expected one of",
        ),
    ],
)
def test_each_bad_value_is_one_line_naming_file_and_key(tmp_path, edit, key, expect):
    result, errors = _check(_write_car(tmp_path, edit))
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert len(errors) == 1, errors
    m = LINE.match(errors[0])
    assert m, errors[0]
    assert m["file"].endswith("car.yaml") and m["line"] is not None
    assert m["key"] == key and expect in m["msg"], errors[0]


def test_missing_referenced_file(tmp_path):
    path = tmp_path / "car.yaml"
    text = (CONFIGS / "rwd_touring_car.yaml").read_text()
    path.write_text(
        text.replace("tyre: tyres/racing_slick.yaml", "tyre: tyres/nowhere.tir").replace(
            "differential: diffs/plate.yaml", "differential: diffs/plate.yaml"
        )
    )
    result, errors = _check(path)
    assert result.exit_code == 2
    assert any(
        "tyre: file not found: tyres/nowhere.tir" in e and "car.yaml:" in e for e in errors
    ), errors


def test_errors_inside_a_referenced_file_name_that_file(tmp_path):
    (tmp_path / "diffs").mkdir()
    (tmp_path / "diffs" / "bad.yaml").write_text(
        "type: plate\nramp_angle_drive_deg: 30\nramp_angle_coast_deg: 45\nfriction_faces: 5\n"
    )
    (tmp_path / "tyres").mkdir()
    (tmp_path / "tyres" / "t.yaml").write_text(
        (CONFIGS / "tyres" / "racing_slick.yaml").read_text()
    )
    path = tmp_path / "car.yaml"
    path.write_text("name: x\ntyre: tyres/t.yaml\ndifferential: diffs/bad.yaml\n")
    result, errors = _check(path)
    assert result.exit_code == 2 and len(errors) == 1
    m = LINE.match(errors[0])
    assert m and m["file"].endswith("bad.yaml") and m["line"] == "4"
    assert m["key"] == "differential.friction_faces"


def test_all_problems_reported_at_once(tmp_path):
    def edit(d):
        d["vehicle"]["mass"] = -1
        d["brakes"]["front_bias"] = 1.5
        d["aero"]["colour"] = "red"

    _result, errors = _check(_write_car(tmp_path, edit))
    keys = sorted(LINE.match(e)["key"] for e in errors)
    assert keys == ["aero.colour", "brakes.front_bias", "vehicle.mass"]


def test_invalid_yaml_and_non_mapping(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: {mass: 1200\n")
    result, errors = _check(bad)
    assert result.exit_code == 2 and "invalid YAML" in errors[0] and "bad.yaml:" in errors[0]
    bad.write_text("- 1\n- 2\n")
    result, errors = _check(bad)
    assert result.exit_code == 2 and "mapping" in errors[0]


def test_circular_reference(tmp_path):
    (tmp_path / "a.yaml").write_text("name: a\ntyre: b.yaml\n")
    (tmp_path / "b.yaml").write_text("model: a.yaml\n")
    with pytest.raises(ConfigError, match="circular reference"):
        load_car(tmp_path / "a.yaml")


# --- fuzzing -----------------------------------------------------------------------------------
BASE, _ = load_data(CONFIGS / "rwd_touring_car.yaml")


def _leaves(data, prefix=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, (*prefix, i))
    else:
        yield prefix


LEAVES = list(_leaves(BASE))
BAD_VALUES = st.one_of(
    st.text(max_size=8),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.none(),
    st.booleans(),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _set(data, path, value):
    import copy

    out = copy.deepcopy(data)
    cur = out
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    return out


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(st.tuples(st.sampled_from(LEAVES), BAD_VALUES), min_size=1, max_size=3), st.booleans()
)
def test_fuzzed_configs_never_traceback_and_every_error_names_its_key(tmp_path, edits, extra):
    data = BASE
    for path, value in edits:
        try:
            data = _set(data, path, value)
        except (TypeError, KeyError, IndexError):
            continue
    if extra:
        data = _set(data, ("vehicle", "zz_unknown"), 1)
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code in (0, 2), result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    if result.exit_code == 2:
        errors = [ln for ln in result.output.splitlines() if ln.startswith("error:")]
        assert errors
        for e in errors:
            m = LINE.match(e)
            assert m and m["key"] != "(top level)", e
            head = m["key"].split(".")[0].split("[")[0]
            assert head in data, e  # every error names a key that is in the file
    if extra:
        assert result.exit_code == 2 and "vehicle.zz_unknown: unknown key" in result.output


def test_check_prints_resolved_si_values():
    result = CliRunner().invoke(main, ["check", str(ROOT / "configs" / "diffs" / "plate.yaml")])
    assert result.exit_code == 0, result.output
    assert "valid differential config" in result.output
    assert re.search(r"ramp_angle_drive\s+0\.5235\d*\s+rad", result.output)
