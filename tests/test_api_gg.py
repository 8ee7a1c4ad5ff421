"""The GG side of the study API: ``ggv`` (thesis Ch. 5, with the Ch. 6 grid) and ``phases``
(Tables 6.6-6.7) against the CLI, through HDF5 and back, and their failures.

Coarse on purpose: 31 points per envelope, one or two speeds, a 1.5 m/s^2 grid.
"""

from __future__ import annotations

import contextlib

import matplotlib.pyplot as plt
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, one_error, tree_hashes
from matplotlib.figure import Figure

from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import SPEED_RANGE, GGResult, check_speeds, ggv
from lsd_ocp.api.phases import Phases, phases
from lsd_ocp.api.result import load
from lsd_ocp.cli import SPEED_RANGE as CLI_SPEED_RANGE
from lsd_ocp.cli import main
from lsd_ocp.errors import ConfigError, InputError, SolverError

RWD = CONFIGS / "rwd_touring_car.yaml"


def _run(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def car() -> Car:
    return Car.load(RWD).with_values({"gg.points": 31})


@pytest.fixture(scope="module")
def gg(car) -> GGResult:
    return ggv(car, [20.0, 40.0])


@pytest.fixture(scope="module")
def gg_grid(car) -> GGResult:
    return ggv(car, [20.0], grid=1.5)


@pytest.fixture(scope="module")
def setups(car) -> list[Car]:
    return [car.with_diff(CONFIGS / "diffs" / f"plate_setup_{k}.yaml") for k in "ab"]


@pytest.fixture(scope="module")
def ph(setups) -> Phases:
    return phases(setups, speeds=[20.0], names=["plate_setup_a", "plate_setup_b"],
                  check=False)


def _same_arrays(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k, va in a.items():
        vb = b[k]
        assert va.units == vb.units, k
        da, db = np.asarray(va.data), np.asarray(vb.data)
        assert da.shape == db.shape, k
        if da.dtype.kind in "OUS":
            assert [str(x) for x in da.ravel()] == [str(x) for x in db.ravel()], k
        else:
            assert np.allclose(da.astype(float), db.astype(float), equal_nan=True, rtol=0,
                               atol=0), k


def test_gg_round_trip(gg, tmp_path):
    assert gg.converged and gg.stats["points"] == 62 and gg.stats["failed"] == 0
    back = load(gg.to_hdf5(tmp_path / "gg.h5"))
    assert isinstance(back, GGResult) and back.grid is None
    _same_arrays(gg.arrays(), back.arrays())
    assert back.arrays()["envelope/ay"].units == "m/s^2"
    assert back.arrays()["points/T_lock"].units == "N m"
    for e0, e1 in zip(gg.envelopes.envelopes, back.envelopes.envelopes, strict=True):
        assert np.array_equal(e0.converged, e1.converged)
    for U in (20.0, 40.0):
        assert back.area(U) == gg.area(U) > 0
    assert back.summary() == gg.summary()
    assert back.name == gg.name and back.friction == gg.friction == 1.0
    assert back.car.config == gg.car.config and back.car.yaml_text == gg.car.yaml_text
    assert back.converged and back.stats["iterations"] == gg.stats["iterations"]
    with pytest.raises(InputError, match="no envelope at 30 m/s"):
        gg.area(30.0)


def test_gg_grid_round_trip(gg_grid, tmp_path):
    g = gg_grid.grid
    assert g is not None and g.maps[0].grid.n_feasible >= 10 and not g.active
    back = load(gg_grid.to_hdf5(tmp_path / "grid.h5"))
    assert isinstance(back, GGResult) and back.grid is not None
    _same_arrays(gg_grid.arrays(), back.arrays())
    assert {k for k in back.arrays() if k.startswith("grid/")} >= {"grid/eig_max", "grid/N_diff",
                                                                  "grid/feasible"}
    assert back.arrays()["grid/eig_max"].units == "1/s"
    for r0, r1 in zip(g.summary(), back.grid.summary(), strict=True):
        assert r1 == pytest.approx(r0, nan_ok=True)
    assert back.area(20.0) == gg_grid.area(20.0)
    m = g.maps[0]  # every feasible point was solved inside the envelope
    assert not (m.grid.feasible & ~m.grid.inside).any()


def test_phases_round_trip(ph, tmp_path):
    assert [r.setup for r in ph.rows] == ["plate_setup_a", "plate_setup_b"]
    assert ph.speeds == [20.0]
    back = load(ph.to_hdf5(tmp_path / "ph.h5"))
    assert isinstance(back, Phases)
    assert back.text == ph.text and "Re(lambda) plate_setup_a" in ph.text
    _same_arrays(ph.arrays(), back.arrays())
    assert back.arrays()["dw"].units == "rad/s" and back.converged == ph.converged
    assert back.config_files == ph.config_files != ""


def test_ggv_equals_the_cli_file(car, gg, tmp_path):
    """The API's map and ``lsd-ocp gg`` of the same car file hold the same numbers."""
    cfg = car.save(tmp_path / "car.yaml")
    res = _run(["gg", cfg, "--speeds", "20,40", "-o", tmp_path / "out" / "gg.h5"], tmp_path)
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / "gg.png").is_file() and (tmp_path / "out" / "gg_diff.png").is_file()
    cli = load(tmp_path / "out" / "gg.h5")
    for key in ("envelope/ax", "envelope/ay", "envelope/area", "points/T_lock"):
        assert np.allclose(cli.arrays()[key].data, gg.arrays()[key].data, rtol=1e-6, atol=1e-9)
    assert f"{gg.area(20.0):15.2f}" in res.output  # the printed table is the API's summary


def test_phases_text_is_what_the_cli_prints(ph, tmp_path):
    a, b = (CONFIGS / "diffs" / f"plate_setup_{k}.yaml" for k in "ab")
    cfg = Car.load(RWD).with_values({"gg.points": 31}).save(tmp_path / "car.yaml")
    res = _run(["gg", cfg, a, b, "--phases", "--speeds", "20", "-o", tmp_path / "p.h5"],
               tmp_path)
    assert res.exit_code == 0, res.output
    cli = load(tmp_path / "p.h5")
    assert cli.text == ph.text  # the file the CLI wrote holds the API's table
    assert ph.text in res.output
    assert (tmp_path / "p_phases.txt").read_text() == cli.text


def test_plot_returns_figures_and_writes_nothing(gg, gg_grid, ph, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    figs = {**gg.plot(), **{f"g{k}": f for k, f in gg_grid.plot().items()},
            **ph.plot()}
    try:
        assert set(gg.plot(envelopes=True, grid=False)) == {"", "diff", "surface"}  # two speeds
        assert {"", "diff", "ggrid_20", "phases"} <= set(figs)
        assert all(isinstance(f, Figure) for f in figs.values())
        assert len(figs["phases"].axes) == 3  # Re(lambda), f_norm, N_diff at one speed
    finally:
        plt.close("all")
    assert tree_hashes(tmp_path) == {}


def test_unconverged_map_raises_with_the_result():
    car = Car.load(RWD).with_values({"gg.points": 9, "gg.solver.max_iter": 1})
    with pytest.raises(SolverError, match="did not converge") as exc:
        ggv(car, [20.0])
    res = exc.value.result
    assert isinstance(res, GGResult) and not res.converged and res.n_failed > 0
    assert ggv(car, [20.0], check=False).n_failed == res.n_failed


def test_bad_input_is_the_cli_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(RWD.read_text().replace("mass: 1200.0", "mass: -5")
                   .replace("tyres/", f"{CONFIGS}/tyres/").replace("diffs/", f"{CONFIGS}/diffs/"))
    with pytest.raises(ConfigError) as exc, contextlib.chdir(tmp_path):
        Car.load(bad)
    line = one_error(_run(["gg", bad], tmp_path), "mass")
    assert line == f"error: {exc.value}"
    with pytest.raises(ConfigError) as exc2, contextlib.chdir(tmp_path):
        ggv(bad)
    assert str(exc2.value) == str(exc.value)

    car = Car.load(RWD)
    for speeds, cli in (([-1], "-1"), ([40, 20], "40,20"), ([20, float("nan")], "20,nan")):
        with pytest.raises(InputError) as exc:
            ggv(car, speeds=speeds)
        assert one_error(_run(["gg", RWD, "--speeds", cli], tmp_path)) == f"error: {exc.value}"
    assert SPEED_RANGE == CLI_SPEED_RANGE
    assert check_speeds(20) == [20.0]
    with pytest.raises(InputError, match="--grid"):
        ggv(car, [20.0], grid=0.0)
    with pytest.raises(InputError, match="friction"):
        ggv(car, [20.0], friction=-1.0)


#: Envelope areas of configs/rwd_touring_car.yaml at 20 and 60 m/s ((m/s^2)^2), recorded with
#: `lsd-ocp gg configs/rwd_touring_car.yaml --speeds 20,60` on 4c75d84, before the study API.
AREAS_BEFORE_THE_API = (457.69455437007156, 338.11846900215846)


def test_gg_areas_of_the_shipped_car_are_the_numbers_before_the_api():
    """Issue 16, 'same numbers as before' (the bend's lap times: tests/test_api_lap.py)."""
    res = ggv(Car.load(RWD), [20.0, 60.0])
    assert res.converged
    assert [res.area(u) for u in (20.0, 60.0)] == pytest.approx(AREAS_BEFORE_THE_API, rel=1e-6)
