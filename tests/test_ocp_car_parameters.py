"""Car and differential quantities as named NLP parameters of the transient OCP (issue 17
item 1, :mod:`lsd_ocp.ocp.car_parameters`).

The ladder:

* the parametric model Functions, built for one car and evaluated with another car's values,
  equal the constant model built for that other car (every row of the table at once);
* the model cache key ignores exactly those values (and the scale mass);
* on the 90-degree bend (thesis Sec 7.2.1) on a coarse 4 m mesh: a car that differs in its
  mass, or in a ramp angle of its plate differential, is solved by re-using the model, NLP
  graph and IPOPT solver built for the default car (no model, graph or solver is built) and
  gives the lap time of a build from an empty cache;
* the lap-time sensitivity to the mass (envelope theorem, :mod:`lsd_ocp.ocp.sensitivity`) is
  positive and agrees with a central finite difference of two warm-started re-solves.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS, ROOT

import lsd_ocp.ocp.problem as problem_module
from lsd_ocp.api.car import Car
from lsd_ocp.api.lap import min_time_lap
from lsd_ocp.cache import CACHE
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.models.differential import build_differential
from lsd_ocp.models.transient import build_transient_vehicle
from lsd_ocp.models.tyre import build_tyre_function
from lsd_ocp.ocp.car_parameters import (
    CAR_PARAMETERS,
    model_fields,
    parameter_names,
    parameter_values,
    structure_key,
)
from lsd_ocp.ocp.sensitivity import finite_difference, known_keys

BEND = ROOT / "tracks" / "bend_90.yaml"
CAR = CONFIGS / "rwd_touring_car.yaml"
PLATE = CONFIGS / "diffs" / "plate_setup_a.yaml"
#: The coarse mesh of these tests: 4 m, no mesh sequence.
COARSE = {"step": 4.0, "mesh_sequence": []}
#: Every named parameter of a plate car changed at once (the wheelbase 2.75 m and the roll
#: stiffness sum 1 kept, the mass within the 1200 kg scale mass).
OTHER = {
    "vehicle.mass": 1300.0, "vehicle.cg_height": 0.5, "vehicle.yaw_inertia": 1850.0,
    "vehicle.a": 1.30, "vehicle.b": 1.45, "vehicle.roll_distribution_front": 0.55,
    "vehicle.roll_distribution_rear": 0.45, "brakes.front_bias": 0.6,
    "limits.drive_split_rear": 0.9, "limits.max_power": 200000.0,
    "differential.ramp_angle_drive_deg": 40.0, "differential.ramp_angle_coast_deg": 50.0,
    "differential.positive_preload": 120.0, "differential.negative_preload_drive": 30.0,
    "differential.negative_preload_coast": 10.0, "differential.friction_faces": 10,
    "differential.clutch_inner_radius_mm": 65.0, "differential.clutch_outer_radius_mm": 90.0,
}


@pytest.fixture(scope="module")
def plate_car():
    return Car.load(CAR, diff=PLATE)


class _Builds:
    """Counts the OCP models built (:func:`lsd_ocp.ocp.problem.build_ocp_model` calls) and the
    misses of the model, NLP-graph and solver namespaces of the process cache (a miss is a
    build)."""

    SPACES = ("ocp_model", "ocp_nlp", "ocp_solver")

    def __init__(self, monkeypatch) -> None:
        self.models = 0
        build = problem_module.build_ocp_model

        def counting(*args, **kwargs):
            self.models += 1
            return build(*args, **kwargs)

        monkeypatch.setattr(problem_module, "build_ocp_model", counting)

    def mark(self) -> dict[str, int]:
        stats = CACHE.stats()
        return {"models": self.models, **{ns: stats[ns].misses for ns in self.SPACES}}

    def since(self, mark: dict[str, int]) -> dict[str, int]:
        now = self.mark()
        return {k: now[k] - mark[k] for k in mark}


def _no_builds(delta: dict[str, int]) -> None:
    assert delta == {"models": 0, "ocp_model": 0, "ocp_nlp": 0, "ocp_solver": 0}, delta


# --------------------------------------------------------------------------------------------
# The model Functions (no solve)
# --------------------------------------------------------------------------------------------
def test_parametric_model_with_other_values_equals_model_built_for_them(plate_car):
    """The passive OCP model built for the default plate car, evaluated with the values of a
    car that differs in every named parameter, equals the constant model (no parameters, the
    Functions as before issue 17) built for that car: no value of the first car is left."""
    other = plate_car.with_values(OTHER)
    settings = TransientSettings()
    tyre = build_tyre_function(plate_car.config.tyre)
    v_fields, d_fields = model_fields(plate_car.config, "passive")
    par = problem_module.build_ocp_model(
        build_transient_vehicle(plate_car.config, tyre, parameters=v_fields), "passive",
        settings, build_differential(plate_car.config.differential, dynamic=True,
                                     parameters=d_fields))
    const = problem_module.build_ocp_model(
        build_transient_vehicle(other.config, tyre), "passive", settings,
        build_differential(other.config.differential, dynamic=True))
    assert par.parameters.names == ("friction", "eps_dw", *parameter_names(other.config))
    assert const.parameters.names == ("friction", "eps_dw")
    assert par.z_names == const.z_names
    values = parameter_values(other.config)
    assert values["differential.ramp_angle_drive_deg"] == 40.0
    p_par = par.parameters.pack(friction=0.95, eps_dw=0.2, **values)
    p_const = const.parameters.pack(friction=0.95, eps_dw=0.2)
    # a cornering point on the drive side: 25 m/s, slipping wheels, a lagged capacity
    z = {"U": 25.0, "V": 0.4, "r": 0.35, "omega1": 83.0, "omega2": 85.0, "omega3": 86.0,
         "omega4": 88.5, "Fz1": 4200.0, "Fz2": 2600.0, "Fz3": 3900.0, "Fz4": 2300.0,
         "n": 0.8, "psi": 0.05, "delta": 0.04, "gamma_t": 900.0, "T_cap_lag": 400.0}
    zv = np.array([z[n] for n in par.z_names])
    w = np.array([0.05, 2000.0])
    for name in ("rhs", "outputs"):
        a = getattr(par, name)(zv, w, 1.0 / 60.0, p_par)
        b = getattr(const, name)(zv, w, 1.0 / 60.0, p_const)
        for out, va, vb in zip(getattr(par, name).name_out(), a, b, strict=True):
            np.testing.assert_allclose(np.array(va), np.array(vb), rtol=1e-12, atol=1e-9,
                                       err_msg=f"{name}.{out}")
    # the load residual is scaled by m g / 4 of the scale mass (1200 kg) resp. the mass
    ra = np.array(par.load_residual(zv, 1.0 / 60.0, p_par)) * 1200.0
    rb = np.array(const.load_residual(zv, 1.0 / 60.0, p_const)) * 1300.0
    np.testing.assert_allclose(ra, rb, rtol=1e-12, atol=1e-9)


def test_structure_key_ignores_exactly_the_named_parameters(plate_car):
    cfg = plate_car.config
    key = structure_key(cfg, "passive")
    assert structure_key(plate_car.with_values(OTHER).config, "passive") == key
    # Table 3.1's plate LSD differs from setup A in named values only: one model for both
    other_diff = plate_car.with_diff(CONFIGS / "diffs" / "plate.yaml").config
    assert structure_key(other_diff, "passive") == key
    # outside the passive mode the differential does not key the model at all
    vc = plate_car.with_diff(CONFIGS / "diffs" / "vc.yaml").config
    assert structure_key(vc, "locked") == structure_key(cfg, "locked")
    assert structure_key(vc, "passive") != key
    # the open mode keeps the car's quantities as constants (CONSTANT_MODES): they key it
    assert parameter_names(cfg, "open") == ()
    assert structure_key(plate_car.with_values({"vehicle.mass": 1300.0}).config,
                         "open") != structure_key(cfg, "open")
    assert structure_key(vc, "open") == structure_key(cfg, "open")
    for change in ({"vehicle.track_front": 1.6},           # not a named parameter
                   {"vehicle.a": 1.30, "vehicle.wheelbase": 2.70},  # a shorter wheelbase
                   {"vehicle.mass": 2000.0},                # another scale mass (2400 kg)
                   {"differential.ramp_friction": 0.12}):   # not a named parameter
        assert structure_key(plate_car.with_values(change).config, "passive") != key, change
    # every key of a problem can be asked for before the problem is built
    assert set(parameter_names(cfg)) <= set(known_keys())
    assert set(CAR_PARAMETERS) <= set(known_keys())


# --------------------------------------------------------------------------------------------
# Re-solves of the built solver on the bend
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mass_laps(plate_car):
    """The bend (the car's plate differential: passive, with its locked warm start) for the
    default car, then for mass 1300 kg re-using what the first built, then for mass 1300 kg
    from an empty process cache; with the builds counted during the second solve."""
    mp = pytest.MonkeyPatch()
    try:
        builds = _Builds(mp)
        heavy = plate_car.with_values({"vehicle.mass": 1300.0})
        CACHE.clear()
        default = min_time_lap(BEND, car=plate_car, settings=COARSE)
        mark = builds.mark()
        reused = min_time_lap(BEND, car=heavy, settings=COARSE)
        delta = builds.since(mark)
        CACHE.clear()
        mark = builds.mark()
        fresh = min_time_lap(BEND, car=heavy, settings=COARSE)
        fresh_delta = builds.since(mark)
    finally:
        mp.undo()
    return {"default": default, "reused": reused, "fresh": fresh, "delta": delta,
            "fresh_delta": fresh_delta}


def test_mass_change_re_solves_the_built_solver(mass_laps):
    default, reused, fresh = mass_laps["default"], mass_laps["reused"], mass_laps["fresh"]
    assert default.converged and reused.converged and fresh.converged
    _no_builds(mass_laps["delta"])
    # the fresh build did build (the counting sees builds): the locked and passive models
    assert mass_laps["fresh_delta"]["models"] == 2
    assert reused.lap_time == pytest.approx(fresh.lap_time, rel=1e-8)
    assert reused.lap_time > default.lap_time + 1e-3  # 100 kg more is slower, visibly
    assert reused.result.attrs["solver_build_time"] == 0.0


def test_ramp_angle_change_re_solves_the_built_solver(plate_car, monkeypatch):
    """A passive plate differential (configs/diffs/plate_setup_a.yaml, 60 deg ramps) with a
    30 deg drive ramp: re-solved on the solver of the 60 deg car, the time of a fresh build.

    ``warm_start: none`` starts the passive problem from the QSS lap of the car itself: with
    the default locked warm start, the locked solution kept in the process (keyed by the car
    without its differential: the locked problem does not use it) would come from the first
    car's QSS guess, a different start than a fresh build's (path, not model, dependence)."""
    settings = {**COARSE, "warm_start": "none"}
    builds = _Builds(monkeypatch)
    steep = plate_car.with_values({"differential.ramp_angle_drive_deg": 30.0})
    CACHE.clear()
    first = min_time_lap(BEND, car=plate_car, settings=settings)
    mark = builds.mark()
    reused = min_time_lap(BEND, car=steep, settings=settings)
    _no_builds(builds.since(mark))
    again = min_time_lap(BEND, car=plate_car, settings=settings)  # and back
    _no_builds(builds.since(mark))
    CACHE.clear()
    mark = builds.mark()
    fresh = min_time_lap(BEND, car=steep, settings=settings)
    assert builds.since(mark)["models"] == 1
    assert first.converged and reused.converged and again.converged and fresh.converged
    assert first.mode == reused.mode == "passive"
    assert reused.lap_time == pytest.approx(fresh.lap_time, rel=1e-8)
    assert again.lap_time == pytest.approx(first.lap_time, rel=1e-8)
    assert abs(reused.lap_time - first.lap_time) > 1e-6  # the ramp angle reached the model


def test_mass_sensitivity_is_positive_and_matches_finite_difference(mass_laps):
    """dT/d(vehicle.mass) [s/kg] at the default car's optimum (envelope theorem) > 0, within
    5 % of the central difference of two warm-started re-solves at +-1 % of the mass."""
    lap = mass_laps["default"]
    sens = lap.sensitivities()
    assert {"vehicle.mass", "differential.ramp_angle_drive_deg", "friction"} <= set(sens.keys)
    dm = sens["vehicle.mass"]
    assert dm.unit == "kg" and dm.parameter == 1200.0
    assert dm.value > 0.0
    fd = finite_difference(lap._kkt, "vehicle.mass", rel=0.01)
    assert fd.converged
    assert dm.value == pytest.approx(fd.value, rel=0.05)
