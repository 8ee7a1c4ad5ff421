"""Closed-loop time simulation (thesis Sec 4.1.11, Sec 6.3.2, Table 6.4).

Runtime: about 6 s (one 6 s skid-pan run shared by the tests, one short CLI-style run).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CONFIGS, ROOT

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.config.loader import load
from lsd_ocp.config.manoeuvre import DriverSettings, Manoeuvre
from lsd_ocp.config.track import SegmentsSource
from lsd_ocp.errors import ConfigError, InputError
from lsd_ocp.jobs.sim import load_manoeuvre, run_sim
from lsd_ocp.sim import Simulator, slip_saturation

MAN = ROOT / "tracks" / "manoeuvres"
RADIUS = 150.0
# A shortened Fig 6.11a profile: 20 m/s, +3 m/s^2 to 26 m/s, hold, -3 m/s^2 back to 20 m/s.
PROFILE_T = [0.0, 1.0, 3.0, 4.0, 6.0]
PROFILE_U = [20.0, 20.0, 26.0, 26.0, 20.0]
CHECKS = [2.5, 3.9, 5.5]  # accelerating, steady, decelerating


@pytest.fixture(scope="module")
def run():
    car = Car.load(CONFIGS / "rwd_touring_car.yaml")
    src = SegmentsSource.model_validate(
        yaml.safe_load((ROOT / "tracks" / "sources" / "skid_pan.yaml").read_text())
    )
    track = src.build("skid_pan")
    sim = Simulator(car.config)
    res = sim.run(track, DriverSettings(), lambda t, s: float(np.interp(t, PROFILE_T, PROFILE_U)),
                  6.0, start_speed=20.0, check_times=CHECKS)
    return sim, res


def test_table_6_4_qss_eigenvalues_match_linearised_run(run):
    # Table 6.4: QSS eigenvalues at the run's (U, ax, ay) agree with the linearised closed-loop
    # run within 5 % (the thesis: 0.55-4.80 %).
    _, res = run
    assert res.check_ax[0] == pytest.approx(3.0, abs=0.3)  # the phases really are +-3 m/s^2
    assert res.check_ax[2] == pytest.approx(-3.0, abs=0.3)
    assert np.all(np.isfinite(res.eig_qss))
    assert np.all(res.difference_percent < 5.0)
    assert np.all(res.eig_sim < 0)  # 20-26 m/s on the skid pan: stable, as Table 6.4


def test_driver_follows_path_and_speed(run):
    # After the start the car stays within 1 m of the 150 m circle and within 0.6 m/s of the
    # target; in the steady 20 m/s phase ay = U^2 / R (circular motion) within 3 %.
    _, res = run
    late = res.t > 0.5
    assert np.max(np.abs(res.offset[late])) < 1.0
    assert np.max(np.abs(res.U - res.U_target)[late]) < 0.6
    k = int(np.argmin(np.abs(res.t - 0.9)))
    assert res.ay[k] == pytest.approx(res.U[k] ** 2 / RADIUS, rel=0.03)
    assert res.ay[k] == pytest.approx(res.U[k] * res.r[k], rel=0.03)


def test_dae_load_transfer_consistent(run):
    # The algebraic states a_lt equal the model's own accelerations along the run.
    sim, res = run
    f = sim.vm.function
    for k in range(0, len(res.t), 97):
        x = np.r_[res.U[k], res.V[k], res.r[k], res.omega[k]]
        u = np.r_[res.delta[k], max(res.u_tb[k], 0.0), max(-res.u_tb[k], 0.0)]
        out = f(x=x, u=u, a_lt=[res.ax[k], res.ay[k]], friction=1.0)
        assert float(out["ax"]) == pytest.approx(res.ax[k], abs=1e-8)
        assert float(out["ay"]) == pytest.approx(res.ay[k], abs=1e-8)


def test_eigenvalues_over_time_sampled_at_0_1_s(run):
    _, res = run
    assert np.allclose(np.diff(res.t_lin), 0.1)
    assert res.eig_max.shape == res.t_lin.shape and np.all(np.isfinite(res.eig_max))
    # Fig 6.11b: the dominant eigenvalue moves towards zero as the speed rises.
    k20, k26 = np.argmin(np.abs(res.t_lin - 0.9)), np.argmin(np.abs(res.t_lin - 3.9))
    assert res.eig_max[k26] > res.eig_max[k20]


def test_slip_saturation_eq_4_49():
    S = slip_saturation(np.array([0.0, 0.12, -0.12, 1.0]), 0.12, 100.0)
    assert S[0] > 0.99 and S[3] < 0.01  # passes the error below the limit, cuts it beyond
    assert S[1] == pytest.approx(0.5) and S[2] == pytest.approx(0.5)
    assert np.all(np.diff(slip_saturation(np.linspace(0, 0.5, 20), 0.12, 100.0)) < 0)


def test_shipped_manoeuvres_validate():
    sk = load(MAN / "skid_pan.yaml", Manoeuvre)
    assert sk.speed.kind == "time" and max(sk.speed.speed) == 40.0
    assert sk.sim.check_times == [1.0, 4.4, 10.0, 16.0, 19.4]  # Table 6.4 time points
    rp = load(MAN / "qss_replay.yaml", Manoeuvre)
    assert rp.speed.kind == "qss_lap"


def _write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "m.yaml"
    car = (CONFIGS / "rwd_touring_car.yaml").resolve()
    src = (ROOT / "tracks" / "sources" / "skid_pan.yaml").resolve()
    p.write_text(f"vehicle: {car}\npath: {src}\n" + body)
    return p


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("speed: {kind: time, time: [0, 1], speed: [20]}\n", "speed.*'time' has 2 values"),
        ("speed: {kind: time, time: [1, 2], speed: [20, 20]}\n", "must start at 0"),
        ("speed: {kind: time, time: [0, 1], speed: [20, 20]}\nsim: {stepp: 0.1}\n", "stepp"),
        ("speed: {kind: time, time: [0, 1], speed: [20, -3]}\n", "speed"),
        ("speed: {kind: warp}\n", "kind"),
    ],
)
def test_bad_manoeuvre_files(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        load_manoeuvre(_write(tmp_path, body))


def test_missing_manoeuvre_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_manoeuvre(tmp_path / "nope.yaml")


def test_run_sim_writes_hdf5_and_png(tmp_path):
    p = _write(tmp_path, "name: short\nspeed: {kind: time, time: [0, 1], speed: [20, 21]}\n"
                         "sim: {duration: 1.0, check_times: [0.9]}\n")
    job = run_sim(p, tmp_path / "out.h5")
    back = results.read(job.files[0])
    g = back.groups["sim"]
    assert g["eig_max"].units == "1/s" and g["U"].units == "m/s"
    assert np.allclose(g["U"].data, job.result.U)
    assert job.pngs[0].exists() and job.pngs[0].stat().st_size > 1000
    assert "lam QSS" in job.table
