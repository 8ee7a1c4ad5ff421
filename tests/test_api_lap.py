"""The laps of the study API (issue 16): ``qss_lap`` (thesis Sec 5.3) and ``min_time_lap``
(Ch. 7), their result objects' round trips through HDF5, the CLI's file from the API, plots
that write nothing, solver failures carrying the result, and bad input with the CLI's line.

The transient laps run on a 2 m mesh of the 90-degree bend (thesis Sec 7.2.1) and are shared
by the module's tests (one solve per mode).
"""

from __future__ import annotations

import contextlib
import re

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error, tree_hashes

from lsd_ocp import results
from lsd_ocp.api.lap import Lap, QSSLap, min_time_lap, plot_laps, qss_lap
from lsd_ocp.api.result import load
from lsd_ocp.api.track import Track
from lsd_ocp.cli import main
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError, LsdOcpError, SolverError

BEND = ROOT / "tracks" / "bend_90.yaml"
STEP = TransientSettings(step=2.0)
#: Lap times [s] of the bend on a 2 m mesh (default transient settings otherwise), measured
#: with ``lsd-ocp lap --method transient`` before the study API (issue 16: same numbers).
RECORDED = {"locked": 7.0036559911103735, "optimal": 7.001049630354918,
            "open": 7.123190731959583}
#: Attributes that hold wall times (they differ between two runs of the same lap).
WALL = {"map_wall_time", "lap_wall_time", "created", "wall_time"}


def _cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


def _track_file(d, transient: dict, name: str = "bend_t"):
    """The bend as a transient track file in ``d`` with the given ``transient:`` section."""
    path = d / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "name": name, "vehicle": str(CONFIGS / "rwd_touring_car.yaml"), "method": "transient",
        "source": str(ROOT / "tracks" / "sources" / "bend_90.yaml"), "transient": transient,
    }, sort_keys=False))
    return path


