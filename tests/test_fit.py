"""Passive plate-LSD fit (issue 6): round trips on synthetic data, Eq 3.47, input checks, YAML."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from lsd_ocp import results
from lsd_ocp.cli import main
from lsd_ocp.config.clutch import VEHICLE_CLUTCH_RADII_MM, ClutchFriction
from lsd_ocp.config.differential import PlateConfig
from lsd_ocp.config.plate_params import PlateParams, ramp_gradient
from lsd_ocp.errors import InputError
from lsd_ocp.fit.extract import extract_cloud
from lsd_ocp.fit.plate_fit import fit_plate, metrics, predict
from lsd_ocp.jobs.fit import run_fit

#: The rig clutch (Table 3.1 geometry: R_rr from Table 3.7, radii backed out of Table 3.5), in m.
RIG_CLUTCH = dict(ramp_contact_radius=0.04449, clutch_inner_radius=0.070,
                  clutch_outer_radius=0.0894)
#: The synthetic truth: a plate with the rig clutch, stated explicitly (the fit's own default is
#: the vehicle clutch, docs/fit.md).
TRUTH = dict(ramp_angle_drive=math.radians(40.0), ramp_angle_coast=math.radians(55.0),
             friction_faces=12.0, preload_torque=80.0, negative_preload_drive=150.0,
             negative_preload_coast=-60.0, **RIG_CLUTCH)
#: The differential stored with the synthetic gg sources: a plate with the truth's (rig) clutch,
#: so the fit works in the geometry the data came from (a plate source gives its own geometry;
#: angles and preloads are left to the fit).
RIG_PLATE_SOURCE = {"type": "plate", "ramp_contact_radius_mm": 44.49,
                    "clutch_inner_radius_mm": 70.0, "clutch_outer_radius_mm": 89.4}


def _cloud(friction: ClutchFriction, noise: float, seed: int = 1, n: int = 120):
    truth = PlateParams(**TRUTH, friction=friction)
    rng = np.random.default_rng(seed)
    T = np.r_[rng.uniform(-1500.0, -5.0, n), rng.uniform(5.0, 2500.0, n)]
    dw = rng.uniform(0.5, 10.0, T.size)
    y = predict(truth, T, dw) + rng.normal(0.0, noise, T.size)
    return truth, T, y, dw


def _base(truth: PlateParams) -> PlateParams:
    # the fit must not start from the truth
    from dataclasses import replace
    return replace(truth, ramp_angle_drive=0.8, ramp_angle_coast=0.8, preload_torque=0.0,
                   negative_preload_drive=0.0, negative_preload_coast=0.0, friction_faces=4)


def _assert_preloads(fit, truth):
    assert fit.value("preload_torque") == pytest.approx(truth.preload_torque, rel=0.05)
    for side in ("drive", "coast"):
        n = f"negative_preload_{side}"
        assert fit.value(n) == pytest.approx(getattr(truth, n), rel=0.05)


def test_round_trip_recovers_angles_preloads_and_faces_with_load_dependent_friction():
    # Eq 3.46 friction: mu_p depends on the clamp load per face, so z_f is identifiable.
    # 1 Nm noise on locking torques of up to ~3 kNm.
    truth, T, y, dw = _cloud(ClutchFriction(model="speed_load"), noise=1.0)
    fit = fit_plate(T, y, dw, base=_base(truth))
    assert fit.faces_identifiable
    assert fit.friction_faces == 12
    assert abs(fit.value("ramp_angle_drive") - 40.0) < 1.0
    assert abs(fit.value("ramp_angle_coast") - 55.0) < 1.0
    _assert_preloads(fit, truth)
    assert fit.rmse < 1.5  # about the noise level


def test_round_trip_with_speed_friction_recovers_gradients_and_preloads():
    # Eq 3.44 friction: nabla_r = c z_f rho(theta) (Eq 3.43), z_f and theta trade exactly, so
    # every count fits alike; the fit must say so and still recover the ramp gradients.
    fr = ClutchFriction(model="speed")
    truth, T, y, dw = _cloud(fr, noise=10.0)
    fit = fit_plate(T, y, dw, base=_base(truth))
    assert not fit.faces_identifiable
    # the documented tie-break: the count whose ramp angles make nabla_r least sensitive to
    # the angle, |d ln rho / d theta| = 2 / sin(2 (theta + atan mu_r)) with rho = cot(theta +
    # atan mu_r) (Eq 3.43); for the same gradient rho scales as 12 / z_f
    phi = math.atan(0.13)

    def worst(z):
        rho = [12.0 / z / math.tan(TRUTH[f"ramp_angle_{s}"] + phi) for s in ("drive", "coast")]
        th = [math.atan(1.0 / r) for r in rho]  # theta + phi
        if any(t - phi > math.radians(80.0) for t in th):
            return math.inf
        return max(2.0 / abs(math.sin(2.0 * t)) for t in th)

    assert fit.friction_faces == min((4, 6, 8, 10, 12, 14, 16), key=worst)
    p = fit.params
    for ang in ("drive", "coast"):
        g_fit = ramp_gradient(getattr(p, f"ramp_angle_{ang}"), p.ramp_friction,
                              p.ramp_contact_radius, 0.11, p.friction_faces,
                              p.clutch_inner_radius, p.clutch_outer_radius)
        g_true = ramp_gradient(TRUTH[f"ramp_angle_{ang}"], p.ramp_friction,
                               p.ramp_contact_radius, 0.11, 12.0,
                               p.clutch_inner_radius, p.clutch_outer_radius)
        assert float(g_fit) == pytest.approx(float(g_true), rel=0.02)
    _assert_preloads(fit, truth)
    # with the count held at the truth the angles come back within 1 deg
    fit12 = fit_plate(T, y, dw, base=_base(truth), friction_faces=(12,))
    assert abs(fit12.value("ramp_angle_drive") - 40.0) < 1.0
    assert abs(fit12.value("ramp_angle_coast") - 55.0) < 1.0


def test_metrics_match_eq_3_47_closed_form():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    m = np.array([1.5, 2.0, 2.0, 4.0])
    out = metrics(y, m)
    sse = 0.25 + 1.0
    assert out["rmse"] == pytest.approx(math.sqrt(sse / 4))
    assert out["nmse"] == pytest.approx(100.0 * sse / (4 * np.var(y)))
    assert metrics(y, y)["nmse"] == 0.0


def test_sensitivities_agree_with_finite_differences():
    truth, T, y, dw = _cloud(ClutchFriction(model="speed"), noise=0.0, n=40)
    fit = fit_plate(T, y, dw, base=_base(truth), friction_faces=(12,))
    p0 = fit.params
    from dataclasses import replace
    h = 1e-3
    for name in ("preload_torque", "negative_preload_drive"):
        up = predict(replace(p0, **{name: getattr(p0, name) + h}), T, dw)
        dn = predict(replace(p0, **{name: getattr(p0, name) - h}), T, dw)
        fd = float(np.sqrt(np.mean(((up - dn) / (2 * h)) ** 2)))
        assert fit.sensitivity[name] == pytest.approx(fd, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Result files: a synthetic 'gg' file with the layout of lsd_ocp/jobs/gg.py
# ---------------------------------------------------------------------------------------------
def _gg_file(path, *, converged=True, n=40, truth=None, kind="gg", source=None):
    truth = truth or PlateParams(**TRUTH)
    source = RIG_PLATE_SOURCE if source is None else source
    rng = np.random.default_rng(3)
    speeds = np.array([20.0, 60.0])
    T = np.stack([np.r_[np.linspace(-1500, -20, n // 2), np.linspace(20, 2500, n // 2)]] * 2)
    dw = rng.uniform(0.5, 5.0, T.shape)
    omega = np.zeros((*T.shape, 4))
    omega[..., 2] = 100.0 + dw
    omega[..., 3] = 100.0
    bias = -predict(truth, T.ravel(), dw.ravel()).reshape(T.shape) + rng.normal(0, 5, T.shape)
    conv = np.full(T.shape, converged)
    V = results.Var
    car = yaml.safe_load((_root() / "configs" / "rwd_touring_car.yaml").read_text())
    car.pop("differential", None)
    rf = results.ResultFile(
        kind=kind,
        groups={"/": {"speeds": V(speeds, "m/s", ("speeds",))},
                "envelope": {"converged": V(conv, "1", ("speeds", "point")),
                             "area": V(np.array([400.0, 300.0]), "m^2/s^4", ("speeds",))},
                "points": {"T_in": V(T, "N m", ("speeds", "point")),
                           "T_bias": V(bias, "N m", ("speeds", "point")),
                           "omega": V(omega, "rad/s", ("speeds", "point", "wheel"))}},
        attrs={"config_yaml": yaml.safe_dump({**car, "differential": source}),
               "name": "synthetic"},
    )
    return results.write(path, rf)


def _root():
    from conftest import ROOT
    return ROOT


def test_run_fit_on_gg_file_writes_yaml_that_check_accepts(tmp_path):
    src = _gg_file(tmp_path / "gg.h5")
    job = run_fit(src, output_yaml=tmp_path / "fit.yaml")
    assert [p.exists() for p in job.files] == [True, True, True]
    assert len(job.bin_fits) == 2 and set(job.trend) >= {"negative_preload_drive"}
    res = CliRunner().invoke(main, ["check", str(job.files[0])])
    assert res.exit_code == 0, res.output
    assert "valid differential config" in res.output
    cfg = PlateConfig.model_validate(yaml.safe_load(job.files[0].read_text()))
    assert cfg.negative_preload("coast") == pytest.approx(job.params["negative_preload_coast"],
                                                          abs=0.1)
    # the data came from TRUTH (5 Nm noise): the pooled fit's preloads come back
    assert job.params["negative_preload_drive"] == pytest.approx(150.0, rel=0.05)
    assert job.metrics["nmse"] < 1.0  # "excellent" by the Sec 3.3.1 guideline
    back = results.read(job.files[1])
    assert back.kind == "fit"
    assert np.allclose(back.groups["cloud"]["T_in"].data, extract_cloud(src).T_in)
    assert "full" in back.attrs["T_lock_convention"]


def test_an_active_source_gets_the_vehicle_clutch_and_its_gradients_come_back(tmp_path):
    # docs/fit.md: an active clutch's radii only set its capacity per bar (they trade with the
    # piston area, Eq 5.18), so the fitted plate takes the vehicle clutch (issue 20), not the
    # radii written in the active section.  Data from a vehicle-clutch plate: its ramp gradients
    # (the identifiable combination, Eq 3.43) and preloads come back.
    r_c1, r_c2 = (1e-3 * r for r in VEHICLE_CLUTCH_RADII_MM)
    truth = PlateParams(**{**TRUTH, "clutch_inner_radius": r_c1, "clutch_outer_radius": r_c2})
    active = {"type": "active", "clutch_inner_radius_mm": 70.0, "clutch_outer_radius_mm": 89.4}
    src = _gg_file(tmp_path / "gg.h5", truth=truth, source=active)
    job = run_fit(src, output_yaml=tmp_path / "fit.yaml")
    cfg = PlateConfig.model_validate(yaml.safe_load(job.files[0].read_text()))
    assert (cfg.clutch_inner_radius_mm, cfg.clutch_outer_radius_mm) == VEHICLE_CLUTCH_RADII_MM
    assert cfg.ramp_contact_radius_mm == 44.49
    for g_fit, g_true in zip(job.fit.params.gradients(), truth.gradients(), strict=True):
        assert float(g_fit) == pytest.approx(float(g_true), rel=0.05)
    # the fitted curve is no further from the noise-free truth than the 5 Nm noise (with
    # nabla_r = 0.34 on drive a 10 Nm shift of T_np moves the curve by only 3.4 Nm, so the
    # thresholds are looser than with the rig clutch's 2.17)
    cloud = extract_cloud(src)
    dev = predict(job.fit.params, cloud.T_in, cloud.dw) - predict(truth, cloud.T_in, cloud.dw)
    assert float(np.sqrt(np.mean(dev**2))) < 5.0


def test_plate_sources_give_their_own_clutch_and_other_sources_the_vehicle_one():
    # The geometry rule of docs/fit.md on stored configs: a gg map of a plate (or VCP) car and
    # a passive lap were produced by that plate, so a refit is the same unit; the optimal, open
    # and locked laps of the same car were not, and get the vehicle clutch.
    from types import SimpleNamespace

    from lsd_ocp.api.fit import _base_config

    def base(kind, diff, mode=None):
        car = {"differential": diff}
        cfg = {"vehicle": car} if kind == "lap" else car
        return _base_config(SimpleNamespace(kind=kind, attrs={"config_yaml": yaml.safe_dump(cfg)},
                                            group_attrs={} if mode is None else {"mode": mode}))

    def radii(b):
        c = PlateConfig.model_validate(b)
        return c.clutch_inner_radius_mm, c.clutch_outer_radius_mm

    rig = (70.0, 89.4)
    own = {**RIG_PLATE_SOURCE, "clutch_inner_radius_mm": 60.0}
    assert radii(base("gg", own)) == (60.0, 89.4)
    assert radii(base("gg", {"type": "vcp", "plate": own, "viscous": {}})) == (60.0, 89.4)
    assert radii(base("gg", {"type": "plate"})) == rig  # the schema defaults it ran with
    assert radii(base("lap", own, "passive")) == (60.0, 89.4)
    for mode in ("optimal", "open", "locked"):
        assert radii(base("lap", own, mode)) == VEHICLE_CLUTCH_RADII_MM
    assert radii(base("gg", {"type": "active", "clutch_inner_radius_mm": 70.0})) == \
        VEHICLE_CLUTCH_RADII_MM
    assert radii(base("gg", {"type": "open"})) == VEHICLE_CLUTCH_RADII_MM
    fr = {"model": "constant", "mu_p": 0.1}
    assert base("gg", {"type": "active", "clutch_friction": fr})["clutch_friction"] == fr
    assert radii(base("gg", own)) != rig


def test_negative_negative_preload_is_a_valid_config():
    # Tables 5.6 and 7.4 fit coast negative preloads of -250, -45 and -50 Nm
    cfg = PlateConfig.model_validate({"type": "plate", "ramp_angle_drive_deg": 36,
                                      "ramp_angle_coast_deg": 30, "friction_faces": 16,
                                      "negative_preload_coast": -250})
    p = cfg.params()
    # at zero coast input the ramp already carries about nabla_r * 250 Nm
    assert float(predict(p, [-1e-3])[0]) > 0.5 * float(p.gradients()[1]) * 250.0


def test_bad_inputs_raise_input_errors(tmp_path):
    with pytest.raises(InputError, match="cannot be fitted"):
        run_fit(_gg_file(tmp_path / "dm.h5", kind="diff-map"))
    with pytest.raises(InputError, match="did not converge"):
        run_fit(_gg_file(tmp_path / "bad.h5", converged=False))
    with pytest.raises(InputError, match="too few points"):
        run_fit(_gg_file(tmp_path / "few.h5", n=4))  # 8 points in all
    with pytest.raises(InputError, match="not found"):
        run_fit(tmp_path / "missing.h5")


# ---------------------------------------------------------------------------------------------
# Locked points as lower bounds (censored least squares, docs/fit.md)
# ---------------------------------------------------------------------------------------------
def test_censored_residual_smooth_form_tends_to_the_piecewise_one():
    import casadi as ca

    from lsd_ocp.fit.plate_fit import EPS_CENSOR, censored_residual, censored_residual_exact

    d = np.linspace(-300.0, 300.0, 601)
    env = d - 40.0  # the need envelope lies 40 Nm above the point's own need
    for w in (0.0, 0.03, 1.0):
        exact = censored_residual_exact(d, env, w)
        smooth = np.array([float(censored_residual(a, b, w)) for a, b in zip(d, env, strict=True)])
        # smooth_min/max over-/under-estimate by at most eps/2 each (lsd_ocp/smooth.py)
        assert np.max(np.abs(smooth - exact)) <= (1.0 + w) * EPS_CENSOR / 2 + 1e-12
    # zero between the need and the envelope, full shortfall below, w * excess above
    assert censored_residual_exact([-10.0, 20.0, 100.0], [-50.0, -20.0, 60.0], 0.1) == \
        pytest.approx([-10.0, 0.0, 6.0])
    x = ca.SX.sym("x")
    assert float(ca.Function("r", [x], [censored_residual(x, x, 0.5)])(200.0)) == \
        pytest.approx(100.0, abs=EPS_CENSOR)  # works on SX


def test_need_envelope_is_the_running_maximum_per_side():
    from lsd_ocp.fit.plate_fit import need_envelope

    T = np.array([100.0, 300.0, 200.0, -50.0, -400.0, -100.0, 250.0])
    need = np.array([50.0, 40.0, 80.0, 10.0, 5.0, 30.0, 999.0])
    locked = np.array([True] * 6 + [False])
    env = need_envelope(T, need, locked)
    # drive by |T|: 100 (50), 200 (80), 300 (40 -> 80); coast: 50 (10), 100 (30), 400 (5 -> 30)
    assert env[:6] == pytest.approx([50.0, 80.0, 80.0, 10.0, 30.0, 30.0])
    assert math.isnan(env[6])  # slipping points have no envelope


def _censored_cloud(seed: int = 5, n: int = 150, locked_share: float = 0.4):
    """Truth plate; locked points report a random part (20-100 %) of the true capacity."""
    truth = PlateParams(**{**TRUTH, "friction": ClutchFriction(model="speed")})
    rng = np.random.default_rng(seed)
    T = np.r_[rng.uniform(-1500.0, -5.0, n), rng.uniform(5.0, 2500.0, n)]
    lk = rng.uniform(size=T.size) < locked_share
    dw = np.where(lk, 0.01, rng.uniform(0.5, 10.0, T.size))
    cap = predict(truth, T, dw)
    y = np.where(lk, cap * rng.uniform(0.2, 1.0, T.size), cap + rng.normal(0.0, 2.0, T.size))
    return truth, T, y, dw, lk, cap


def test_censored_fit_recovers_the_truth_when_locked_points_carry_only_part_of_it():
    # A locked clutch transmits only what the car needs (<= capacity): fitted as lower bounds
    # the truth comes back; fitted as values (the first pass) it is biased low.
    truth, T, y, dw, lk, _cap = _censored_cloud()
    fit = fit_plate(T, y, dw, base=_base(truth), friction_faces=(12,))
    assert fit.censored and fit.n_locked == int(lk.sum())
    assert abs(fit.value("ramp_angle_drive") - 40.0) < 1.0
    assert abs(fit.value("ramp_angle_coast") - 55.0) < 1.0
    _assert_preloads(fit, truth)
    assert fit.locked_met > 0.95
    naive = fit_plate(T, y, dw, base=_base(truth), friction_faces=(12,), censor_locked=False)
    slip = ~lk
    rmse_naive = metrics(y[slip], predict(naive, T[slip], dw[slip]))["rmse"]
    assert fit.rmse < 5.0 < rmse_naive  # noise 2 Nm


def test_side_with_only_locked_points_gets_the_smallest_consistent_capacity():
    # Coast side all locked: the needs bound the capacity from below only.  The regulariser
    # must pick a curve that meets them and lies no higher above their envelope than the truth
    # (which also meets them).
    from lsd_ocp.fit.plate_fit import NEED_TOL, need_envelope

    truth, T, y, dw, lk, _ = _censored_cloud(locked_share=0.0)
    coast = T < 0
    lk = coast.copy()
    dw = np.where(lk, 0.01, dw)
    cap = predict(truth, T, dw)
    rng = np.random.default_rng(9)
    y = np.where(lk, cap * rng.uniform(0.6, 1.0, T.size), y)
    fit = fit_plate(T, y, dw, locked=lk, base=_base(truth), friction_faces=(12,))
    v = predict(fit, T, dw)
    assert np.mean(v[lk] >= y[lk] - NEED_TOL) > 0.95
    env = need_envelope(T, y, lk)
    excess_fit = np.sqrt(np.mean(np.maximum(v[lk] - env[lk], 0.0) ** 2))
    excess_truth = np.sqrt(np.mean(np.maximum(cap[lk] - env[lk], 0.0) ** 2))
    assert excess_fit <= excess_truth + 1.0
    # the slipping drive side still comes back
    assert abs(fit.value("ramp_angle_drive") - 40.0) < 1.0


# ---------------------------------------------------------------------------------------------
# A real source: an active-diff GG map of the shipped car (coarse: 25 points, 20 and 60 m/s)
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def gg_active_fit(tmp_path_factory):
    from lsd_ocp.jobs import gg as gg_job

    d = tmp_path_factory.mktemp("gg_active")
    root = _root() / "configs"
    car = yaml.safe_load((root / "rwd_touring_car.yaml").read_text())
    car["tyre"] = str(root / "tyres" / "racing_slick.yaml")
    car["differential"] = str(root / "diffs" / "active.yaml")
    car["gg"] = {"points": 25}
    cfg = d / "car.yaml"
    cfg.write_text(yaml.safe_dump(car))
    job = gg_job.run([cfg], diff=root / "diffs" / "active.yaml", speeds=[20.0, 60.0],
                     output=d / "active.h5")
    assert job.n_failed == 0
    return run_fit(job.files[0], output_yaml=d / "fit.yaml", verify=True)


def test_fit_to_active_gg_has_positive_drive_negative_preload(gg_active_fit):
    # Tables 5.6 and 7.4: fitted to an optimal/active LSD, the drive negative preload is
    # positive (245-270 Nm in the thesis): the optimum opens the diff at small drive torque.
    job = gg_active_fit
    assert job.fit.censored and job.fit.n_locked > 0
    assert job.params["negative_preload_drive"] > 0.0
    assert all(bf.value("negative_preload_drive") > 0.0 for bf in job.bin_fits)


def test_verify_orders_passive_between_optimal_and_the_worse_of_open_and_locked(gg_active_fit):
    # Issue 6 / Sec 7.3: a passive diff is a special case of the active one, so its envelope is
    # no larger (0.5 % for the IPOPT tolerance), and the fit should do no worse than the worse
    # of open and locked.
    v = gg_active_fit.verify
    assert v["metric"] == "gg_area"
    for k in range(len(v["speeds"])):
        assert v["passive"][k] <= v["optimal"][k] * 1.005
        assert v["passive"][k] >= min(v["open"][k], v["locked"][k]) * 0.995


def test_verify_of_a_gg_source_reports_runs_like_a_lap_source(gg_active_fit):
    # Issue 21: a GG source's verify holds one area per speed; the CLI's failure check used to
    # call float() on those lists (TypeError after the table had printed).  Every re-run now
    # has a 'runs' entry, and the check reads both shapes.
    from lsd_ocp.cli import verify_failures

    v = gg_active_fit.verify
    assert set(v["runs"]) == {"passive", "open", "locked"}
    for name, run in v["runs"].items():
        assert len(v[name]) == len(v["speeds"])
        assert run["converged"] == (run["n_failed"] == 0 and np.isfinite(v[name]).all())
    assert verify_failures(v) == [n for n, r in v["runs"].items() if not r["converged"]]
    broken = {**v, "runs": {}, "open": [v["open"][0], float("nan")]}
    assert verify_failures(broken) == ["open"]


def test_fit_to_active_gg_writes_yaml_that_check_accepts(gg_active_fit):
    yaml_path = gg_active_fit.files[0]
    res = CliRunner().invoke(main, ["check", str(yaml_path)])
    assert res.exit_code == 0, res.output
    back = results.read(gg_active_fit.files[1])
    # the HDF5 marks the locked points, and they are the |dw| < 0.1 rad/s points of the cloud
    assert np.array_equal(back.groups["cloud"]["locked"].data.astype(bool),
                          np.abs(back.groups["cloud"]["dw"].data) < 0.1)
