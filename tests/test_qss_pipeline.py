"""The GG-V map -> QSS lap pipeline (lsd_ocp.qss.pipeline): one solver per car and settings
in the process cache, the same envelopes as a freshly built solver, the recorded GG areas of
the shipped car, and the default map speeds against their closed form."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp.api.car import Car
from lsd_ocp.cache import CACHE
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.lap import qss_lap
from lsd_ocp.qss.pipeline import gg_solver, ggv_map, lap_on_track, map_speeds

#: Envelope areas of configs/rwd_touring_car.yaml at 20 and 60 m/s ((m/s^2)^2), recorded
#: with `lsd-ocp gg configs/rwd_touring_car.yaml --speeds 20,60` before the pipeline existed.
AREAS_20_60 = (457.69455437007156, 338.11846900215846)


@pytest.fixture(scope="module")
def car():
    return Car.load(CONFIGS / "rwd_touring_car.yaml").config


def test_gg_areas_of_the_shipped_car_are_the_recorded_ones(car):
    res = ggv_map(car, speeds=[20.0, 60.0])
    assert res.n_failed == 0
    assert [e.area for e in res.envelopes] == pytest.approx(AREAS_20_60, rel=1e-6)
    assert res.meta["diff"] == car.differential.type and res.meta["friction"] == 1.0


def test_one_solver_per_car_and_settings_whatever_the_speeds(car):
    CACHE.clear("gg_solver")
    a = gg_solver(car, points=25)
    assert gg_solver(car, points=25) is a
    # the speeds are an argument of each map, not part of the solver
    assert gg_solver(car, settings=car.gg.model_copy(update={"speeds": [15.0]}), points=25) is a
    assert gg_solver(car, points=27) is not a
    assert CACHE.stats()["gg_solver"].entries == 2


def test_a_reused_solver_gives_the_envelopes_of_a_fresh_one(car):
    ggv_map(car, speeds=[30.0], points=25, friction=0.8)  # the cached solver has run before
    again = ggv_map(car, speeds=[25.0, 45.0], points=25, friction=0.9)
    vm, tyre = build_models(car)
    fresh = GGSolver(vm, tyre, car.gg.model_copy(update={"points": 25})).compute(
        [25.0, 45.0], friction=0.9)
    for e, f in zip(again.envelopes, fresh.envelopes, strict=True):
        np.testing.assert_array_equal(e.converged, f.converged)
        np.testing.assert_allclose(e.ax, f.ax, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(e.ay, f.ay, rtol=1e-12, atol=1e-12)


def test_reuse_keeps_one_map_per_friction_and_less_friction_shrinks_it(car):
    kept = ggv_map(car, speeds=[30.0], points=25, reuse=True)
    assert ggv_map(car, speeds=[30.0], points=25, reuse=True) is kept
    assert ggv_map(car, speeds=[30.0], points=25) is not kept  # reuse is asked for
    wet = ggv_map(car, speeds=[30.0], points=25, friction=0.7, reuse=True)
    assert wet is not kept and wet.meta["friction"] == 0.7
    assert wet.envelopes[0].area < 0.8 * kept.envelopes[0].area


def test_map_speeds_closed_form(car):
    # 7 speeds from 10 m/s to 98 % of the top speed in top gear at the rev limit
    dt = car.drivetrain
    r = car.vehicle.rolling_radius_rear if dt.layout == "rwd" else car.vehicle.rolling_radius_front
    top = dt.engine.max_speed * r / dt.gearbox.ratios[-1]
    sp = map_speeds(car)
    assert len(sp) == 7 and sp[0] == 10.0
    assert sp[-1] == pytest.approx(0.98 * top, rel=1e-12)
    assert np.diff(sp) == pytest.approx(np.full(6, (0.98 * top - 10.0) / 6), rel=1e-12)


def test_lap_on_a_closed_track_drops_the_repeated_sample(car):
    R = 40.0
    s = np.linspace(0.0, 2 * np.pi * R, 201)  # sampled as a closed Track: s[-1] = length
    kappa = np.full_like(s, 1 / R)
    res = ggv_map(car, speeds=[15.0, 25.0, 35.0], points=25)
    lap = lap_on_track(res, s, kappa, closed=True)
    direct = qss_lap(res.ggv_map(), s[:-1], kappa[:-1], closed=True)
    assert lap.s.size == s.size - 1
    assert lap.lap_time == direct.lap_time
    # steady cornering the whole way round at the speed where U^2 / R = ay_peak(U)
    gmap = res.ggv_map()
    U = np.linspace(15.0, 35.0, 20001)
    U_star = U[np.argmin(np.abs(U**2 / R - gmap.ay_peak(U)))]
    assert lap.U == pytest.approx(U_star, rel=5e-3)
    assert lap.lap_time == pytest.approx(2 * np.pi * R / U_star, rel=5e-3)


def test_an_edited_tir_file_is_a_new_solver(tmp_path):
    # an MF tyre's config holds only the .tir path: the solver key holds the file's numbers
    tir = tmp_path / "t.tir"
    tir.write_text((CONFIGS / "tyres" / "sample.tir").read_text())
    yaml_path = tmp_path / "car.yaml"
    yaml_path.write_text(
        (CONFIGS / "rwd_touring_car.yaml").read_text()
        .replace("tyre: tyres/racing_slick.yaml", f"tyre: {tir}")
        .replace("differential: diffs/plate.yaml", f"differential: {CONFIGS}/diffs/plate.yaml"))
    first = gg_solver(Car.load(yaml_path).config, points=25)
    assert gg_solver(Car.load(yaml_path).config, points=25) is first
    text = tir.read_text()
    tir.write_text(text.replace("LMUY                     = 1 ", "LMUY                     = 0.9 "))
    assert gg_solver(Car.load(yaml_path).config, points=25) is not first
