"""fit-passive on a transient lap source (issue 6): the optimal LSD of the 90-degree bend.

One optimal-LSD solve of ``tracks/bend_90.yaml`` on a coarse 3 m mesh with the default settings
(the locked-axle warm start; module fixture), fitted through the CLI with ``--verify`` (three
more transient solves on the same mesh).  The optimal-LSD NLP has a locked-like local optimum
(every sample locked, the optimal LSD no faster than the locked axle) besides the one that
slips on the corner exit; on the 4 m mesh IPOPT returned the former, and then the cloud holds
only lower bounds and does not fix the drive negative preload (docs/fit.md).  The thesis
direction is a statement about the second, so the test checks first that the source slips.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS, ROOT

from lsd_ocp import results
from lsd_ocp.cli import main
from lsd_ocp.config import load_diff
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError
from lsd_ocp.fit.extract import extract_cloud
from lsd_ocp.jobs.fit import run_fit
from lsd_ocp.jobs.lap_transient import run_transient
from lsd_ocp.models.transient import EPS_GAMMA

TRACK = ROOT / "tracks" / "bend_90.yaml"
SETTINGS = TransientSettings(step=3.0)


def _params(h5):
    grp = results.read(h5).groups["params"]
    names = [str(n) for n in grp["name"].data]
    return dict(zip(names, grp["value"].data, strict=True)), dict(
        zip(names, grp["at_bound"].data.astype(bool), strict=True))


@pytest.fixture(scope="module")
def bend(tmp_path_factory):
    d = tmp_path_factory.mktemp("fit_lap")
    src = d / "bend_optimal.h5"
    job = run_transient(TRACK, diff="optimal", output=src, settings=SETTINGS)
    assert job.converged, job.ipopt_status
    out = d / "bend_fit.yaml"
    res = CliRunner().invoke(main, ["fit-passive", str(src), "-o", str(out), "--verify"])
    assert res.exit_code == 0, res.output
    h5 = d / "bend_fit.h5"
    params, at_bound = _params(h5)
    verify = yaml.safe_load(results.read(h5).attrs["verify"])
    return SimpleNamespace(dir=d, src=src, yaml=out, h5=h5, output=res.output, params=params,
                           at_bound=at_bound, verify=verify, lap_time=job.lap_time)


def test_lap_cloud_is_driven_axle_input_torque_and_full_locking_torque(bend):
    # Sec 3.1 / 7.1.1 and docs/conventions.md: drive input = gamma_t on the driven (rear) axle,
    # share 1 for the RWD car; coast input = the rear brake torque, share 1 - front_bias;
    # T_lock = |T_left - T_right|, twice the file's Chapter 7 T_lock (Eq 7.3)
    lap = results.read(bend.src).groups["lap"]
    cloud = extract_cloud(bend.src)
    gamma = lap["gamma_t"].data[1:]  # the free-start node s = 0 (Eq 7.31) is left out
    assert cloud.n_start == 1 and cloud.n == lap["s"].data.size - 1
    front_bias = yaml.safe_load((CONFIGS / "rwd_touring_car.yaml").read_text())["brakes"][
        "front_bias"]
    # away from the smooth drive/brake switch of width EPS_GAMMA (the OCP's own split, which
    # the cloud follows): there it is within 1 - tanh(4) = 7e-4 of the exact step
    far = 4.0 * EPS_GAMMA
    drive, coast = gamma > far, gamma < -far
    assert drive.sum() >= 10 and coast.sum() >= 10
    assert cloud.T_in[drive] == pytest.approx(gamma[drive], rel=1e-3)
    assert cloud.T_in[coast] == pytest.approx((1.0 - front_bias) * gamma[coast], rel=2e-3)
    assert cloud.T_lock == pytest.approx(np.abs(lap["T_bias"].data[1:]), abs=1e-9)
    assert cloud.T_lock == pytest.approx(2.0 * np.abs(lap["T_lock"].data[1:]), abs=1e-6)
    assert np.array_equal(cloud.locked, np.abs(lap["dw"].data[1:]) < 0.1)


def test_optimal_bend_leaves_the_diff_open_at_small_drive_torque(bend):
    """Table 7.4: fitted to the optimal LSD of the 90-degree bend, the drive negative preload is
    +270 Nm -- after the apex the optimum leaves the diff open at small drive torque.  Checked on
    the optimum's own slipping drive samples: their bias grows with the drive torque (a ramp),
    and the straight line through them reaches zero bias at a positive drive torque (257 Nm on
    this mesh).

    The fitted parameter itself depends on the local optimum IPOPT returns: on this one, four
    locked samples just after the brake-to-drive switch (drive torque < 120 Nm) need ~100 Nm,
    which no monotone passive law combines with an open diff at 350 Nm, and the fit settles near
    zero (-1 Nm); on the slower optimum found before the primal-dual warm start (docs/ocp.md)
    it was +253 Nm.  So the fit is only required to fix the parameter by values (not at a
    bound)."""
    cloud = extract_cloud(bend.src)
    slipping_drive = (~cloud.locked) & (cloud.T_in > 0.0)
    # the source is the optimum that slips on the corner exit (not the locked-like local
    # optimum): the drive side is then fixed by slipping points (values), not by lower bounds
    assert slipping_drive.sum() >= 5, "the optimal LSD stayed locked: see docs/fit.md"
    slope, icpt = np.polyfit(cloud.T_in[slipping_drive], cloud.T_lock[slipping_drive], 1)
    assert slope > 0.0
    assert -icpt / slope > 0.0
    assert not bend.at_bound["negative_preload_drive"]


def test_verify_passive_between_optimal_and_the_worse_of_open_and_locked(bend):
    # a passive diff is one admissible bias history of the optimal LSD, so it is no faster
    # (2e-4 relative: IPOPT tolerance and the optimal mode's smooth sign law, as test_ocp.py);
    # a fit worth having is no slower than the worse of open and locked
    v = bend.verify
    assert v["metric"] == "lap_time"
    assert v["optimal"] == pytest.approx(bend.lap_time, rel=1e-12)
    assert all(run["converged"] for run in v["runs"].values()), v["runs"]
    assert v["passive"] >= v["optimal"] * (1.0 - 2e-4)
    assert v["passive"] <= max(v["open"], v["locked"]) * (1.0 + 2e-4)
    # Table 7.2 order on the same mesh: open is the slowest
    assert v["open"] > v["locked"]
    assert "lap time [s]" in bend.output


def test_fitted_yaml_passes_check_and_matches_the_reported_parameters(bend):
    res = CliRunner().invoke(main, ["check", str(bend.yaml)])
    assert res.exit_code == 0, res.output
    p = load_diff(bend.yaml).params()
    assert math.degrees(p.ramp_angle_drive) == pytest.approx(bend.params["ramp_angle_drive"],
                                                             abs=0.01)
    assert p.negative_preload_drive == pytest.approx(bend.params["negative_preload_drive"],
                                                     abs=0.1)
    assert p.friction_faces == bend.params["friction_faces"]


def test_verify_reruns_with_the_source_transient_settings(bend, tmp_path, monkeypatch):
    # the re-runs use the source's stored settings (mesh, scheme, limits, IPOPT), friction and
    # car (only the passive run's differential is the fitted one); only the warm start is set
    # to the locked axle (a start point, not a different NLP)
    import lsd_ocp.ocp.sensitivity as sensitivity
    import lsd_ocp.ocp.strategy as strategy
    from lsd_ocp.config.lap import LapConfig

    src = results.read(bend.src)
    stored = TransientSettings.model_validate_json(src.attrs["transient_settings"])
    vehicle = LapConfig.model_validate(yaml.safe_load(src.attrs["config_yaml"])).vehicle
    calls = []

    def fake(car, track, settings, *, mode, friction=1.0, progress=None):
        calls.append((mode, car, friction, settings, track))
        result = SimpleNamespace(lap_time=7.0, converged=True, ipopt_status="Solve_Succeeded",
                                 iterations=1, solve_time=0.0)
        return strategy.StrategyOutcome(result, None, 0.0), None  # (outcome, KKT point)

    # min_time_lap's strategy call (solve_lap plus the KKT point for the sensitivities)
    monkeypatch.setattr(sensitivity, "solve_lap_kkt", fake)
    job = run_fit(bend.src, output_yaml=tmp_path / "fit.yaml", verify=True)
    assert [c[0] for c in calls] == ["locked", "passive", "open"]
    fitted = load_diff(tmp_path / "fit.yaml")
    for mode, car, friction, st, track in calls:
        assert st.model_copy(update={"warm_start": stored.warm_start, "diff": stored.diff}) == \
            stored
        assert st.warm_start == "locked" and st.step == SETTINGS.step
        assert friction == src.group_attrs["lap"]["friction"]
        want = vehicle.model_copy(update={"differential": fitted}) if mode == "passive" \
            else vehicle
        assert car == want
        assert track.length == pytest.approx(float(src.groups["lap"]["s"].data[-1]), rel=0.02)
    assert job.verify["passive"] == 7.0
    # in memory: the re-runs write nothing (no temporary track or differential YAML, no HDF5,
    # no PNG) in the working directory, the temp dir or beside the source
    import os
    import tempfile

    from lsd_ocp.api.fit import fit_passive

    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))

    def files():
        return {os.path.join(r, f) for d in (cwd, tmp, bend.dir) for r, _, fs in os.walk(d)
                for f in fs}

    before = files()
    assert fit_passive(bend.src, verify=True).verification["runs"].keys() == {
        "locked", "passive", "open"}
    assert files() == before


def test_a_lap_object_and_its_file_give_the_same_fit(bend):
    # the study API's Lap (read back by lsd_ocp.load) is fitted as its file is
    from lsd_ocp.api.fit import fit_passive
    from lsd_ocp.api.result import load

    lap = load(bend.src)
    in_memory, from_file = fit_passive(lap), fit_passive(bend.src)
    assert in_memory.plate == from_file.plate
    assert in_memory.params == from_file.params
    for name, var in from_file.arrays().items():
        assert np.array_equal(np.asarray(in_memory.arrays()[name].data).astype(str),
                              np.asarray(var.data).astype(str)), name


def test_bad_lap_sources_are_input_errors(bend, tmp_path):
    src = results.read(bend.src)

    def variant(name, **change):
        rf = results.ResultFile(kind=src.kind, groups=change.get("groups", src.groups),
                                group_attrs=change.get("group_attrs", src.group_attrs),
                                attrs=change.get("attrs", src.attrs))
        return results.write(tmp_path / name, rf)

    unconverged = variant("unconverged.h5", group_attrs={
        "lap": {**src.group_attrs["lap"], "converged": False,
                "ipopt_status": "Maximum_Iterations_Exceeded"}})
    res = CliRunner().invoke(main, ["fit-passive", str(unconverged)])
    assert res.exit_code == 2 and "did not converge" in res.output
    qss = variant("qss.h5", groups={"lap": {k: v for k, v in src.groups["lap"].items()
                                            if k != "T_bias"}})
    with pytest.raises(InputError, match="no differential history"):
        run_fit(qss)
    no_settings = variant("no_settings.h5", attrs={k: v for k, v in src.attrs.items()
                                                   if k != "transient_settings"})
    with pytest.raises(InputError, match="transient_settings"):
        run_fit(no_settings, output_yaml=tmp_path / "x.yaml", verify=True)
    # the torque split comes from the stored vehicle: one that does not load is an error
    cfg = yaml.safe_load(src.attrs["config_yaml"])
    cfg["vehicle"]["brakes"]["front_bias"] = 1.5
    bad_car = variant("bad_car.h5", attrs={**src.attrs, "config_yaml": yaml.safe_dump(cfg)})
    res = CliRunner().invoke(main, ["fit-passive", str(bad_car)])
    assert res.exit_code == 2 and "brakes.front_bias" in res.output
