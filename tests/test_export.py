"""Laps out to other tools (issue 19 item 3): :func:`lsd_ocp.export_csv`,
:func:`lsd_ocp.export_raceline` and ``lsd-ocp export``.

Real laps, each solved once for the module: the QSS laps of the 90-degree bend (thesis Sec
7.2.1: 100 m straight, 90-degree right-hand arc of 30 m radius, 100 m straight, 10 m wide) and
of Brands Hatch (closed), and the transient locked lap of the bend on a 3 m mesh.  What is
checked:

* the CSV reads back with pandas as (name, units) columns: the channels and units of the lap,
  time from 0 to the lap time, distance strictly increasing; ``step`` gives rows every step
  metres ending at the end of the lap;
* the raceline agrees with the track geometry: on the centreline (QSS) ``s, x, y`` are the
  track's, the heading is east on the first straight and south after the bend, the
  curvature is 0 on the straights and -1/30 1/m mid-arc (left-positive, TUMFTM), the heading
  is the direction of the line everywhere, the curvature integrates to the total turning
  (-pi/2 on the bend, -2 pi on clockwise Brands Hatch), ``ax`` matches the lap's own
  acceleration; a transient line stays inside the edges and turns by the bend's 90 degrees;
* bad input (missing file, GG-V map, diff map, unknown format, --step with raceline, a step
  longer than the lap, a wrong suffix) is one line, exit 2, nothing written.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error, tree_hashes

from lsd_ocp import export_csv, export_raceline, lap_channels, raceline
from lsd_ocp.api.car import Car
from lsd_ocp.api.diffmap import diff_map
from lsd_ocp.api.export import CSV_CHANNELS, RACELINE_COLUMNS
from lsd_ocp.api.gg import ggv
from lsd_ocp.api.lap import min_time_lap, qss_lap
from lsd_ocp.cli import main
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError

BEND = ROOT / "tracks" / "bend_90.yaml"
BRANDS = ROOT / "tracks" / "brands_hatch.yaml"
RADIUS = 30.0  # the bend's arc [m] (tracks/sources/bend_90.yaml)
QSS_COLUMNS = ["time", "distance", "x", "y", "speed", "a_x", "a_y"]


@pytest.fixture(scope="module")
def qss():
    return qss_lap(BEND)


@pytest.fixture(scope="module")
def locked():
    return min_time_lap(BEND, diff="locked", settings=TransientSettings(step=3.0))


@pytest.fixture(scope="module")
def brands():
    return qss_lap(BRANDS, line="centreline")


@pytest.fixture(scope="module")
def brands_line():
    return qss_lap(BRANDS)  # the default on a closed circuit: the minimum-curvature line


@pytest.fixture(scope="module")
def files(tmp_path_factory, qss, locked):
    d = tmp_path_factory.mktemp("runs")
    car = Car.load(CONFIGS / "rwd_touring_car.yaml").with_values({"gg.points": 13})
    return {"qss": qss.to_hdf5(d / "bend_qss.h5"), "locked": locked.to_hdf5(d / "bend_t.h5"),
            "gg": ggv(car, [20.0]).to_hdf5(d / "gg.h5"),
            "diff_map": diff_map(CONFIGS / "diffs" / "vcp.yaml").to_hdf5(d / "vcp_map.h5")}


def _read(text: str) -> pd.DataFrame:
    return pd.read_csv(io.StringIO(text), header=[0, 1])


def _cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------
def test_transient_csv_reads_into_pandas_with_its_units(locked):
    df = _read(export_csv(locked))
    names = [c[0] for c in df.columns]
    assert names == list(CSV_CHANNELS)  # every channel of the issue, in order
    units = dict(df.columns)
    arr = locked.arrays()
    for name, (key, _) in CSV_CHANNELS.items():
        assert units[name] == arr[key].units, name
    assert (units["time"], units["distance"], units["speed"], units["steer"]) == (
        "s", "m", "m/s", "rad")
    t = df["time"].iloc[:, 0].to_numpy()
    s = df["distance"].iloc[:, 0].to_numpy()
    assert t[0] == 0.0 and t[-1] == pytest.approx(locked.lap_time, rel=1e-9)
    assert np.all(np.diff(s) > 0) and np.all(np.diff(t) > 0)
    assert np.allclose(df["speed"].iloc[:, 0], locked["speed"], rtol=1e-9)
    assert np.allclose(df["T_wheel_RL"].iloc[:, 0], locked["T_wheel"][2], rtol=1e-9, atol=1e-6)
    assert set(np.unique(df["lock_state"].iloc[:, 0])) <= {0, 1}
    assert df["lock_state"].iloc[:, 0].dtype.kind == "i"


def test_qss_csv_has_the_qss_channels_on_the_centreline(qss):
    df = _read(export_csv(qss))
    assert [c[0] for c in df.columns] == QSS_COLUMNS
    x, y = qss.track.geometry.to_xy(qss.s)
    assert np.allclose(df["x"].iloc[:, 0], x, atol=1e-6)
    assert np.allclose(df["y"].iloc[:, 0], y, atol=1e-6)
    assert df["time"].iloc[-1, 0] == pytest.approx(qss.lap_time, rel=1e-9)


def test_closed_qss_csv_ends_at_the_lap_time(brands):
    df = _read(export_csv(brands))
    assert df["time"].iloc[-1, 0] == pytest.approx(brands.lap_time, rel=1e-9)  # 10 digits
    assert df["distance"].iloc[-1, 0] == pytest.approx(brands.track.length)
    assert df["speed"].iloc[-1, 0] == df["speed"].iloc[0, 0]  # the first point again


def test_csv_at_a_distance_step(locked, tmp_path):
    path = export_csv(locked, tmp_path / "lap.csv", step=5.0)
    assert path == tmp_path / "lap.csv"
    df = pd.read_csv(path, header=[0, 1])
    s = df["distance"].iloc[:, 0].to_numpy()
    assert np.allclose(np.diff(s)[:-1], 5.0) and 0 < s[-1] - s[-2] <= 5.0
    assert s[-1] == pytest.approx(locked["s"][-1])
    assert df["time"].iloc[-1, 0] == pytest.approx(locked.lap_time, rel=1e-9)
    assert set(np.unique(df["lock_state"].iloc[:, 0])) <= {0, 1}
    with pytest.raises(InputError, match="step"):
        export_csv(locked, step=1e4)  # longer than the lap
    with pytest.raises(InputError, match="step"):
        export_csv(locked, step=0.0)


def test_lap_channels_refuses_a_gg_map(files):
    with pytest.raises(InputError, match="kind 'gg'"):
        lap_channels(files["gg"])


# --------------------------------------------------------------------------------------------
# Raceline
# --------------------------------------------------------------------------------------------
def _direction_agrees(line: dict) -> float:
    """Largest angle [rad] between the heading psi (TUMFTM: 0 north, + anticlockwise, so the
    direction is (-sin psi, cos psi)) and the direction of the line by central differences."""
    x, y, psi = line["x_m"], line["y_m"], line["psi_rad"]
    dx, dy = np.gradient(x), np.gradient(y)
    cross = -np.sin(psi) * dy - np.cos(psi) * dx
    dot = -np.sin(psi) * dx + np.cos(psi) * dy
    return float(np.max(np.abs(np.arctan2(cross, dot))))


def test_qss_raceline_is_the_centreline_geometry(qss):
    line = raceline(qss)
    assert tuple(line) == RACELINE_COLUMNS
    geo = qss.track.geometry
    s = line["s_m"]
    assert np.allclose(s, qss.s - qss.s[0])
    x, y = geo.to_xy(qss.s)
    assert np.allclose(line["x_m"], x) and np.allclose(line["y_m"], y)
    straight = s < 95.0  # before the first 5 m easing
    assert np.allclose(line["psi_rad"][straight], -np.pi / 2, atol=1e-9)  # east
    assert np.allclose(line["kappa_radpm"][straight], 0.0, atol=1e-9)
    mid_arc = np.abs(s - (100.0 + 0.25 * np.pi * RADIUS)) < 5.0
    assert np.allclose(line["kappa_radpm"][mid_arc], -1.0 / RADIUS, rtol=0.02)  # right-hand
    assert np.cos(line["psi_rad"][-1]) == pytest.approx(-1.0, abs=1e-6)  # south at the end
    assert np.all((line["psi_rad"] >= -np.pi) & (line["psi_rad"] < np.pi))
    assert _direction_agrees(line) < 0.02
    turning = np.trapezoid(line["kappa_radpm"], s)
    assert turning == pytest.approx(-np.pi / 2, rel=0.01)
    assert np.array_equal(line["vx_mps"], qss.U)
    # ax from the speed profile, (v1^2 - v0^2) / (2 ds) per segment, is the QSS lap's own
    # constant tangential acceleration of that segment (Sec 5.3)
    assert np.allclose(line["ax_mps2"][:-1], qss.ax[:-1], rtol=1e-9, atol=1e-9)
    assert line["ax_mps2"][-1] == 0.0  # open track


def test_closed_raceline_repeats_its_first_point(brands):
    line = raceline(brands)
    geo = brands.track.geometry
    assert line["s_m"][-1] == pytest.approx(geo.length)
    assert line["x_m"][-1] == pytest.approx(line["x_m"][0], abs=1e-6)
    assert line["y_m"][-1] == pytest.approx(line["y_m"][0], abs=1e-6)
    assert line["ax_mps2"][-1] == line["ax_mps2"][0]
    turning = np.trapezoid(line["kappa_radpm"], line["s_m"])
    assert turning == pytest.approx(-geo.total_turning, rel=1e-3)
    assert abs(turning) == pytest.approx(2 * np.pi, rel=1e-3)
    assert np.allclose(line["kappa_radpm"], -geo.kappa_at(line["s_m"]))


def test_raceline_of_a_qss_lap_on_its_line_is_that_line(brands_line):
    assert brands_line.line == "min_curvature"
    line = raceline(brands_line)
    assert np.allclose(line["x_m"][:-1], brands_line.x) and np.allclose(line["y_m"][:-1],
                                                                        brands_line.y)
    # its own arc length (chords of the 1 m samples: within 1e-4 of the exact s_line)
    assert line["s_m"][-1] == pytest.approx(brands_line.s_line[-1]
                                            + np.hypot(brands_line.x[0] - brands_line.x[-1],
                                                       brands_line.y[0] - brands_line.y[-1]),
                                            rel=1e-4)
    assert line["s_m"][-1] != pytest.approx(brands_line.track.geometry.length, rel=1e-3)
    turning = np.trapezoid(line["kappa_radpm"], line["s_m"])
    assert abs(turning) == pytest.approx(2 * np.pi, rel=1e-3)
    assert _direction_agrees(line) < 0.02


def test_transient_raceline_stays_on_the_track_and_turns_90_degrees(locked):
    line = raceline(locked)
    geo = locked.track.geometry
    sc = np.linspace(0.0, geo.length, 20001)
    xc, yc = geo.to_xy(sc)
    gap = [np.min(np.hypot(xc - x, yc - y)) for x, y in zip(line["x_m"], line["y_m"],
                                                           strict=True)]
    assert max(gap) <= 5.0 + 1e-6  # half the bend's 10 m width
    assert max(gap) > 1.0  # and not the centreline
    s = line["s_m"]
    assert s[0] == 0.0 and np.all(np.diff(s) > 0)
    seg = np.hypot(np.diff(line["x_m"]), np.diff(line["y_m"]))
    assert s[-1] == pytest.approx(seg.sum())
    turned = np.unwrap(line["psi_rad"])
    assert turned[-1] - turned[0] == pytest.approx(-np.pi / 2, abs=0.05)
    assert _direction_agrees(line) < 0.05
    assert np.max(line["kappa_radpm"]) < 0.01  # a right-hander: no left turning to speak of
    assert np.min(line["kappa_radpm"]) > -0.1  # never tighter than a 10 m radius


def test_raceline_text_is_the_tumftm_layout(locked, tmp_path):
    text = export_raceline(locked)
    head = text.splitlines()[:3]
    assert head[0].startswith("# lsd-ocp raceline: bend_90, transient (locked) lap")
    assert head[2] == "# s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2"
    data = np.loadtxt(io.StringIO(text), delimiter=";")
    line = raceline(locked)
    assert data.shape == (locked["s"].size, 7)
    for k, col in enumerate(RACELINE_COLUMNS):
        assert np.allclose(data[:, k], line[col], atol=1e-6), col
    assert export_raceline(locked, tmp_path / "r.csv").read_text() == text


# --------------------------------------------------------------------------------------------
# The CLI
# --------------------------------------------------------------------------------------------
def test_cli_export_csv_and_raceline(files, tmp_path):
    res = _cli(["export", files["locked"], "--format", "csv", "-o", tmp_path / "a.csv",
                "--step", "10"], tmp_path)
    assert res.exit_code == 0, res.output
    df = pd.read_csv(tmp_path / "a.csv", header=[0, 1])
    assert f"{len(df)} rows" in res.stdout and f"wrote {tmp_path / 'a.csv'}" in res.stdout
    assert np.allclose(np.diff(df["distance"].iloc[:-1, 0]), 10.0)
    res = _cli(["export", files["qss"], "--format", "raceline"], tmp_path)
    assert res.exit_code == 0, res.output
    out = files["qss"].with_name("bend_qss_raceline.csv")  # default: beside the result
    assert f"wrote {out}" in res.stdout
    assert np.loadtxt(out, delimiter=";").shape[1] == 7
    res = _cli(["export", files["qss"], "--format", "csv"], tmp_path)
    assert res.exit_code == 0 and files["qss"].with_suffix(".csv").is_file()


@pytest.mark.parametrize("case, needle", [
    ("missing", "not found"),
    ("gg", "kind 'gg'"),
    ("diff_map", "kind"),
    ("format", "--format"),
    ("no_format", "--format"),
    ("raceline_step", "--step"),
    ("long_step", "step"),
    ("zero_step", "--step"),
    ("suffix", ".csv"),
])
def test_cli_export_bad_input_is_one_line_and_writes_nothing(files, tmp_path, case, needle):
    out = ["-o", tmp_path / "x.csv"]
    args = {"missing": [tmp_path / "nope.h5", "--format", "csv", *out],
            "gg": [files["gg"], "--format", "csv", *out],
            "diff_map": [files["diff_map"], "--format", "raceline", *out],
            "format": [files["qss"], "--format", "xlsx", *out],
            "no_format": [files["qss"], *out],
            "raceline_step": [files["qss"], "--format", "raceline", "--step", "2", *out],
            "long_step": [files["qss"], "--format", "csv", "--step", "5000", *out],
            "zero_step": [files["qss"], "--format", "csv", "--step", "0", *out],
            "suffix": [files["qss"], "--format", "csv", "-o", tmp_path / "x.h5"]}[case]
    before = tree_hashes(tmp_path)
    runs = tree_hashes(files["qss"].parent)
    one_error(_cli(["export", *args], tmp_path), needle)
    assert tree_hashes(tmp_path) == before and tree_hashes(files["qss"].parent) == runs
