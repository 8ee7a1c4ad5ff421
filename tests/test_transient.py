"""Tests of the Chapter 7 transient model (Eq 7.1-7.8, 7.15-7.16, 7.19-7.20)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp.config import load_car, load_diff
from lsd_ocp.models.differential import build_differential
from lsd_ocp.models.loads import load_params, normal_loads
from lsd_ocp.models.transient import (
    TRANSIENT_OUTPUTS,
    build_transient_vehicle,
    torque_split,
    wheel_torques,
)
from lsd_ocp.models.tyre import build_tyre_function
from lsd_ocp.models.vehicle import build_vehicle, chassis_params

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def car():
    return load_car(CONFIGS / "rwd_touring_car.yaml")


@pytest.fixture(scope="module")
def tyre(car):
    return build_tyre_function(car.tyre)


@pytest.fixture(scope="module")
def tm(car, tyre):
    return build_transient_vehicle(car, tyre)


def _call(tm, x, u, kap=0.0, friction=1.0) -> dict:
    res = tm.function(x=ca.DM(x), u=ca.DM(u), kappa_track=kap, friction=friction)
    return {k: np.array(v, dtype=float).ravel() for k, v in res.items()}


def _solve(residual, z0) -> np.ndarray:
    z = ca.SX.sym("z", len(z0))
    g = ca.Function("g", [z], [residual(z)])
    rf = ca.rootfinder("rf", "newton", g, {"abstol": 1e-10, "max_iter": 100})
    sol = np.array(rf(ca.DM(z0)), dtype=float).ravel()
    assert np.max(np.abs(np.array(g(sol), dtype=float))) < 1e-6
    return sol


def _random_state(car):
    cp = chassis_params(car)
    U = RNG.uniform(15.0, 50.0)
    r = RNG.uniform(-0.4, 0.4)
    Un = np.array([U + r * cp.t_f / 2, U - r * cp.t_f / 2, U + r * cp.t_r / 2,
                   U - r * cp.t_r / 2])
    om = Un / np.array(cp.radii) * (1 + RNG.uniform(-0.08, 0.08, 4))
    Fz = car.vehicle.mass * 9.81 / 4 * (1 + RNG.uniform(-0.4, 0.4, 4))
    x = [U, RNG.uniform(-1, 1), r, *om, *Fz, RNG.uniform(0, 200), RNG.uniform(-4, 4),
         RNG.uniform(-0.3, 0.3)]
    u = [RNG.uniform(-0.08, 0.08), RNG.uniform(-4000, 3000), RNG.uniform(-800, 800)]
    return x, u, RNG.uniform(-0.04, 0.04)


def _steady_turn_ch7(tm, U, delta):
    """Trim: xdot[0:11] = 0 at speed U, steer delta, T_bias = 0. Unknowns V, r, gamma, w, Fz."""
    cp = chassis_params(tm.car)

    def res(z):
        x = ca.vertcat(U, z[0], z[1], z[3:7], z[7:11], 0.0, 0.0, 0.0)
        out = tm.function(x=x, u=ca.vertcat(delta, z[2], 0.0), kappa_track=0.0, friction=1.0)
        return out["xdot"][0:11]

    fz = tm.car.vehicle.mass * 9.80665 / 4
    z0 = [0.0, 0.2, 300.0, *([U / cp.R_f] * 4), *([fz] * 4)]
    return _solve(res, z0)


def test_layout_and_names(tm):
    f = tm.function
    assert f.name() == "vehicle_ch7"
    assert f.name_in() == ["x", "u", "kappa_track", "friction"]
    assert f.name_out() == list(TRANSIENT_OUTPUTS)
    assert tm.n_x == 14 and tm.n_u == 3
    assert tm.k_brake == pytest.approx(1 - tm.car.brakes.front_bias)  # Sec 7.1.1, k_p = 1 - B_f
    assert not f.has_free()


def test_steady_state_loads_are_equilibrium_and_match_7dof(car, tyre):
    """At a steady turn Fz = Fz_ss (Eq 7.1), and the trim equals the 7-DOF model's (open diff).

    The 7-DOF model drives the rear axle only; the Chapter 7 model's smooth drive/brake split
    (EPS_GAMMA) blends in the brake split below ~EPS_GAMMA of torque, so the comparison uses a
    sharp switch (1e-3 Nm) to compare the equations themselves."""
    tm = build_transient_vehicle(car, tyre, eps_gamma=1e-3)
    U, delta = 20.0, 0.03
    z = _steady_turn_ch7(tm, U, delta)
    x = [U, z[0], z[1], *z[3:7], *z[7:11], 0.0, 0.0, 0.0]
    out = _call(tm, x, [delta, z[2], 0.0])
    np.testing.assert_allclose(out["Fz_ss"], z[7:11], rtol=1e-9)
    assert z[7:11].sum() == pytest.approx(car.vehicle.mass * 9.80665, rel=1e-5)
    # the loads are Eq 4.8-4.11 at the tyre-force accelerations
    p = load_params(car)
    ref = [float(v) for v in normal_loads(out["ax"][0], out["ay"][0], U, p)]
    np.testing.assert_allclose(z[7:11], ref, rtol=1e-9)

    # 7-DOF model with an open diff at the same speed and steer: same steady state
    vm = build_vehicle(car, tyre, build_differential(load_diff(CONFIGS / "diffs" / "open.yaml"),
                                                     dynamic=False))

    def res(zz):
        x7 = ca.vertcat(U, zz[0], zz[1], zz[3:7])
        o = vm.function(x=x7, u=ca.vertcat(delta, zz[2], 0.0), a_lt=zz[7:9], friction=1.0)
        return ca.vertcat(o["xdot"][:7], zz[7:9] - ca.vertcat(o["ax"], o["ay"]))

    z7 = _solve(res, [z[0], z[1], 0.1, *z[3:7], out["ax"][0], out["ay"][0]])
    np.testing.assert_allclose(z7[[0, 1, 3, 4, 5, 6]], z[[0, 1, 3, 4, 5, 6]], rtol=1e-7,
                               atol=1e-9)
    o7 = _call_7(vm, [U, z7[0], z7[1], *z7[3:7]], [delta, z7[2], 0.0], z7[7:9])
    np.testing.assert_allclose(o7["Fz"], z[7:11], rtol=1e-7)
    # gamma_t equals the engine torque through the ratio at the 7-DOF trim
    assert z[2] == pytest.approx(o7["T_e"][0] * o7["G_r"][0], rel=1e-6)


def _call_7(vm, x, u, a_lt):
    res = vm.function(x=ca.DM(x), u=ca.DM(u), a_lt=ca.DM(a_lt), friction=1.0)
    return {k: np.array(v, dtype=float).ravel() for k, v in res.items()}


def test_load_lag_first_order_response(car, tyre):
    """Eq 7.1: a load perturbation decays towards Fz_ss with time constant tau_z."""
    U, delta = 20.0, 0.03
    ratios = []
    for tau in (0.05, 0.2):
        lim = car.limits.model_copy(update={"load_lag": tau})
        tm = build_transient_vehicle(car.model_copy(update={"limits": lim}), tyre)
        z = _steady_turn_ch7(tm, U, delta)
        x = ca.SX.sym("x", 14)
        ode = {"x": x, "ode": tm.function(x=x, u=ca.DM([delta, z[2], 0.0]), kappa_track=0.0,
                                          friction=1.0)["xdot"]}
        x0 = np.array([U, z[0], z[1], *z[3:7], *z[7:11], 0.0, 0.0, 0.0])
        dF = np.array([200.0, -200.0, 150.0, -150.0])
        x0[7:11] += dF
        integ = ca.integrator("I", "cvodes", ode, 0.0, tau, {"abstol": 1e-10, "reltol": 1e-10})
        xt = np.array(integ(x0=x0)["xf"]).ravel()
        ss = _call(tm, xt, [delta, z[2], 0.0])["Fz_ss"]
        ratios.append(np.linalg.norm(xt[7:11] - ss) / np.linalg.norm(dF))
    # after one time constant the gap has fallen to about exp(-1) for either tau_z
    for q in ratios:
        assert 0.25 < q < 0.5
    assert ratios[0] == pytest.approx(ratios[1], abs=0.1)


def test_curvilinear_straight_and_circle(tm):
    """Eq 7.4-7.6: on a straight ds/dt = U; on a circle at r = U / (R - n), psi_dot = 0."""
    om = [100.0] * 4
    Fz = [2900.0] * 4
    out = _call(tm, [30.0, 0.4, 0.0, *om, *Fz, 10.0, 1.2, 0.0], [0.0, 0.0, 0.0], kap=0.0)
    assert out["xdot"][11] == pytest.approx(30.0, rel=1e-14)
    assert out["xdot"][12] == pytest.approx(0.4, rel=1e-14)  # n_dot = V at psi = 0
    assert out["Sf"][0] == pytest.approx(1 / 30.0, rel=1e-14)
    for R, n in [(50.0, 0.0), (50.0, 2.0), (-80.0, -3.0)]:  # right, right (inside), left turn
        U = 25.0
        r = U / (R - n)  # yaw rate of a circle of radius R - n about the same centre
        out = _call(tm, [U, 0.0, r, *om, *Fz, 0.0, n, 0.0], [0.0, 0.0, 0.0], kap=1.0 / R)
        assert out["xdot"][13] == pytest.approx(0.0, abs=1e-12)  # psi_dot = 0
        assert out["xdot"][12] == pytest.approx(0.0, abs=1e-12)  # n_dot = 0
        assert out["xdot"][11] == pytest.approx(U * R / (R - n), rel=1e-12)  # centreline speed


def test_distance_domain_scaling(tm, car):
    """Eq 7.19-7.20: Sf * ds/dt = 1, ds/ds = 1 and dxds = xdot * Sf."""
    for _ in range(10):
        x, u, kap = _random_state(car)
        out = _call(tm, x, u, kap)
        assert out["Sf"][0] * out["xdot"][11] == pytest.approx(1.0, rel=1e-14)
        assert out["dxds"][11] == pytest.approx(1.0, rel=1e-14)
        np.testing.assert_allclose(out["dxds"], out["xdot"] * out["Sf"][0], rtol=1e-14)
        expected = (1 - x[12] * kap) / (x[0] * np.cos(x[13]) - x[1] * np.sin(x[13]))
        assert out["Sf"][0] == pytest.approx(expected, rel=1e-12)


def test_track_edges(tm, car):
    """Eq 7.15-7.16: axle-centre offsets n + a sin(psi) and n - b sin(psi)."""
    x, u, kap = _random_state(car)
    x[12], x[13] = 1.5, 0.2
    out = _call(tm, x, u, kap)
    assert out["n_front"][0] == pytest.approx(1.5 + car.vehicle.a * np.sin(0.2), rel=1e-14)
    assert out["n_rear"][0] == pytest.approx(1.5 - car.vehicle.b * np.sin(0.2), rel=1e-14)


def test_wheel_torques_split_power_and_yaw_moment(tm, car):
    """Eq 7.2-7.3 (T_bias = T3 - T4 = 2 T_lock), Eq 7.12 power, Eq 6.7 N_diff."""
    cp = chassis_params(car)
    x, _, kap = _random_state(car)
    kb = 1 - car.brakes.front_bias
    for gamma, k in [(3000.0, 1.0), (-4000.0, kb)]:
        out = _call(tm, x, [0.0, gamma, 400.0], kap)
        T = out["T_wheel"]
        assert T[2] + T[3] == pytest.approx(k * gamma, rel=1e-9)
        assert T[0] + T[1] == pytest.approx((1 - k) * gamma, rel=1e-6, abs=1e-6)
        assert T[2] - T[3] == pytest.approx(400.0, rel=1e-12)
        assert out["N_diff"][0] == pytest.approx(400.0 * cp.t_r / (2 * cp.R_r), rel=1e-12)
        om = x[3:7]
        power = gamma / 2 * (k * (om[2] + om[3]) + (1 - k) * (om[0] + om[1]))
        assert out["power"][0] == pytest.approx(power, rel=1e-6)
        # J_w omega_dot = T - Fx R (Eq 4.25-4.26, 4.32-4.33 without a brake model)
        np.testing.assert_allclose(cp.J_w * out["xdot"][3:7],
                                   T - out["Fx"] * np.array(cp.radii), rtol=1e-10, atol=1e-8)
    # RWD on drive: Eq 7.12 as printed
    out = _call(tm, x, [0.0, 2000.0, 0.0], kap)
    assert out["power"][0] == pytest.approx(2000.0 / 2 * (x[5] + x[6]), rel=1e-9)


def test_torque_split_smooth_approaches_exact():
    kd, kb = 1.0, 0.35
    for g in (-2000.0, -50.0, 50.0, 2000.0):
        exact = kd if g > 0 else kb
        errs = [abs(float(torque_split(g, kd, kb, eps)) - exact) for eps in (10.0, 1.0)]
        assert errs[1] <= errs[0]
        assert errs[1] < 1e-12
    T = [float(t) for t in wheel_torques(1000.0, 200.0, 1.0)]
    assert T == [0.0, 0.0, 600.0, 400.0]
    T = [float(t) for t in wheel_torques(1000.0, 200.0, 0.0, layout="fwd")]
    assert T == [600.0, 400.0, 0.0, 0.0]


def test_mirror_symmetry(tm, car):
    """Mirroring (V, r, delta, T_bias, n, psi, kappa, left<->right) mirrors the derivatives."""
    for _ in range(5):
        x, u, kap = _random_state(car)
        sw = [0, 1, 2, 4, 3, 6, 5, 8, 7, 10, 9, 11, 12, 13]
        xm = np.array(x)[sw]
        xm[[1, 2, 12, 13]] *= -1
        um = [-u[0], u[1], -u[2]]
        xd = _call(tm, x, u, kap)["xdot"]
        xdm = _call(tm, xm, um, -kap)["xdot"][sw]
        xdm[[1, 2, 12, 13]] *= -1
        np.testing.assert_allclose(xdm, xd, rtol=1e-9, atol=1e-7)


def _fd_check(f, z0, scale):
    z = ca.SX.sym("z", len(z0))
    J = np.array(ca.Function("J", [z], [ca.jacobian(f(z), z)])(z0), dtype=float)
    Jfd = np.zeros_like(J)
    for j in range(len(z0)):
        h = 1e-6 * scale[j]
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        Jfd[:, j] = (np.array(f(ca.DM(zp))).ravel() - np.array(f(ca.DM(zm))).ravel()) / (2 * h)
    tol = 1e-5 * (np.abs(J) + np.abs(J).max(axis=1, keepdims=True) * 1e-3) + 1e-7
    assert np.all(np.abs(J - Jfd) <= tol)


def test_jacobians_match_finite_differences(tm, car):
    for _ in range(3):
        x, u, kap = _random_state(car)
        x0, u0 = np.array(x), np.array(u)
        _fd_check(lambda xx, u0=u0, k=kap:
                  tm.function(x=xx, u=u0, kappa_track=k, friction=1)["xdot"], x0, tm.x_scale)
        _fd_check(lambda uu, x0=x0, k=kap:
                  tm.function(x=x0, u=uu, kappa_track=k, friction=1)["xdot"], u0, tm.u_scale)


def test_sx_and_mx_agree(tm, car, tyre):
    tm_mx = build_transient_vehicle(car, tyre, symbolic="MX")
    assert tm_mx.function.is_a("MXFunction")
    for _ in range(5):
        x, u, kap = _random_state(car)
        o1, o2 = _call(tm, x, u, kap, 0.85), _call(tm_mx, x, u, kap, 0.85)
        for k in TRANSIENT_OUTPUTS:
            np.testing.assert_allclose(o2[k], o1[k], rtol=1e-12, atol=1e-9)