def _same_arrays(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for name, va in a.items():
        vb = b[name]
        assert (va.units, tuple(va.dims)) == (vb.units, tuple(vb.dims)), name
        da, db = np.asarray(va.data), np.asarray(vb.data)
        if da.dtype.kind in "OUS":
            assert da.astype(str).tolist() == db.astype(str).tolist(), name
        else:
            assert np.allclose(da, db, equal_nan=True), name


@pytest.fixture(scope="module")
def qss():
    return qss_lap(BEND)


@pytest.fixture(scope="module")
def laps():
    return {mode: min_time_lap(BEND, diff=mode, settings=STEP) for mode in RECORDED}


# --------------------------------------------------------------------------------------------
# QSS lap
# --------------------------------------------------------------------------------------------
def test_qss_lap_round_trips_through_hdf5(qss, tmp_path):
    assert qss.converged and qss.warnings == [] and qss.stats["points_outside_map"] == 0
    # t is the integral of ds / U (Sec 5.3)
    assert qss.lap_time == pytest.approx(np.trapezoid(1.0 / qss.U, qss.s), rel=1e-2)
    back = load(qss.to_hdf5(tmp_path / "qss.h5"))
    assert isinstance(back, QSSLap) and back.converged
    _same_arrays(qss.arrays(), back.arrays())
    assert back.lap_time == qss.lap_time and back.closed is qss.closed
    assert back.friction == qss.friction and back.name == "bend_90"
    assert np.array_equal(back.ggv.speeds, qss.ggv.speeds)
    assert [back.ggv.area(v) for v in back.ggv.speeds] == [qss.ggv.area(v)
                                                            for v in qss.ggv.speeds]
    assert back.car.name == qss.car.name == "rwd_touring_car"
    assert back.config_yaml == qss.config_yaml
    # what the file holds is what the lap wrote: the same file again
    again = results.read(back.to_hdf5(tmp_path / "again.h5"))
    first = results.read(tmp_path / "qss.h5")
    for g in first.groups:
        _same_arrays(first.groups[g], again.groups[g])
    assert first.group_attrs == again.group_attrs


def test_qss_lap_of_the_api_writes_the_cli_file(qss, tmp_path):
    res = _cli(["lap", BEND, "-o", tmp_path / "cli.h5"], tmp_path)
    assert res.exit_code == 0, res.output
    cli = results.read(tmp_path / "cli.h5")
    api = results.read(qss.to_hdf5(tmp_path / "api.h5"))
    assert api.kind == cli.kind == "lap"
    assert api.groups.keys() == cli.groups.keys() == {"lap", "envelope"}
    for g in cli.groups:
        _same_arrays({k: v for k, v in api.groups[g].items() if k != "solve_time"},
                     {k: v for k, v in cli.groups[g].items() if k != "solve_time"})
    for g in cli.group_attrs:
        assert {k: v for k, v in api.group_attrs[g].items() if k not in WALL} == \
            {k: v for k, v in cli.group_attrs[g].items() if k not in WALL}
    assert {k: v for k, v in api.attrs.items() if k not in WALL} == \
        {k: v for k, v in cli.attrs.items() if k not in WALL}
    # the PNGs: the same names, the same images
    pngs = qss.save_plots(tmp_path / "api")
    assert [p.name for p in pngs] == ["api_speed.png", "api_map.png"]
    for p in pngs:
        assert p.read_bytes() == (tmp_path / p.name.replace("api", "cli")).read_bytes()


def test_qss_lap_takes_a_car_and_friction(qss):
    lap = qss_lap(Track.load(BEND), car=qss.car.with_diff("locked"), friction=0.8)
    assert lap.differential == "locked" and lap.friction == 0.8
    assert lap.ggv.friction == 0.8 and "type: locked" in lap.config_yaml
    assert lap.lap_time > qss.lap_time  # less grip, slower (Sec 7.3.1)


# --------------------------------------------------------------------------------------------
# Transient laps
# --------------------------------------------------------------------------------------------
def test_bend_lap_times_are_the_numbers_before_the_api(laps):
    """Issue 16, 'same numbers as before': open, locked and optimal on the bend."""
    for mode, t in RECORDED.items():
        assert laps[mode].converged and laps[mode].mode == mode
        assert laps[mode].lap_time == pytest.approx(t, rel=1e-6)
    # the optimal differential is at least as fast as either fixed one (Table 7.2)
    assert laps["optimal"].lap_time <= min(laps["open"].lap_time, laps["locked"].lap_time)


def test_transient_lap_round_trips_through_hdf5(laps, tmp_path):
    lap = laps["optimal"]
    assert lap.stats["n_variables"] > 0 and lap.stats["iterations"] == lap.iterations > 0
    assert lap.arrays()["U"].units == "m/s" and lap.arrays()["wear_energy"].units == "J"
    back = load(lap.to_hdf5(tmp_path / "lap.h5"))
    assert isinstance(back, Lap) and back.converged and back.mode == "optimal"
    _same_arrays(lap.arrays(), back.arrays())
    assert back.lap_time == lap.lap_time and back.settings == lap.settings
    assert back.stats == lap.stats and back.config_yaml == lap.config_yaml
    assert back.track.length == pytest.approx(lap.track.length)


def test_plots_write_nothing(qss, laps, tmp_path):
    import matplotlib.pyplot as plt

    before = tree_hashes(tmp_path)
    with contextlib.chdir(tmp_path):
        figs = {**qss.plot(), **{f"t_{k}": f for k, f in laps["open"].plot().items()},
                **{f"all_{k}": f for k, f in plot_laps(list(laps.values())).items()}}
    assert set(figs) == {"speed", "map", "t_map", "t_traces", "t_wear", "t_mesh", "all_map",
                         "all_traces", "all_wear", "all_mesh"}
    # three laps overlaid on the speed panel of the traces, labelled by mode
    speed_axis = figs["all_traces"].axes[0]
    assert [ln.get_label() for ln in speed_axis.get_lines()] == list(laps)
    for f in figs.values():
        plt.close(f)
    assert tree_hashes(tmp_path) == before


def test_unconverged_lap_raises_with_the_result():
    settings = {"step": 2.0, "guess": "simple", "ipopt": {"max_iter": 2}}
    with pytest.raises(SolverError, match="did not converge") as info:
        min_time_lap(BEND, diff="open", settings=settings)
    assert isinstance(info.value.result, Lap) and info.value.result.converged is False
    lap = min_time_lap(BEND, diff="open", settings=settings, check=False)
    assert lap.converged is False and "Maximum" in lap.ipopt_status


# --------------------------------------------------------------------------------------------
# Bad input: the CLI's line
# --------------------------------------------------------------------------------------------
def _api_error(cwd, **kw) -> str:
    with contextlib.chdir(cwd), pytest.raises(LsdOcpError) as info:
        min_time_lap(kw.pop("track"), **kw)
    (line,) = str(info.value).splitlines()
    return line


def test_an_unknown_diff_word_is_the_cli_line(tmp_path):
    line = one_error(_cli(["lap", BEND, "--method", "transient", "--diff", "optimall", "-o",
                           tmp_path / "x.h5"], tmp_path))
    assert line == "error: " + _api_error(tmp_path, track=BEND, diff="optimall")
    assert "optimall" in line and not list(tmp_path.glob("*.h5"))


def test_a_bad_settings_key_is_the_cli_line(tmp_path):
    bad = _track_file(tmp_path, {"step": 2.0, "stepp": 3.0})
    line = one_error(_cli(["lap", bad, "-o", tmp_path / "x.h5"], tmp_path), "transient.stepp")
    assert line == "error: " + _api_error(tmp_path, track=bad)
    good = _track_file(tmp_path, {"step": 2.0}, name="bend_ok")
    api = _api_error(tmp_path, track=good, settings={"step": 2.0, "stepp": 3.0})
    # the same line, but for the line number (the mapping is not in a file)
    assert re.sub(r"^error: (bend)_t\.yaml:\d+:", r"\1_ok.yaml:", line) == api


def test_a_too_coarse_mesh_step_is_the_cli_line(tmp_path):
    coarse = _track_file(tmp_path, {"step": 60.0})
    line = one_error(_cli(["lap", coarse, "-o", tmp_path / "x.h5"], tmp_path), "transient.step")
    assert line == "error: " + _api_error(tmp_path, track=coarse)
    # settings given in memory: the same line without the file's line number
    ok = _track_file(tmp_path, {}, name="bend_ok").relative_to(tmp_path)
    api = _api_error(tmp_path, track=ok, settings=TransientSettings(step=60.0))
    assert re.sub(r"^error: bend_t\.yaml:\d+:", "bend_ok.yaml:", line) == api


def test_bad_api_arguments_are_one_line(tmp_path):
    with pytest.raises(InputError, match=r"^diff: expected car, open"):
        min_time_lap(BEND, diff=3)
    with pytest.raises(InputError, match="transient: expected TransientSettings"):
        min_time_lap(BEND, settings=[1])
    with pytest.raises(LsdOcpError, match="friction"):
        qss_lap(BEND, friction=7.0)
