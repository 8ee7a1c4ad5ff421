"""Differential models, their config schema and the locking-torque maps.

Sources: thesis Sec 3.1-3.6 (Eq 3.5-3.70, Tables 3.1, 3.2, 3.5, 3.7, 3.10), Sec 4.1.6-4.1.7
and Sec 5.7 (Eq 5.18-5.20); docs/differential.md for the lsd-ocp conventions.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from pydantic import TypeAdapter, ValidationError
from scipy.integrate import quad

from lsd_ocp.config.differential import DiffConfig, PlateConfig
from lsd_ocp.config.loader import load
from lsd_ocp.diffmap import SAVEFIG, compute_diff_map, make_diff_map_figure
from lsd_ocp.errors import ConfigError
from lsd_ocp.models import differential as D
from lsd_ocp.models.differential import RPM
from lsd_ocp.results import save_figure

ROOT = Path(__file__).resolve().parents[1]
DIFFS = ROOT / "configs" / "diffs"
PLATE_FILES = ["plate", "plate_setup_a", "plate_setup_b", "plate_setup_c"]
ALL_FILES = ["open", "locked", *PLATE_FILES, "vc", "vcp", "active"]
ADAPTER = TypeAdapter(DiffConfig)


def cfg_of(name: str):
    return load(DIFFS / f"{name}.yaml", DiffConfig)


def validate(data: dict):
    return ADAPTER.validate_python(data)


def f_(x) -> float:
    return float(x)


# ---------------------------------------------------------------------------------------------
# Thesis tables with every input known
# ---------------------------------------------------------------------------------------------
def test_table_3_7_negative_preload_from_clicks():
    # Table 3.7: n_ct = 24, t_hp = 1.25 mm, k_b = 19.6 kN/mm, theta = 55 deg, mu_r = 0.13
    # (Table 3.8); Eq 3.51 with the shipped R_rr = 44.49 mm.
    table = {3: 260.7, 6: 521.4, 9: 782.2, 12: 1042.9, 15: 1303.6}
    R_rr = PlateConfig.model_fields["ramp_contact_radius_mm"].default * 1e-3
    for n_c, T_np in table.items():
        model = f_(D.negative_preload_from_clicks(n_c, 24, 1.25e-3, 19.6e6, R_rr,
                                                  math.radians(55.0), 0.13))
        assert model == pytest.approx(T_np, rel=5e-3)
        # the same through the config schema (drive ramp of Table 3.8)
        cfg = validate({"type": "plate", "ramp_angle_drive_deg": 55, "ramp_angle_coast_deg": 65,
                        "friction_faces": 16, "negative_preload_drive": {"clicks": n_c}})
        assert cfg.negative_preload("drive") == pytest.approx(T_np, rel=5e-3)


def test_table_3_5_positive_preload_linear_in_clicks_and_matched():
    # Table 3.5: n_ct = 24, t_hp = 1.25 mm, k_b = 2.8 kN/mm, z_f = 16.
    clicks = np.array([4.0, 6.0, 8.0, 10.0])
    table = np.array([40.8, 81.7, 122.5, 163.3])
    # the table itself is linear in clicks (equal steps of 40.8 Nm per 2 clicks, to rounding)
    assert np.ptp(np.diff(table)) <= 0.11
    cfg0 = validate({"type": "plate", "ramp_angle_drive_deg": 45, "ramp_angle_coast_deg": 60,
                     "friction_faces": 16})  # Table 3.3 plate with the shipped clutch geometry
    mu_40 = cfg0.clutch_friction.to_params().mu_ref  # Table 3.2 friction at 40 rpm
    model = np.array([f_(D.preload_from_clicks(n, 24, 1.25e-3, 2.8e6, 16, mu_40,
                                               cfg0.clutch_inner_radius,
                                               cfg0.clutch_outer_radius, n_c0=2.0))
                      for n in clicks])
    np.testing.assert_allclose(model, table, rtol=0.01)
    for n, T in zip(clicks, table, strict=True):
        cfg = validate({"type": "plate", "ramp_angle_drive_deg": 45, "ramp_angle_coast_deg": 60,
                        "friction_faces": 16, "positive_preload": {"clicks": float(n)}})
        assert cfg.preload_torque() == pytest.approx(T, rel=0.01)


def test_friction_speed_unit_consistent_with_load_fit():
    # Eq 3.44 (speed test at F_cref = 7 kN) and Eq 3.45 (load test at 40 rpm) describe the same
    # point (40 rpm, 7 kN).  With the slip speed in rpm they agree within 2.5 %; in rad/s not.
    c1, c2, c3, c4, c5, c6, c7 = D.TABLE_3_2
    mu_load_7kN = c5 * 7000.0**c6 + c7
    assert mu_load_7kN == pytest.approx(0.112, abs=5e-4)  # reference README / Sec 3.1.3
    assert c5 * 2000.0**c6 + c7 == pytest.approx(0.121, abs=5e-4)
    mu_speed_rpm = f_(D.clutch_friction_exact(40.0 * RPM))
    assert abs(mu_speed_rpm / mu_load_7kN - 1.0) < 0.025
    mu_speed_rads = c1 * math.tanh(c2 * 40 * RPM) + c3 * (40 * RPM) ** 0.1 + c4
    assert abs(mu_speed_rads / mu_load_7kN - 1.0) > 0.08


def test_clutch_friction_smooth_matches_exact_above_floor_and_is_finite_at_zero():
    fr_sl = D.ClutchFriction(model="speed_load")
    for n in (5.0, 20.0, 40.0, 200.0, 1000.0):
        assert f_(D.clutch_friction(n * RPM)) == pytest.approx(
            f_(D.clutch_friction_exact(n * RPM)), rel=2e-3)
        for F in (2000.0, 7000.0, 12000.0):
            assert f_(D.clutch_friction(n * RPM, F, fr_sl)) == pytest.approx(
                f_(D.clutch_friction_exact(n * RPM, F, fr_sl)), rel=2e-3)
    # at dw = 0 the fit's n**0.1 term has an infinite slope; the floored law is smooth there
    dw = ca.SX.sym("dw")
    d2 = ca.Function("d2", [dw], [ca.hessian(D.clutch_friction(dw), dw)[0]])
    assert np.isfinite(f_(d2(0.0)))


# ---------------------------------------------------------------------------------------------
# Plate: gradients, geometry, locking curve
# ---------------------------------------------------------------------------------------------
def test_ramp_gradient_falls_as_ramp_angle_rises():
    angles = np.radians(np.linspace(10.0, 80.0, 71))
    g = np.array([f_(D.ramp_gradient(a, 0.13, 0.0445, 0.11, 12, 0.07, 0.0894)) for a in angles])
    assert np.all(np.diff(g) < 0.0)
    # Eq 3.37: the ramp force vanishes at the self-locking angle atan(1/mu_r)
    assert f_(D.ramp_force_ratio(math.atan(1 / 0.13), 0.13)) == pytest.approx(0.0, abs=1e-12)


def test_preload_gradient_geometry_matches_direct_integral():
    # Eq 3.31 (closed form with xi, Eq 3.25) against Eq 3.18 + 3.27 integrated numerically
    mu, r_s, r1, r2, d_m1 = 0.10, 0.045, 0.009, 0.020, 0.030
    pa, pc = math.radians(25.0), math.radians(35.0)
    a1, a2 = D.contact_angles(r_s, r1, r2)
    closed = f_(D.preload_gradient_from_geometry(mu, r_s, a1, a2, r1, r2, d_m1, pa, pc))
    integral, _ = quad(lambda r: r * r / math.sqrt(1.0 - (r / r_s) ** 2), r1, r2)  # sin(alpha)
    direct = 2.0 * mu * (2.0 * integral) / (d_m1 * (r2**2 - r1**2)) * math.tan(pa) * math.sin(pc)
    assert closed == pytest.approx(direct, rel=1e-9)
    assert 0.0 < closed < 0.05  # back-face friction alone is below the measured 0.05


def _sweep_sides():
    for name in PLATE_FILES:
        p = cfg_of(name).params()
        for side, args in p.sides().items():
            yield name, side, args
    # no preload at all (Table 3.3): zero transition radius, a corner in the exact form
    p0 = validate({"type": "plate", "ramp_angle_drive_deg": 45, "ramp_angle_coast_deg": 60,
                   "friction_faces": 16, "transition_gain": 5.25}).params()
    yield "table_3_3", "drive", p0.sides()["drive"]


@pytest.mark.parametrize(("name", "side", "args"), list(_sweep_sides()))
def test_locking_curve_continuous_and_monotonic(name, side, args):
    # Fig 3.2: T_lock rises through the preload, transition and ramp regimes (Eq 3.5-3.13)
    T = np.linspace(0.0, 3000.0, 30001)
    h = T[1] - T[0]
    grad_pp, _, grad_r = (f_(a) for a in args[:3])
    smooth = np.array(ca.Function("c", [s := ca.SX.sym("T")],
                                  [D.plate_locking_curve(s, *args)]).map(T.size)(T)).ravel()
    exact = D.plate_locking_curve_exact(T, *(f_(a) for a in args))
    for y in (smooth, exact):
        dy = np.diff(y)
        assert np.all(dy >= -1e-9)  # monotonic
        # continuous: no step larger than the ramp slope allows (the 1 Nm blend of Eq 3.13
        # may steepen the curve locally by a few per cent where it hands over to the ramp)
        assert np.max(dy) <= 1.15 * grad_r * h
        assert np.all(dy >= grad_pp * h * (1 - 1e-6) - 1e-9) or name == "table_3_3"
    g = {k: f_(v) for k, v in D.transition_geometry(*args).items()}
    for t_p in (g["t_p1"], g["t_p2"]):  # the pieces meet at the tangent points
        lo, hi = D.plate_locking_curve_exact(np.array([t_p - 1e-7, t_p + 1e-7]),
                                             *(f_(a) for a in args))
        assert hi - lo == pytest.approx(0.0, abs=1e-5)


def test_smooth_curve_approaches_exact_and_is_c2_everywhere():
    p = cfg_of("plate_setup_c").params()
    args = p.sides()["drive"]
    T = np.linspace(-500.0, 2500.0, 3001)
    exact = D.plate_locking_curve_exact(T, *(f_(a) for a in args))
    errors = []
    for eps in (1.0, 0.1, 0.01):
        s = ca.SX.sym("T")
        fun = ca.Function("c", [s], [D.plate_locking_curve(s, *args, eps=eps)]).map(T.size)
        errors.append(np.max(np.abs(np.array(fun(T)).ravel() - exact)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.05
    # finite second derivative everywhere, even far outside the circle where Eq 3.6 is undefined
    for case in (args, (0.05, 0.0, 2.4, 0.0, 5.25)):
        s = ca.SX.sym("T")
        expr = D.plate_locking_curve(s, *case)
        h = ca.Function("h", [s], [expr, ca.gradient(expr, s), ca.hessian(expr, s)[0]])
        vals = np.array(h.map(7)(np.array([-1e5, -300.0, 0.0, 13.0, 300.0, 2000.0, 1e5])))
        assert np.all(np.isfinite(vals))


def test_plate_capacity_monotonic_in_input_torque_magnitude():
    # away from the drive/coast switch (|T_in| >= 3 EPS_T_IN) both branches rise with |T_in|
    T = np.linspace(3 * D.EPS_T_IN, 3000.0, 3000)
    for name in PLATE_FILES:
        p = cfg_of(name).params()
        f = _cap_fun(p)
        for sign in (1.0, -1.0):
            y = np.array(f(sign * T, np.full(T.size, 40 * RPM))).ravel()
            assert np.all(np.diff(y) > 0.0)
            y_ex = D.plate_capacity_exact(sign * T, 40 * RPM, p)
            assert np.all(np.diff(y_ex) >= 0.0)
            # smooth vs exact: the sqrt guard clamps within EPS_PLATE/2 of the tangent points,
            # which costs at most about nabla_r EPS_PLATE / 4 there
            g_max = max(f_(g) for g in p.gradients(f_(D.clutch_friction(40 * RPM))))
            np.testing.assert_allclose(y, y_ex, atol=0.25 * g_max * D.EPS_PLATE)
        # the capacity never goes negative, also around the switch
        y0 = np.array(f(np.linspace(-100, 100, 3000), np.zeros(3000))).ravel()
        assert np.min(y0) > 0.0


def _cap_fun(p, eps_t_in=D.EPS_T_IN):
    t, w = ca.SX.sym("t"), ca.SX.sym("w")
    return ca.Function("cap", [t, w], [D.plate_capacity(t, w, p, eps_t_in)]).map(3000)


def test_input_torque_sign_selects_drive_or_coast_ramp():
    # Eq 3.54-3.55: T_in > 0 uses the drive curve, T_in < 0 the coast curve
    p = cfg_of("plate").params()  # 30 deg drive / 45 deg coast: different gradients
    mu = f_(D.clutch_friction(40 * RPM))
    sides = p.sides(mu)
    for T in (100.0, 400.0, 1500.0):
        drive = D.plate_locking_curve_exact(T, *(f_(a) for a in sides["drive"]))
        coast = D.plate_locking_curve_exact(T, *(f_(a) for a in sides["coast"]))
        assert drive > coast
        assert f_(D.plate_capacity(T, 40 * RPM, p)) == pytest.approx(drive, rel=1e-3)
        assert f_(D.plate_capacity(-T, 40 * RPM, p)) == pytest.approx(coast, rel=1e-3)
    g_d, g_c = p.gradients(mu)
    slope = (f_(D.plate_capacity(1600.0, 40 * RPM, p)) - f_(D.plate_capacity(1500.0, 40 * RPM, p)))
    assert slope / 100.0 == pytest.approx(f_(g_d), rel=1e-6)
    slope = (f_(D.plate_capacity(-1600.0, 40 * RPM, p))
             - f_(D.plate_capacity(-1500.0, 40 * RPM, p)))
    assert slope / 100.0 == pytest.approx(f_(g_c), rel=1e-6)


def test_negative_preload_shifts_ramp_line_horizontally():
    # Eq 3.12: T_r = nabla_r (T_d - T_np), so in the ramp regime
    # T_lock(T_d + T_np; T_np) = T_lock(T_d; 0)
    base = cfg_of("plate_setup_b").params()
    T_np = 225.0
    shifted = D.PlateParams(**{**base.__dict__, "negative_preload_drive": T_np})
    for T in (600.0, 900.0, 1500.0):
        a = D.plate_capacity(T + T_np, 40 * RPM, shifted)
        b = D.plate_capacity(T, 40 * RPM, base)
        assert f_(a) == pytest.approx(f_(b), abs=1e-3)
        a_ex = D.plate_capacity_exact(T + T_np, 40 * RPM, shifted)
        assert f_(a_ex) == pytest.approx(f_(D.plate_capacity_exact(T, 40 * RPM, base)), abs=1e-9)
    # and it lowers the locking torque below the threshold
    assert f_(D.plate_capacity(200.0, 40 * RPM, shifted)) < f_(D.plate_capacity(200.0, 40 * RPM,
                                                                             base)) / 2


def test_plate_capacity_function_maps_over_parameter_sets():
    # the fitter's Function(T_in, dw, p) equals the pure function for each parameter set
    f = D.plate_capacity_function()
    assert f.name_in() == ["T_in", "dw", "p"] and f.name_out() == ["T_cap"]
    sets = [cfg_of(n).params() for n in PLATE_FILES]
    P = np.column_stack([s.vector() for s in sets])
    T = np.array([-800.0, 50.0, 300.0, 1200.0])
    y = np.array(f.map(len(sets))(T[2], 40 * RPM, P)).ravel()
    for yi, s in zip(y, sets, strict=True):
        assert yi == pytest.approx(f_(D.plate_capacity(T[2], 40 * RPM, s)), rel=1e-12)
        assert s.with_vector(s.vector()).vector() == pytest.approx(s.vector())


# ---------------------------------------------------------------------------------------------
# Clutch law, lag, open and locked
# ---------------------------------------------------------------------------------------------
def test_coulomb_law_smooth_approaches_set_valued_law():
    T_cap = 800.0
    dw = np.array([-3.0, -0.5, -0.1, 0.1, 0.5, 3.0])
    exact = D.coulomb_bias_exact(T_cap, dw)
    np.testing.assert_allclose(exact, -T_cap * np.sign(dw))
    errs = [np.max(np.abs([f_(D.coulomb_bias(T_cap, w, eps)) for w in dw] - exact))
            for eps in (0.05, 0.02, 0.01)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-5
    # sticking: the clutch carries the demanded bias up to its capacity
    assert D.coulomb_bias_exact(T_cap, 0.0, 500.0) == 500.0
    assert D.coulomb_bias_exact(T_cap, 0.0, -2000.0) == -T_cap
    assert all(abs(f_(D.coulomb_bias(T_cap, w))) <= T_cap for w in np.linspace(-1, 1, 41))


def test_lag_step_response_reaches_63_percent_at_tau():
    # Eq 3.52-3.53: first-order lag; a step from T_cap = 0 reaches 1 - 1/e at t = tau
    cfg = cfg_of("plate")
    tau = cfg.lag_time_constant
    m = D.build_differential(cfg, dynamic=True)
    x = ca.SX.sym("x", m.n_x)
    T_in, dw = 1000.0, 40 * RPM
    ode = m.function(T_in=T_in, dw=dw, x=x, u=ca.SX(0, 1))["xdot"]
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ode}, 0.0, [tau, 5 * tau],
                      {"abstol": 1e-10, "reltol": 1e-10})
    xs = np.array(F(x0=m.x0)["xf"]).ravel()
    static = f_(D.build_differential(cfg).function(T_in, dw, np.zeros(0), np.zeros(0))[1])
    assert xs[0] / static == pytest.approx(1 - math.exp(-1), abs=1e-6)
    assert xs[1] / static == pytest.approx(1 - math.exp(-5), abs=1e-6)


def test_open_diff_gives_zero_bias():
    m = D.build_differential(cfg_of("open"))
    assert m.is_open and not m.is_locked and m.n_x == 0 and m.n_u == 0
    for T, w in [(0.0, 0.0), (1500.0, 3.0), (-800.0, -10.0)]:
        out = m.function(T, w, np.zeros(0), np.zeros(0))
        assert f_(out[0]) == 0.0 and f_(out[1]) == 0.0


def test_locked_stiff_law_keeps_dw_tiny_below_capacity():
    m = D.build_differential(cfg_of("locked"))
    assert m.is_locked
    cap = f_(m.function(0.0, 0.0, np.zeros(0), np.zeros(0))[1])
    for bias in (500.0, 3000.0, 10000.0):
        dw = ca.SX.sym("dw")
        res = ca.rootfinder("r", "newton", {"x": dw, "g": m.function(0.0, dw, ca.SX(0, 1),
                                                                    ca.SX(0, 1))[0] + bias})
        w = f_(res(x0=0.0)["x"])
        assert w == pytest.approx(D.EPS_DW * math.atanh(bias / cap), rel=1e-9)
        assert abs(w) < 0.1 * D.LOCK_THRESHOLD  # reported as locked (Sec 4.1.7)
        assert D.is_locked_state(w)


@pytest.mark.parametrize("name", ALL_FILES)
def test_bias_opposes_dw_for_every_type(name):
    rng = np.random.default_rng(3)
    for dynamic in (False, True):
        m = D.build_differential(cfg_of(name), dynamic=dynamic)
        assert m.function.name() == "diff"
        assert m.function.name_in() == list(D.DIFF_INPUTS)
        assert m.function.name_out() == list(D.DIFF_OUTPUTS)
        assert not m.function.has_free()
        x = m.x0 + (500.0 if m.n_x else 0.0) * (np.array(m.x_names) == "T_cap_lag")
        for _ in range(40):
            T_in = rng.uniform(-2000, 2000)
            dw = rng.choice([-1, 1]) * 10 ** rng.uniform(-3, 1.3)
            u = rng.uniform(m.u_lb, m.u_ub) if m.n_u else np.zeros(0)
            T_bias, T_cap, _ = (np.array(v).ravel() for v in m.function(T_in, dw, x, u))
            assert T_cap[0] >= 0.0
            if m.is_open:
                assert T_bias[0] == 0.0
            else:
                assert T_bias[0] * dw < 0.0


def test_function_accepts_mx_and_floats_alike():
    m = D.build_differential(cfg_of("vcp"), dynamic=True)
    T, w, x = ca.MX.sym("T"), ca.MX.sym("w"), ca.MX.sym("x", m.n_x)
    out = m.function(T, w, x, ca.MX(0, 1))
    g = ca.Function("g", [T, w, x], list(out))
    x_num = m.x0 + np.array([100.0, 0.0])  # lag state 100 Nm, fluid at 80 degC
    num = [np.array(v) for v in m.function(300.0, 1.0, x_num, np.zeros(0))]
    via = [np.array(v) for v in g(300.0, 1.0, x_num)]
    for a, b in zip(num, via, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14)


# ---------------------------------------------------------------------------------------------
# Viscous coupling and VCP
# ---------------------------------------------------------------------------------------------
def test_vc_viscosity_falls_with_temperature_and_shear_rate():
    p = cfg_of("vc").params()
    temps = np.linspace(280.0, 420.0, 57)
    nu_T = np.array([f_(D.vc_viscosity(10.0, t, p)) for t in temps])
    assert np.all(np.diff(nu_T) < 0.0)
    # Eq 3.56 at the reference temperature returns the base viscosity (300 kSt, Table 3.10)
    assert f_(D.vc_viscosity_temperature(298.15, p)) == pytest.approx(0.3, rel=1e-12)
    rates = np.logspace(0, 5, 51)
    for theta in (298.15, 353.15):
        nu = np.array([f_(D.vc_viscosity(g, theta, p)) for g in rates])
        assert np.all(np.diff(nu) < 0.0)
        # power law of slope m_sf well above gamma_b (Eq 3.57)
        slope = np.log(nu[-1] / nu[-2]) / np.log(rates[-1] / rates[-2])
        assert slope == pytest.approx(p.shear_viscosity_slope, rel=1e-3)
    # gamma_b: 50 /s at 25 degC and 200 /s at 80 degC (Fig 3.19), held outside
    assert f_(D.vc_critical_shear_rate(298.15, p)) == pytest.approx(50.0, abs=0.5)
    assert f_(D.vc_critical_shear_rate(353.15, p)) == pytest.approx(200.0, abs=0.5)
    assert f_(D.vc_critical_shear_rate(400.0, p)) == pytest.approx(200.0, abs=1e-2)
    assert f_(D.vc_critical_shear_rate(250.0, p)) == pytest.approx(50.0, abs=1e-2)


def test_vc_torque_sec_3_6_and_sec_3_5_3_behaviour():
    p = cfg_of("vc").params()
    T = lambda rpm, theta=353.15: f_(D.vc_torque(rpm * RPM, theta, p))  # noqa: E731
    assert T(50.0) > 250.0  # Sec 3.6: over 250 Nm at 50 rpm, 80 degC
    # Sec 3.5.3: steep rise below 20 rpm, then levelling off
    assert (T(6.0) - T(4.0)) / 2 > 3.0 * (T(51.0) - T(49.0)) / 2
    assert T(70.0) > T(50.0)
    # hotter fluid, less torque (the slow fall of Sec 3.5.3 as the fluid heats)
    assert T(50.0, 373.15) < T(50.0)
    # the single-viscosity effective radius agrees with the radially integrated stress
    for rpm in (5.0, 20.0, 50.0, 70.0):
        assert T(rpm) == pytest.approx(D.vc_torque_quadrature(rpm * RPM, 353.15, p), rel=0.01)


def test_vc_torque_odd_and_smooth_at_zero():
    p = cfg_of("vc").params()
    for w in (0.01, 0.5, 5.0):
        assert f_(D.vc_torque(-w, 353.15, p)) == pytest.approx(-f_(D.vc_torque(w, 353.15, p)))
    dw = ca.SX.sym("dw")
    expr = D.vc_torque(dw, 353.15, p)
    fun = ca.Function("f", [dw], [ca.gradient(expr, dw), ca.hessian(expr, dw)[0]])
    slope, curv = (f_(v) for v in fun(0.0))
    # Newtonian limit of Eq 3.66 at dw -> 0 (viscosity of Eq 3.56, no thinning)
    newton = (p.geometry_factor * p.shear_faces * math.pi * f_(D.vc_viscosity_temperature(
        353.15, p)) * p.density / (2 * p.plate_separation) * (p.outer_radius**4
                                                                 - p.inner_radius**4))
    assert slope == pytest.approx(newton, rel=1e-9)
    assert curv == pytest.approx(0.0, abs=1e-6 * newton)


def test_vc_fluid_heats_at_the_eq_3_68_rate():
    cfg = cfg_of("vc")
    p = cfg.params()
    m = D.build_differential(cfg, dynamic=True)
    assert m.x_names == ("theta_vc",) and m.x0[0] == pytest.approx(353.15)
    dw = 50.0 * RPM
    x = ca.SX.sym("x", 1)
    ode = m.function(0.0, dw, x, ca.SX(0, 1))[2]
    t = np.linspace(0.0, 2.0, 401)
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ode}, 0.0, t[1:],
                      {"abstol": 1e-10, "reltol": 1e-10})
    theta = np.concatenate([m.x0, np.array(F(x0=m.x0)["xf"]).ravel()])
    T_bias = np.array([f_(m.function(0.0, dw, th, np.zeros(0))[0]) for th in theta])
    # energy balance: m_s c_s (theta - theta_0) = integral of the shear power -dw T_bias
    power = -dw * T_bias
    energy = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    np.testing.assert_allclose(p.fluid_mass * p.specific_heat * (theta - theta[0]), energy,
                               rtol=1e-4, atol=1e-6)
    # initial rate dtheta/dt = dw T_vc / (m_s c_s)
    rate0 = dw * f_(D.vc_torque(dw, 353.15, p)) / (p.fluid_mass * p.specific_heat)
    assert (theta[1] - theta[0]) / (t[1] - t[0]) == pytest.approx(rate0, rel=1e-2)
    assert np.all(np.diff(theta) > 0) and np.all(np.diff(np.abs(T_bias)) < 0)


def test_vcp_is_plate_plus_vc():
    # Eq 3.69-3.70
    vcp, plate, vc = (D.build_differential(cfg_of(n)) for n in ("vcp", "plate", "vc"))
    z = np.zeros(0)
    for T, w in [(800.0, 2.0), (-600.0, -4.0), (50.0, 0.02), (-1500.0, 7.0)]:
        total = f_(vcp.function(T, w, z, z)[0])
        assert total == pytest.approx(f_(plate.function(T, w, z, z)[0])
                                      + f_(vc.function(T, w, z, z)[0]), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Active
# ---------------------------------------------------------------------------------------------
def test_active_capacity_linear_in_pressure_with_200_bar_bound():
    cfg = cfg_of("active")
    m = D.build_differential(cfg)
    assert m.u_names == ("p_clutch",) and m.u_units == ("Pa",)
    assert m.u_lb[0] == 0.0 and m.u_ub[0] == pytest.approx(200e5)  # Sec 5.7, Eq 5.20
    cap = lambda p, w=3.0: f_(m.function(100.0, w, np.zeros(0), [p])[1])  # noqa: E731
    assert cap(0.0) == 0.0
    for p in (10e5, 50e5, 200e5):
        assert cap(2 * p) == pytest.approx(2 * cap(p), rel=1e-12)
    # Eq 5.18 with force = pressure x area on z_f faces
    a = cfg.params()
    mu = f_(D.clutch_friction(3.0, None, a.friction))
    K = f_(D.clutch_radius_factor(a.clutch_inner_radius, a.clutch_outer_radius))
    assert cap(100e5) == pytest.approx(2 / 3 * 100e5 * a.piston_area * a.friction_faces * mu * K)


# ---------------------------------------------------------------------------------------------
# Conventions
# ---------------------------------------------------------------------------------------------
def test_thesis_chapter_7_converters_round_trip():
    # Eq 7.3: T3 - T4 = 2 T_lock,ch7 -> lsd-ocp T_bias = T3 - T4
    k_gamma, T7 = 900.0, 120.0
    T3, T4 = k_gamma / 2 + T7, k_gamma / 2 - T7
    assert D.from_thesis_ch7(T7) == pytest.approx(T3 - T4)
    assert D.to_thesis_ch7(D.from_thesis_ch7(T7)) == pytest.approx(T7)


# ---------------------------------------------------------------------------------------------
# Config schema
# ---------------------------------------------------------------------------------------------
PLATE_OK = {"type": "plate", "ramp_angle_drive_deg": 30, "ramp_angle_coast_deg": 45,
            "friction_faces": 12}


@pytest.mark.parametrize(
    ("patch", "key"),
    [
        ({"ramp_angle_drive_deg": 0}, "ramp_angle_drive_deg"),
        ({"ramp_angle_drive_deg": 90}, "ramp_angle_drive_deg"),
        ({"ramp_angle_coast_deg": 95}, "ramp_angle_coast_deg"),
        ({"ramp_angle_coast_deg": 85}, "ramp_angle_coast_deg"),  # above atan(1/mu_r)
        ({"friction_faces": 7}, "friction_faces"),
        ({"friction_faces": 0}, "friction_faces"),
        ({"friction_faces": -4}, "friction_faces"),
        ({"positive_preload": -10}, "positive_preload"),
        ({"negative_preload_drive": {"torque": -5, "clicks": 3}}, "negative_preload_drive"),
        ({"negative_preload_coast": {"clicks": -1}}, "negative_preload_coast"),
        ({"transition_gain": -1}, "transition_gain"),
        ({"ramp_frictoin": 0.1}, "ramp_frictoin"),
        ({"clutch_friction": {"model": "speed", "mu_p": 0.1}}, "clutch_friction"),
        ({"preload_gradient": -0.1}, "preload_gradient"),
    ],
)
def test_plate_config_rejects_bad_values_naming_the_key(tmp_path, patch, key):
    data = {**PLATE_OK, **patch}
    with pytest.raises(ValidationError) as exc:
        validate(data)
    assert any(key in err["loc"] for err in exc.value.errors())
    path = tmp_path / "d.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as cerr:
        load(path, DiffConfig)
    assert f": {key}" in str(cerr.value)


def test_friction_face_message_reads_after_the_key(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(yaml.safe_dump({**PLATE_OK, "friction_faces": 7}))
    with pytest.raises(ConfigError) as exc:
        load(path, DiffConfig)
    assert "friction_faces: must be a positive even integer, got 7" in str(exc.value)


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"type": "viscous", "base_viscosity_kSt": -300}, "base_viscosity_kSt"),
        ({"type": "viscous", "shear_faces": 0}, "shear_faces"),
        ({"type": "viscous", "plate_separation_mm": 0}, "plate_separation_mm"),
        ({"type": "active", "pressure_max_bar": -1}, "pressure_max_bar"),
        ({"type": "active", "friction_faces": 5}, "friction_faces"),
        ({"type": "locked", "capacity": 0}, "capacity"),
        ({"type": "vcp", "plate": {**PLATE_OK, "friction_faces": 3}}, "friction_faces"),
    ],
)
def test_other_configs_reject_bad_values_naming_the_key(data, key):
    with pytest.raises(ValidationError) as exc:
        validate(data)
    assert any(key in err["loc"] for err in exc.value.errors())


def test_unknown_type_lists_the_valid_types(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text("type: torsen\n")
    with pytest.raises(ConfigError) as exc:
        load(path, DiffConfig)
    for name in ("open", "locked", "plate", "viscous", "vcp", "active"):
        assert name in str(exc.value)


def test_describe_lists_derived_si_values():
    cfg = cfg_of("plate")
    rows = {n: (v, u) for n, v, u in cfg.describe()}
    p = cfg.params()
    g_d, g_c = p.gradients()
    assert rows["grad_r_drive"] == (pytest.approx(f_(g_d)), "1")
    assert rows["grad_r_coast"] == (pytest.approx(f_(g_c)), "1")
    assert rows["ramp_angle_drive"] == (pytest.approx(math.radians(30)), "rad")
    assert rows["T_pp"] == (150.0, "Nm") and rows["T_np_drive"] == (50.0, "Nm")
    assert rows["grad_pp"] == (0.05, "1")
    assert rows["t_p1_drive"][0] < rows["t_p2_drive"][0]
    geo = validate({**PLATE_OK, "pinion_mate_geometry": {}})
    rows = {n: v for n, v, _ in geo.describe()}
    assert rows["grad_pp"] == pytest.approx(geo.pinion_mate_geometry.gradient())


def test_vcp_sections_may_be_files(tmp_path):
    # the loader embeds plate.yaml / vc.yaml (which carry their own type keys)
    path = tmp_path / "vcp.yaml"
    path.write_text(f"type: vcp\nplate: {DIFFS / 'plate.yaml'}\nviscous: {DIFFS / 'vc.yaml'}\n")
    cfg = load(path, DiffConfig)
    inline = cfg_of("vcp")
    assert cfg.plate_params() == inline.plate_params()
    assert cfg.viscous_params() == inline.viscous_params()


# ---------------------------------------------------------------------------------------------
# Maps
# ---------------------------------------------------------------------------------------------
def test_diff_map_arrays_and_plot(tmp_path):
    cfg = cfg_of("vcp")
    dm = compute_diff_map(cfg, T_in=np.linspace(-1000, 1000, 21), dw=np.array([0.0, 40 * RPM]))
    arrays = dm.arrays()
    assert arrays["T_lock"][0].shape == (21, 2) and arrays["T_lock"][2] == ("T_in", "dw")
    assert all(units == "Nm" for name, (_, units, _) in arrays.items() if name.startswith("T_"))
    np.testing.assert_allclose(dm.T_lock, np.abs(dm.T_bias))
    assert np.all(dm.T_lock[:, 0] == 0.0)  # no slip, no bias from the slip law
    # the 40 rpm column equals the drive/coast curves of Fig 3.2
    i_drive = np.searchsorted(dm.T_in_curve, 1000.0)
    assert dm.T_lock[-1, 1] == pytest.approx(dm.T_lock_drive[i_drive])
    assert dm.T_lock[0, 1] == pytest.approx(dm.T_lock_coast[i_drive])
    attrs = dm.attrs()
    assert attrs["kind"] == "vcp" and attrs["t_p1_drive"] < attrs["t_p2_drive"]
    png = save_figure(make_diff_map_figure(dm), tmp_path / "map.png", **SAVEFIG)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    act = compute_diff_map(cfg_of("active"), T_in=np.array([0.0]), dw=np.array([40 * RPM]))
    assert act.attrs()["pressure"] == pytest.approx(200e5)
