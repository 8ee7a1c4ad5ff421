"""Study API: :func:`lsd_ocp.api.sim.simulate` and :func:`lsd_ocp.api.diffmap.diff_map`.

Round trips through the result file (``load(to_hdf5(x))`` equals ``x``), the API against the
CLI's files for the same input (two ways to one answer), a run that stalls is flagged with its
arrays up to the stop, ``plot()`` writes nothing, and bad input raises the one-line message
the CLI prints.

Runtime: about 10 s (four short closed-loop runs on the skid pan, two through the CLI; the
maps are closed form).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error, tree_hashes

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.diffmap import DiffMapResult, diff_map
from lsd_ocp.api.result import load
from lsd_ocp.api.sim import Simulation, load_manoeuvre, simulate
from lsd_ocp.cli import main
from lsd_ocp.errors import ConfigError, InputError, SolverError
from lsd_ocp.models.differential import RPM

CAR = (CONFIGS / "rwd_touring_car.yaml").resolve()
SKID_PAN = (ROOT / "tracks" / "sources" / "skid_pan.yaml").resolve()


def _cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


def _manoeuvre(d: Path, body: str, name: str = "m.yaml") -> Path:
    p = d / name
    p.write_text(f"vehicle: {CAR}\npath: {SKID_PAN}\n" + body)
    return p


SHORT = ("name: short\nspeed: {kind: time, time: [0, 1], speed: [20, 21]}\n"
         "sim: {duration: 1.0, check_times: [0.9]}\n")
# A target speed of 1 m/s after 1.5 s: the car brakes to below 2 m/s and the run stops there.
STALL = ("name: stall\nspeed: {kind: time, time: [0, 1.5], speed: [20, 1]}\n"
         "sim: {duration: 3.0}\n")


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    d = tmp_path_factory.mktemp("short")
    path = _manoeuvre(d, SHORT)
    return path, simulate(path)


def _same_arrays(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].units == b[k].units and tuple(a[k].dims) == tuple(b[k].dims), k
        np.testing.assert_allclose(np.asarray(a[k].data, dtype=float),
                                   np.asarray(b[k].data, dtype=float), rtol=0, atol=0,
                                   err_msg=k)


def test_simulate_short_run(short):
    _, sim = short
    assert isinstance(sim, Simulation) and sim.converged and sim.status == "ok"
    st = sim.stats
    assert st["steps"] == 100 and st["duration"] == pytest.approx(1.0)  # 1 s at 0.01 s
    assert st["linearisations"] == 11 and st["check_points"] == 1 and st["wall_time"] > 0
    assert sim.U is sim.result.U and sim.arrays()["U"].units == "m/s"
    assert sim.arrays()["omega"].dims == ("t", "wheel")
    assert sim.car is not None and sim.car.name == load_manoeuvre(short[0]).vehicle.name
    # Table 6.4 row: the QSS eigenvalue at the run's (U, ax, ay) within 5 % of the run's
    assert sim.result.difference_percent[0] < 5.0 and "lam QSS" in sim.table


def test_sim_round_trip(short, tmp_path):
    _, sim = short
    back = load(sim.to_hdf5(tmp_path / "s.h5"))
    assert isinstance(back, Simulation)
    _same_arrays(back.arrays(), sim.arrays())
    assert back.converged and back.status == "ok" and back.name == "short"
    assert back.step == sim.step and back.integrator == "idas"
    assert back.table == sim.table and back.config_yaml == sim.config_yaml
    assert back.stats["steps"] == sim.stats["steps"]


def test_simulate_equals_the_cli_file(short, tmp_path):
    path, sim = short
    res = _cli(["sim", path, "-o", tmp_path / "cli.h5"], tmp_path)
    assert res.exit_code == 0, res.output
    assert sim.table in res.output
    rf = results.read(tmp_path / "cli.h5")
    _same_arrays(rf.groups["sim"], sim.arrays())
    mine = sim.to_result_file()
    assert rf.group_attrs["sim"] == mine.group_attrs["sim"]
    assert {k: rf.attrs[k] for k in mine.attrs} == mine.attrs
    assert (tmp_path / "cli.png").stat().st_size > 10_000  # the CLI's PNG name is unchanged


def test_car_argument_replaces_the_manoeuvres_car(short):
    # the manoeuvre's own car passed as car= drives the same run, to the last bit
    path, sim = short
    again = simulate(path, car=Car.load(CAR))
    _same_arrays(again.arrays(), sim.arrays())


def test_plot_writes_nothing(short, tmp_path):
    import matplotlib.pyplot as plt

    _, sim = short
    dm = diff_map(CONFIGS / "diffs" / "plate.yaml")
    before = tree_hashes(tmp_path)
    with contextlib.chdir(tmp_path):
        figs = {**{f"sim{k}": f for k, f in sim.plot().items()},
                **{f"diff{k}": f for k, f in dm.plot().items()}}
    assert tree_hashes(tmp_path) == before == {}
    assert set(figs) == {"sim", "diff"}
    assert len(figs["sim"].axes) == 4 and len(figs["diff"].axes) == 3  # 2 panels + colour bar
    plt.close(figs["sim"])


def test_stalled_run_is_flagged_not_passed_off(tmp_path):
    path = _manoeuvre(tmp_path, STALL)
    sim = simulate(path, check=False)
    assert not sim.converged and sim.status == "left_path"
    assert "the car left the path" in sim.message
    # the run is kept up to the stop: the last speed is below 2 m/s, before the 3 s end
    assert sim.U[-1] < 2.0 <= sim.U[-2] and sim.t[-1] < 3.0
    with pytest.raises(SolverError) as err:
        simulate(path)
    assert str(err.value) == sim.message
    assert err.value.result.status == "left_path"
    np.testing.assert_array_equal(err.value.result.U, sim.U)
    back = load(sim.to_hdf5(tmp_path / "stall.h5"))  # flagged in the file too
    assert not back.converged and back.status == "left_path" and back.message == sim.message
    _same_arrays(back.arrays(), sim.arrays())
    # the CLI refuses it as before: exit 2, the same line, nothing written
    out = tmp_path / "cli"
    out.mkdir()
    line = one_error(_cli(["sim", path, "-o", out / "x.h5"], out), "left the path")
    assert line == f"error: {sim.message}"
    assert tree_hashes(out) == {}


@pytest.mark.parametrize("body", [
    "speed: {kind: time, time: [0, 1], speed: [20, 21]}\nsim: {duration: 1.0, "
    "check_times: [2.0]}\n",  # a check time after the end of the run (InputError)
    "speed: {kind: time, time: [0, 1], speed: [20, 21]}\nsim: {stepp: 0.1}\n",  # ConfigError
])
def test_bad_manoeuvre_same_message_as_cli(tmp_path, body):
    path = _manoeuvre(tmp_path, body)
    with pytest.raises((ConfigError, InputError)) as err, contextlib.chdir(tmp_path):
        simulate(path)  # file names in messages are shown relative to the working directory
    lines = err.value.messages if isinstance(err.value, ConfigError) else [str(err.value)]
    res = _cli(["sim", path], tmp_path)
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [f"error: {m}" for m in lines]


def test_simulate_rejects_other_objects():
    with pytest.raises(InputError, match="expected a manoeuvre file or a Manoeuvre config"):
        simulate(42)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# diff maps
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["plate.yaml", "active.yaml", "vc.yaml"])
def test_diff_map_round_trip(name, tmp_path):
    dm = diff_map(CONFIGS / "diffs" / name)
    assert dm.converged and dm.stats["points"] == 121 * 51 + 2 * 61
    back = load(dm.to_hdf5(tmp_path / "d.h5"))
    assert isinstance(back, DiffMapResult)
    _same_arrays(back.arrays(), dm.arrays())
    assert back.map.attrs() == dm.map.attrs() and back.name == dm.name == Path(name).stem
    assert back.map.boundaries == dm.map.boundaries and back.map.pressure == dm.map.pressure
    assert back.summary == dm.summary


def test_diff_map_equals_the_cli_file(tmp_path):
    path = CONFIGS / "diffs" / "vcp.yaml"
    res = _cli(["diff-map", path, "-o", tmp_path / "cli.h5"], tmp_path)
    assert res.exit_code == 0, res.output
    dm = diff_map(path)
    assert res.output.splitlines()[: len(dm.summary)] == dm.summary
    rf = results.read(tmp_path / "cli.h5")
    _same_arrays(rf.groups["diff_map"], dm.arrays())
    assert rf.group_attrs["diff_map"] == dm.map.attrs()
    assert {k: rf.attrs[k] for k in ("config_yaml", "config_file", "name")} == \
        dm.to_result_file().attrs


def test_diff_map_of_a_car_a_file_and_a_config_agree():
    car = Car.load(CAR)
    by_car, by_file = diff_map(car), diff_map(CAR)
    by_cfg = diff_map(car.config.differential, T_in=by_car.map.T_in, dw=by_car.map.dw)
    assert by_car.name == by_file.name == f"{car.name} differential"
    _same_arrays(by_car.arrays(), by_file.arrays())
    _same_arrays(by_cfg.arrays(), by_car.arrays())
    # the grid column at the curve speed is the ramp curve (Fig 3.2 is a cut of Fig 3.8)
    small = diff_map(car, T_in=np.array([-500.0, 500.0]), dw=np.array([0.0, 40 * RPM]))
    assert small.map.T_lock[1, 1] == pytest.approx(small.map.T_lock_drive[-1])
    assert small.map.T_lock[0, 1] == pytest.approx(small.map.T_lock_coast[-1])


def test_bad_diff_file_same_message_as_cli(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("type: plate\nramp_angle_drive_deg: 120\n")
    with pytest.raises(ConfigError) as err, contextlib.chdir(tmp_path):
        diff_map(bad)
    res = _cli(["diff-map", bad], tmp_path)
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [f"error: {m}" for m in err.value.messages]
    with pytest.raises(InputError, match="expected a differential or car file"):
        diff_map(3.0)  # type: ignore[arg-type]
