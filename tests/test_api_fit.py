"""The study API's passive fit (thesis Sec 5.7.1, 7.3): ``fit_passive`` -> ``Fit``.

A real source: the active-LSD GG-V map of the shipped car, coarse (25 points at 20 and 60 m/s).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.fit import Fit, fit_passive, verify_failures
from lsd_ocp.api.gg import ggv
from lsd_ocp.api.result import load
from lsd_ocp.cli import main
from lsd_ocp.errors import InputError

SPEEDS = [20.0, 60.0]


def _car(diff: str) -> Car:
    return Car.load(CONFIGS / "rwd_touring_car.yaml").with_diff(diff).with_values(
        {"gg.points": 25})


@pytest.fixture(scope="module")
def active(tmp_path_factory):
    d = tmp_path_factory.mktemp("api_fit")
    res = ggv(_car(str(CONFIGS / "diffs" / "active.yaml")), SPEEDS)
    assert res.converged
    return res, res.to_hdf5(d / "active.h5")


@pytest.fixture(scope="module")
def fitted(active):
    return fit_passive(active[0])


def _files(*dirs):
    return {os.path.join(r, f) for d in dirs for r, _, fs in os.walk(d) for f in fs}


def _assert_same_arrays(a: Fit, b: Fit, rtol: float = 1e-12) -> None:
    xa, xb = a.arrays(), b.arrays()
    assert set(xa) == set(xb)
    for name, va in xa.items():
        vb = xb[name]
        assert (va.units, va.dims) == (vb.units, vb.dims), name
        da, db = np.asarray(va.data), np.asarray(vb.data)
        if da.dtype.kind == "f":
            assert np.allclose(da, db, rtol=rtol, atol=1e-9, equal_nan=True), name
        else:
            assert np.array_equal(da.astype(str), db.astype(str)), name


def test_fit_round_trips_through_its_result_file(fitted, tmp_path):
    back = load(fitted.to_hdf5(tmp_path / "fit.h5"))
    assert isinstance(back, Fit) and back.kind == "fit"
    assert back.plate == fitted.plate and back.yaml_text == fitted.to_yaml()
    assert back.diff == fitted.diff
    assert back.params == pytest.approx(fitted.params, rel=1e-12)
    assert back.metrics == pytest.approx(fitted.metrics, rel=1e-12, nan_ok=True)
    assert back.converged == fitted.converged and back.stats["success"] == fitted.fit.success
    # the reloaded fit predicts the same curves (its parameters are the table's, not the
    # YAML's rounded ones) and the per-bin fits and speed trends come back
    _assert_same_arrays(back, fitted)
    assert back.bin_speeds == fitted.bin_speeds == SPEEDS
    assert {n: t.slope for n, t in back.trend.items()} == pytest.approx(
        {n: t.slope for n, t in fitted.trend.items()}, rel=1e-9)
    # the report too, but for the two per-bin metrics the file does not keep (NaN)
    kept = ("locked shortfall", "RMSE (all as values)")
    lines = [ln for ln in fitted.report().splitlines() if not ln.startswith(kept)]
    assert [ln for ln in back.report().splitlines() if not ln.startswith(kept)] == lines
    # and it writes the file it was read from
    again = back.to_result_file()
    first = results.read(tmp_path / "fit.h5")
    assert set(again.groups) == set(first.groups)
    assert again.group_attrs["params"] == pytest.approx(first.group_attrs["params"])
    assert again.attrs["diff_yaml"] == first.attrs["diff_yaml"]


def test_in_memory_result_and_its_file_give_the_same_fit(active, fitted):
    from_file = fit_passive(active[1])
    assert from_file.plate == fitted.plate
    assert from_file.params == fitted.params
    _assert_same_arrays(from_file, fitted, rtol=0.0)
    assert str(active[1]) in from_file.report().splitlines()[0]
    # what the file was read as is named in the report and the YAML header
    assert from_file.source == str(active[1])
    assert f"to {active[1].name} (gg)" in from_file.to_yaml()


def test_fitted_yaml_passes_check_and_goes_into_a_car(fitted, tmp_path):
    path = fitted.save_yaml(tmp_path / "fit.yaml")
    assert path.read_text() == fitted.to_yaml()
    res = CliRunner().invoke(main, ["check", str(path)])
    assert res.exit_code == 0, res.output
    assert "valid differential config" in res.output
    car = Car.load(CONFIGS / "rwd_touring_car.yaml")
    with_config, with_file = car.with_diff(fitted.diff), car.with_diff(path)
    assert with_config.config.differential == with_file.config.differential
    assert with_config.config.differential.type == "plate"
    p = with_config.config.differential.params()
    assert float(p.negative_preload_drive) == pytest.approx(
        fitted.params["negative_preload_drive"], abs=0.05)
    assert round(float(p.friction_faces)) == fitted.params["friction_faces"]


def test_verify_runs_in_memory(active, tmp_path, monkeypatch):
    # no temporary YAML, HDF5 or PNG: nothing appears in the working directory, the temp dir
    # or beside the source while the source study is re-run three times
    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    watched = (cwd, tmp, active[1].parent)
    before = _files(*watched)
    messages: list[str] = []
    fit = fit_passive(active[0], verify=True, progress=messages.append)
    assert _files(*watched) == before
    v = fit.verification
    assert v["metric"] == "gg_area" and v["speeds"] == SPEEDS
    assert set(v["runs"]) == {"passive", "open", "locked"} and len(messages) == 3
    assert fit.converged and verify_failures(v) == []
    # the optimal areas are the source's, and the passive re-run is the map of the car with
    # fit.diff (two ways of putting the fitted plate in the car agree)
    assert v["optimal"] == [active[0].area(s) for s in SPEEDS]
    passive = ggv(_car(str(CONFIGS / "diffs" / "active.yaml")).with_diff(fit.diff), SPEEDS)
    assert v["passive"] == pytest.approx([passive.area(s) for s in SPEEDS], rel=1e-9)
    # Sec 7.3: a passive diff is a special case of the active one (0.5 % for IPOPT's tolerance)
    for k in range(len(SPEEDS)):
        assert v["passive"][k] <= v["optimal"][k] * 1.005
        assert v["lost_vs_optimal"][k] == pytest.approx(
            100.0 * (v["passive"][k] - v["optimal"][k]) / v["optimal"][k], rel=1e-12)
    assert "verify (source job re-run" in fit.report()
    # the verify table round-trips with the fit
    assert load(fit.to_hdf5(tmp_path / "v.h5")).verification == v


def test_a_result_that_cannot_be_fitted_is_the_clis_error(tmp_path):
    V = results.Var
    rf = results.ResultFile(kind="diff-map", groups={"map": {"x": V(np.zeros(3), "1", ("x",))}},
                            attrs={"config_yaml": "type: plate\n"})
    path = results.write(tmp_path / "dm.h5", rf)
    with pytest.raises(InputError, match="cannot be fitted") as exc:
        fit_passive(path)
    out = CliRunner().invoke(main, ["fit-passive", str(path)])
    assert out.exit_code == 2
    assert out.output.strip().splitlines() == [f"error: {exc.value}"]
    with pytest.raises(InputError, match="cannot be fitted"):
        fit_passive(rf)
    with pytest.raises(InputError, match="expected a gg or lap result"):
        fit_passive(42)  # type: ignore[arg-type]


def test_a_result_without_locking_torque_is_the_clis_error(tmp_path):
    res = ggv(_car("open"), [20.0])
    path = res.to_hdf5(tmp_path / "open.h5")
    with pytest.raises(InputError, match="no locking torque") as exc:
        fit_passive(path)
    assert "'open'" in str(exc.value) and "\n" not in str(exc.value)
    out = CliRunner().invoke(main, ["fit-passive", str(path)])
    assert out.exit_code == 2
    assert out.output.strip().splitlines() == [f"error: {exc.value}"]
    with pytest.raises(InputError, match="no locking torque"):
        fit_passive(res)
    assert not (tmp_path / "open_fit.yaml").exists()


def test_plot_writes_nothing_and_save_plots_names_the_png(fitted, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    figs = fitted.plot()
    assert list(figs) == [""] and not list(tmp_path.iterdir())
    ax = figs[""].axes[0]
    # the pooled curve first, then one per speed bin (Figs 5.24, 7.13)
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels[0].startswith("fit, all points") and labels[1:3] == [
        "fit at 20 m/s", "fit at 60 m/s"]
    assert np.allclose(ax.get_lines()[0].get_ydata(), fitted.curves[labels[0]][1])
    plt.close(figs[""])
    assert fitted.save_plots(tmp_path / "x_fit") == [tmp_path / "x_fit.png"]
    assert yaml.safe_load(fitted.to_yaml())["type"] == "plate"
