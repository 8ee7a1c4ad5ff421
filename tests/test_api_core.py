"""The study API's cars and tracks (issue 16): loading, overrides with the sweep files' key
paths and errors, swapping the differential, and the package's lazy exports and cache."""

from __future__ import annotations

import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error

import lsd_ocp
from lsd_ocp import Car, ConfigError, InputError, Track
from lsd_ocp.cache import CACHE, Cache
from lsd_ocp.cli import main

CAR = CONFIGS / "rwd_touring_car.yaml"


def test_with_values_sets_the_sweep_key_paths():
    car = Car.load(CAR)
    first = car.config.drivetrain.gearbox.ratios[0] + 0.25
    c2 = car.with_values({"vehicle.mass": 1234, "differential.ramp_angle_drive_deg": 45,
                          "drivetrain.gearbox.ratios.0": first})
    assert c2.config.vehicle.mass == 1234.0
    assert c2.config.differential.ramp_angle_drive_deg == 45.0
    assert c2.config.drivetrain.gearbox.ratios[0] == first
    # the original is unchanged (cars are immutable) and the rest of the car is kept
    assert car.config.vehicle.mass != 1234.0
    assert c2.config.tyre == car.config.tyre
    assert c2.config.vehicle.yaw_inertia == car.config.vehicle.yaw_inertia


def _sweep_error(tmp_path, key: str, value) -> str:
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"name: s\nbase: {CAR}\nparameters:\n  {key}: [{value}]\n"
                     "metric: {type: gg_area, speeds: [20.0], points: 17}\n")
    res = CliRunner().invoke(main, ["sweep", str(sweep), "-o", str(tmp_path / "o.h5")])
    return one_error(res, key)


@pytest.mark.parametrize("key, value", [("vehicle.mass", "1.0e30"),
                                        ("differential.ramp_angle_drive_deg", "95"),
                                        ("vehicle.cg_height", "-1")])
def test_with_values_errors_read_as_the_sweep_files(tmp_path, key, value):
    """The same key path and the same 'what was expected' text as a sweep file's error."""
    with pytest.raises(ConfigError) as exc:
        Car.load(CAR).with_values({key: float(value)})
    (line,) = exc.value.messages
    assert f": {key}: " in line and line.endswith("(set by with_values)")
    what = line.split(f"{key}: ", 1)[1].removesuffix(" (set by with_values)")
    assert what in _sweep_error(tmp_path, key, value)


def test_with_values_unknown_key_and_value_path():
    car = Car.load(CAR)
    with pytest.raises(ConfigError, match=r"vehicle\.masss: unknown key; valid keys here: .*mass"):
        car.with_values({"vehicle.masss": 1200})
    with pytest.raises(ConfigError, match=r"vehicle\.mass\.x: vehicle\.mass is a value"):
        car.with_values({"vehicle.mass.x": 1})


def test_with_diff_words_files_and_configs():
    car = Car.load(CAR)
    assert car.with_diff("open").config.differential.type == "open"
    assert car.with_diff("locked").config.differential.type == "locked"
    vcp = car.with_diff(CONFIGS / "diffs" / "vcp.yaml")
    assert vcp.config.differential.type == "vcp"
    # a DiffConfig round-trips through the car's validation unchanged
    again = car.with_diff(vcp.config.differential)
    assert again.config.differential == vcp.config.differential
    assert again.config.vehicle == car.config.vehicle


def test_with_diff_of_a_car_file_is_the_clis_error(tmp_path):
    with pytest.raises(ConfigError) as exc:
        Car.load(CAR).with_diff(CAR)
    res = CliRunner().invoke(main, ["gg", str(CAR), "--diff", str(CAR), "-o",
                                    str(tmp_path / "g.h5")])
    assert one_error(res) == f"error: {exc.value}"


def test_bad_car_file_raises_the_clis_line(tmp_path):
    bad = tmp_path / "car.yaml"
    text = CAR.read_text().replace("mass: ", "mass: -", 1)
    bad.write_text(text.replace(": tyres/", f": {CONFIGS}/tyres/").replace(": diffs/",
                                                                         f": {CONFIGS}/diffs/"))
    with pytest.raises(ConfigError) as exc:
        Car.load(bad)
    res = CliRunner().invoke(main, ["check", str(bad)])
    assert one_error(res, "mass") == f"error: {exc.value}"


def test_track_load_names_its_car_and_settings():
    tr = Track.load(ROOT / "tracks" / "bend_90.yaml")
    assert tr.name == "bend_90" and not tr.closed
    assert tr.length == pytest.approx(float(tr.geometry.s[-1]))
    assert tr.car.config == tr.config.vehicle
    assert Track.load(ROOT / "tracks" / "bend_90.yaml", friction=0.8).friction == 0.8
    bh = Track.load(ROOT / "tracks" / "brands_hatch.yaml")
    assert bh.closed and bh.length > 3000.0


def test_track_load_of_a_missing_source_is_one_line(tmp_path):
    t = tmp_path / "t.yaml"
    t.write_text(f"name: t\nvehicle: {CAR}\nsource: {{type: csv, file: nope.csv}}\n")
    with pytest.raises((ConfigError, InputError), match=r"nope\.csv"):
        Track.load(t)


def test_lazy_exports_and_clear_cache():
    assert set(lsd_ocp.__all__) <= set(dir(lsd_ocp))
    assert lsd_ocp.Car is Car and lsd_ocp.load is lsd_ocp.api.load
    with pytest.raises(AttributeError):
        _ = lsd_ocp.no_such_name
    CACHE.put("sweep", ("test", 1), object())
    assert CACHE.stats()["sweep"].entries >= 1
    lsd_ocp.clear_cache("sweep")
    assert CACHE.stats()["sweep"].entries == 0


def test_cache_is_bounded_by_group_size_and_lru():
    c = Cache({"a": 10})
    c.put("a", "x", 1, size=4)
    c.put("a", "y", 2, size=4)
    assert c.get("a", "x") == 1          # x is now the most recently used
    c.put("a", "z", 3, size=4)           # 12 > 10: the least recently used (y) goes
    assert c.get("a", "y") is None and c.get("a", "x") == 1 and c.get("a", "z") == 3
    c.put("a", ("s", "cold"), "c", group="s", size=9)
    c.put("a", ("s", "warm"), "w", group="s", size=9)  # one group: both entries kept
    assert c.groups("a") == ["s"]        # x and z dropped to fit the 9-variable structure
    assert c.get("a", ("s", "cold"), group="s") == "c"
    st = c.stats()["a"]
    assert (st.entries, st.groups, st.size, st.budget) == (2, 1, 9, 10)
    assert st.hits == 4 and st.misses == 1
    c.clear()
    assert c.stats()["a"].entries == 0
    with pytest.raises(KeyError, match="unknown cache namespace"):
        c.get("nope", 1)
    with pytest.raises(ValueError):
        c.put("a", "n", None)
