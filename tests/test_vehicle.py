"""Tests of the 7-DOF vehicle model (thesis Chapter 4) and its powertrain and load pieces."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp.config import load_car, load_diff
from lsd_ocp.models import loads as ld
from lsd_ocp.models import powertrain as pw
from lsd_ocp.models.differential import build_differential
from lsd_ocp.models.tyre import build_tyre_function
from lsd_ocp.models.vehicle import (
    VEHICLE_OUTPUTS,
    build_vehicle,
    build_vehicle_from_config,
    chassis_params,
)

RNG = np.random.default_rng(20240607)


# --------------------------------------------------------------------------------------------
# fixtures and helpers
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def car():
    return load_car(CONFIGS / "rwd_touring_car.yaml")


@pytest.fixture(scope="module")
def tyre(car):
    return build_tyre_function(car.tyre)


def _diff_cfg(car, kind: str):
    """The car's plate differential, or the shipped open / locked configs."""
    if kind == "plate":
        return car.differential
    return load_diff(CONFIGS / "diffs" / f"{kind}.yaml")


@pytest.fixture(scope="module")
def models(car, tyre):
    """7-DOF models with an open, a locked and the shipped plate differential."""
    out = {}
    for kind in ("open", "locked", "plate"):
        diff = build_differential(_diff_cfg(car, kind), dynamic=False)
        out[kind] = build_vehicle(car, tyre, diff)
    out["input"] = build_vehicle(car, tyre, build_differential(_diff_cfg(car, "open"),
                                                               dynamic=False), bias="input")
    return out


def _call(vm, x, u, a_lt=(0.0, 0.0), friction=1.0) -> dict:
    res = vm.function(x=ca.DM(x), u=ca.DM(u), a_lt=ca.DM(a_lt), friction=friction)
    return {k: np.array(v, dtype=float).ravel() for k, v in res.items()}


def _solve(residual, z0) -> np.ndarray:
    """Newton solve of residual(z) = 0 with CasADi's rootfinder; asserts convergence."""
    z = ca.SX.sym("z", len(z0))
    g = ca.Function("g", [z], [residual(z)])
    rf = ca.rootfinder("rf", "newton", g, {"abstol": 1e-10, "max_iter": 100})
    sol = np.array(rf(ca.DM(z0)), dtype=float).ravel()
    assert np.max(np.abs(np.array(g(sol), dtype=float))) < 1e-6
    return sol


def _steady_turn(vm, U: float, delta: float, guess_r: float, bias_input: bool = False):
    """Trim a steady turn at speed U and steer delta: xdot = 0 (7 states) and a_lt = (ax, ay).

    Unknowns: V, r, throttle, omega1..4, a_lt (2) [+ T_bias with the constraint w3 = w4].
    """
    cp = chassis_params(vm.car)
    R = np.array(cp.radii)

    def res(z):
        V, r, thr = z[0], z[1], z[2]
        om = z[3:7]
        alt = z[7:9]
        x = ca.vertcat(U, V, r, om)
        u = ca.vertcat(delta, thr, 0.0) if not bias_input else ca.vertcat(delta, thr, 0.0, z[9])
        out = vm.function(x=x, u=u, a_lt=alt, friction=1.0)
        eqs = [out["xdot"][:7], alt - ca.vertcat(out["ax"], out["ay"])]
        if bias_input:
            eqs.append(om[2] - om[3])
        return ca.vertcat(*eqs)

    Un = np.array([U + guess_r * cp.t_f / 2, U - guess_r * cp.t_f / 2,
                   U + guess_r * cp.t_r / 2, U - guess_r * cp.t_r / 2])
    z0 = [0.0, guess_r, 0.1, *(Un / R), 0.0, U * guess_r]
    if bias_input:
        z0.append(0.0)
    return _solve(res, z0)


def _random_state(vm, n_diff_u: int = 0):
    cp = chassis_params(vm.car)
    U = RNG.uniform(15.0, 50.0)
    V = RNG.uniform(-1.0, 1.0)
    r = RNG.uniform(-0.4, 0.4)
    Un = np.array([U + r * cp.t_f / 2, U - r * cp.t_f / 2, U + r * cp.t_r / 2,
                   U - r * cp.t_r / 2])
    om = Un / np.array(cp.radii) * (1.0 + RNG.uniform(-0.08, 0.08, 4))
    x = [U, V, r, *om]
    u = [RNG.uniform(-0.08, 0.08), RNG.uniform(0.0, 1.0), RNG.uniform(0.0, 0.3)]
    a_lt = [RNG.uniform(-8.0, 8.0), RNG.uniform(-10.0, 10.0)]
    return x, u, a_lt


# --------------------------------------------------------------------------------------------
# chassis, trims and differential kinematics
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("U", [30.0, 55.0])
def test_straight_trim_drive_torque_balances_drag(car, models, U):
    """Constant speed, straight: sum T_drive / R = F_drag (Eq 4.1, 4.25-4.26, 4.46), a_x = 0."""
    vm = models["plate"]
    cp = chassis_params(car)
    R = np.array(cp.radii)

    def res(z):
        x = ca.vertcat(U, 0.0, 0.0, z[1:5])
        out = vm.function(x=x, u=ca.vertcat(0.0, z[0], 0.0), a_lt=ca.DM([0.0, 0.0]), friction=1.0)
        return ca.vertcat(out["xdot"][0], out["xdot"][3:7])

    z = _solve(res, [0.1, *(U / R)])
    out = _call(vm, [U, 0.0, 0.0, *z[1:5]], [0.0, z[0], 0.0])
    drag = 0.5 * car.aero.drag_coefficient * car.aero.air_density * car.aero.frontal_area * U**2
    assert out["F_drag"][0] == pytest.approx(drag, rel=1e-12)  # Eq 4.46
    assert 0.0 < z[0] < 1.0
    assert np.sum(out["T_drive"] / R) == pytest.approx(drag, rel=1e-8)
    assert abs(out["ax"][0]) < 1e-9
    # undriven front wheels roll freely; the driven rear wheels slip forward and share equally
    assert np.all(np.abs(out["kappa"][:2]) < 1e-9)
    assert np.all(out["kappa"][2:] > 0.0)
    assert out["T_drive"][2] == pytest.approx(out["T_drive"][3], rel=1e-9)
    # Eq 4.13 engine speed from the driven wheels, and Eq 4.14 gear at this speed
    assert out["omega_e"][0] == pytest.approx(out["G_r"][0] * (z[3] + z[4]) / 2, rel=1e-12)


def test_fwd_layout_drives_the_front_axle(tyre):
    """FWD car (Table D.1 layout): drive torque on wheels 1-2, rear wheels free."""
    car = load_car(CONFIGS / "fwd_touring_car.yaml")
    vm = build_vehicle(car, tyre, build_differential(car.differential, dynamic=False))
    assert vm.driven == (0, 1)
    cp = chassis_params(car)
    U = 30.0
    R = np.array(cp.radii)

    def res(z):
        out = vm.function(x=ca.vertcat(U, 0.0, 0.0, z[1:5]), u=ca.vertcat(0.0, z[0], 0.0),
                          a_lt=ca.DM([0.0, 0.0]), friction=1.0)
        return ca.vertcat(out["xdot"][0], out["xdot"][3:7])

    z = _solve(res, [0.1, *(U / R)])
    out = _call(vm, [U, 0.0, 0.0, *z[1:5]], [0.0, z[0], 0.0])
    assert np.all(out["T_drive"][2:] == 0.0)
    assert np.all(np.abs(out["kappa"][2:]) < 1e-9)
    assert np.sum(out["T_drive"] / R) == pytest.approx(out["F_drag"][0], rel=1e-8)


def test_open_diff_equal_torques_whatever_dw(models):
    """Open state, Eq 4.21: T_left = T_right = T_d / 2 and T_bias = 0 for any wheel speeds."""
    vm = models["open"]
    cp = chassis_params(vm.car)
    for _ in range(10):
        x, u, a_lt = _random_state(vm)
        x[6] = x[5] + RNG.uniform(-20.0, 20.0)  # arbitrary dw on the driven (rear) axle
        out = _call(vm, x, u, a_lt)
        assert out["T_bias"][0] == 0.0
        assert out["T_drive"][2] == pytest.approx(out["T_drive"][3], rel=1e-12)
        # wheel-speed difference equation (difference of Eq 4.25-4.26)
        d = out["xdot"][5] - out["xdot"][6]
        rhs = (-(out["Fx"][2] - out["Fx"][3]) * cp.R_r
               - (out["T_brake"][2] - out["T_brake"][3])) / cp.J_w
        assert d == pytest.approx(rhs, rel=1e-9, abs=1e-9)


def _wheel_trim(vm, x_chassis, u, a_lt):
    """Wheel speeds with omega_dot = 0 at a fixed chassis state and inputs (QSS wheel trim)."""
    def res(z):
        out = vm.function(x=ca.vertcat(*x_chassis, z), u=ca.DM(u), a_lt=ca.DM(a_lt), friction=1.0)
        return out["xdot"][3:7]

    cp = chassis_params(vm.car)
    U, _, r = x_chassis
    z0 = np.array([U + r * cp.t_f / 2, U - r * cp.t_f / 2, U + r * cp.t_r / 2,
                   U - r * cp.t_r / 2]) / np.array(cp.radii) * np.array([1, 1, 1.01, 1.01])
    return _solve(res, z0)


def test_open_diff_free_rolling_in_turn(models):
    """Open diff, no drive torque: every wheel rolls freely, omega3/omega4 = U3/U4 (Eq 4.39)."""
    vm = models["open"]
    cp = chassis_params(vm.car)
    U, V, r = 20.0, -0.3, 0.4
    om = _wheel_trim(vm, [U, V, r], [0.0, 0.0, 0.0], [0.0, U * r])
    U3, U4 = U + r * cp.t_r / 2, U - r * cp.t_r / 2
    assert om[2] / om[3] == pytest.approx(U3 / U4, rel=1e-9)
    assert om[2] - om[3] == pytest.approx(r * cp.t_r / cp.R_r, rel=1e-9)  # far above 0.1 rad/s


def test_locked_diff_holds_the_axle_in_a_steady_turn(models):
    """Locked (stiff law) in a steady turn: |omega3 - omega4| << 0.1 rad/s (Sec 4.1.7)."""
    U, delta = 20.0, 0.03
    z_lock = _steady_turn(models["locked"], U, delta, guess_r=0.2)
    z_open = _steady_turn(models["open"], U, delta, guess_r=0.2)
    assert abs(z_lock[5] - z_lock[6]) < 0.01
    # the open axle turns at the kinematic speed difference of its free-rolling wheels
    cp = chassis_params(models["open"].car)
    assert z_open[5] - z_open[6] > 0.5 * z_open[1] * cp.t_r / cp.R_r > 0.1


def test_locked_stiff_law_agrees_with_exact_constraint(models):
    """Stiff locked law vs exact omega3 = omega4 with T_bias as an unknown (NUMERICS.md)."""
    U, delta = 20.0, 0.03
    z_stiff = _steady_turn(models["locked"], U, delta, guess_r=0.2)
    z_exact = _steady_turn(models["input"], U, delta, guess_r=0.2, bias_input=True)
    # V, r, throttle, omega1..4, ax, ay
    np.testing.assert_allclose(z_stiff[:9], z_exact[:9], rtol=2e-3, atol=2e-4)
    # the stiff law's bias equals the exact constraint's reaction T_bias
    out = _call(models["locked"], [U, *z_stiff[:2], *z_stiff[3:7]], [delta, z_stiff[2], 0.0],
                z_stiff[7:9])
    assert out["T_bias"][0] == pytest.approx(z_exact[9], rel=2e-2, abs=2.0)


def test_diff_yaw_moment_sign_and_value(models):
    """Eq 6.7 N_diff = T_bias t_r / (2 R_r); inner-wheel spin in a right turn -> oversteer."""
    vm = models["plate"]
    cp = chassis_params(vm.car)
    U, r = 25.0, 0.4  # right turn
    x = [U, 0.0, r, U / cp.R_f, U / cp.R_f, U / cp.R_r - 0.5, U / cp.R_r + 0.5]  # inner faster
    out = _call(vm, x, [0.05, 0.5, 0.0], [0.0, U * r])
    assert out["T_bias"][0] > 0.0  # torque to the slower, outer (left) wheel
    assert out["N_diff"][0] == pytest.approx(out["T_bias"][0] * cp.t_r / (2 * cp.R_r), rel=1e-12)
    assert np.sign(out["N_diff"][0]) == np.sign(r)  # oversteer (Sec 6.2.1, region 2)
    assert out["Mz"][0] == pytest.approx(cp.I_zz * out["xdot"][2], rel=1e-12)


def test_yaw_moment_from_cross_products(models):
    """Eq 4.3 against r x F summed over the four contact points (front term: Fy1 - Fy2)."""
    vm = models["plate"]
    cp = chassis_params(vm.car)
    pos = np.array([[cp.a, -cp.t_f / 2], [cp.a, cp.t_f / 2], [-cp.b, -cp.t_r / 2],
                    [-cp.b, cp.t_r / 2]])
    for _ in range(5):
        x, u, a_lt = _random_state(vm)
        out = _call(vm, x, u, a_lt)
        d = [u[0], u[0], 0.0, 0.0]
        F = np.array([[out["Fx"][n] * np.cos(d[n]) - out["Fy"][n] * np.sin(d[n]),
                       out["Fx"][n] * np.sin(d[n]) + out["Fy"][n] * np.cos(d[n])]
                      for n in range(4)])
        Mz = np.sum(pos[:, 0] * F[:, 1] - pos[:, 1] * F[:, 0])  # z down: M = x Fy - y Fx
        assert out["Mz"][0] == pytest.approx(Mz, rel=1e-10, abs=1e-8)
        assert out["ax"][0] == pytest.approx((F[:, 0].sum() - out["F_drag"][0]) / cp.m, rel=1e-10)
        assert out["ay"][0] == pytest.approx(F[:, 1].sum() / cp.m, rel=1e-10, abs=1e-12)


def test_mirror_symmetry(models):
    """A left/right-symmetric car: mirroring (V, r, delta, ay, left<->right) mirrors xdot."""
    vm = models["plate"]
    for _ in range(5):
        x, u, a_lt = _random_state(vm)
        xm = [x[0], -x[1], -x[2], x[4], x[3], x[6], x[5]]
        um = [-u[0], u[1], u[2]]
        out = _call(vm, x, u, a_lt)
        outm = _call(vm, xm, um, [a_lt[0], -a_lt[1]])
        xd, xdm = out["xdot"], outm["xdot"]
        np.testing.assert_allclose([xdm[0], -xdm[1], -xdm[2], xdm[4], xdm[3], xdm[6], xdm[5]],
                                   xd, rtol=1e-9, atol=1e-7)
        assert outm["N_diff"][0] == pytest.approx(-out["N_diff"][0], rel=1e-9, abs=1e-9)


def test_bias_input_mode(car, tyre, models):
    """bias='input': T_bias is the fourth input and drives the wheel-difference equation."""
    vm = models["input"]
    assert vm.u_names == ("delta", "throttle", "brake", "T_bias")
    cp = chassis_params(car)
    x, u, a_lt = _random_state(vm)
    out0 = _call(vm, x, [*u, 0.0], a_lt)
    out1 = _call(vm, x, [*u, 300.0], a_lt)
    assert out1["T_bias"][0] == 300.0
    assert out1["T_drive"][2] - out1["T_drive"][3] == pytest.approx(300.0, rel=1e-12)
    # d(omega3_dot - omega4_dot)/dT_bias = 1 / J_w (difference of Eq 4.25-4.26)
    dd = (out1["xdot"][5] - out1["xdot"][6]) - (out0["xdot"][5] - out0["xdot"][6])
    assert dd == pytest.approx(300.0 / cp.J_w, rel=1e-9)
    with pytest.raises(ValueError, match="bias must be"):
        build_vehicle(car, tyre, vm.diff, bias="wrong")


# --------------------------------------------------------------------------------------------
# numerics: Jacobians, SX/MX, smooth vs exact
# --------------------------------------------------------------------------------------------
def _fd_check(f_xdot, z0: np.ndarray, scale: np.ndarray):
    z = ca.SX.sym("z", len(z0))
    J = np.array(ca.Function("J", [z], [ca.jacobian(f_xdot(z), z)])(z0), dtype=float)
    Jfd = np.zeros_like(J)
    for j in range(len(z0)):
        h = 1e-6 * scale[j]
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        Jfd[:, j] = (np.array(f_xdot(ca.DM(zp)), dtype=float).ravel()
                     - np.array(f_xdot(ca.DM(zm)), dtype=float).ravel()) / (2 * h)
    err = np.abs(J - Jfd)
    tol = 1e-5 * (np.abs(J) + np.abs(J).max(axis=1, keepdims=True) * 1e-3) + 1e-7
    assert np.all(err <= tol), np.max(err / tol)


@pytest.mark.parametrize("kind", ["plate", "locked", "open"])
def test_jacobians_match_finite_differences(models, kind):
    vm = models[kind]
    for _ in range(3):
        x, u, a_lt = _random_state(vm)
        x0, u0 = np.array(x), np.array(u)
        _fd_check(lambda xx, u0=u0, a=a_lt: vm.function(x=xx, u=u0, a_lt=a, friction=1.0)["xdot"],
                  x0, vm.x_scale)
        _fd_check(lambda uu, x0=x0, a=a_lt: vm.function(x=x0, u=uu, a_lt=a, friction=1.0)["xdot"],
                  u0, vm.u_scale)


def test_sx_and_mx_agree(car, tyre, models):
    vm_sx = models["plate"]
    vm_mx = build_vehicle(car, tyre, vm_sx.diff, symbolic="MX")
    assert vm_mx.function.is_a("MXFunction")
    xs, us, al = (ca.MX.sym("x", vm_sx.n_x), ca.MX.sym("u", vm_sx.n_u), ca.MX.sym("a", 2))
    xdot = vm_sx.function(x=xs, u=us, a_lt=al, friction=1.0)["xdot"]
    f_wrap = ca.Function("w", [xs, us, al], [xdot])
    for _ in range(5):
        x, u, a_lt = _random_state(vm_sx)
        o1 = _call(vm_sx, x, u, a_lt, friction=0.9)
        o2 = _call(vm_mx, x, u, a_lt, friction=0.9)
        for k in VEHICLE_OUTPUTS:
            np.testing.assert_allclose(o2[k], o1[k], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(np.array(f_wrap(x, u, a_lt)).ravel(),
                                   _call(vm_sx, x, u, a_lt)["xdot"], rtol=1e-12, atol=1e-9)


def test_friction_scale_scales_grip(models):
    """friction (λμ) < 1 lowers the saturated tyre force (road friction, Sec 7.3.1)."""
    vm = models["plate"]
    x = [30.0, 0.0, 0.0, 100.0, 100.0, 130.0, 130.0]  # rear wheels spinning hard
    f1 = _call(vm, x, [0.0, 1.0, 0.0], friction=1.0)["Fx"][2]
    f07 = _call(vm, x, [0.0, 1.0, 0.0], friction=0.7)["Fx"][2]
    assert 0.6 * f1 < f07 < 0.8 * f1


def test_plate_bias_slipping_and_sticking(car, tyre):
    """Smooth clutch law vs the exact lock/slip logic of Fig 4.6, as EPS_DW shrinks.

    Slipping (|dw| >> eps): T_bias -> -T_cap sign(dw).  Sticking (the bias needed to hold the
    axle is below the capacity): the trimmed |dw| shrinks in proportion to eps, and is reported
    as locked (|dw| < 0.1 rad/s, Sec 4.1.7).
    """
    from lsd_ocp.smooth import EPS_DW

    slip_err, stick_dw = [], []
    for eps in (EPS_DW, EPS_DW / 10):
        vm = build_vehicle(car, tyre, build_differential(car.differential, dynamic=False,
                                                         eps_dw=eps))
        # slipping: prescribed wheel speeds with dw = 0.1 rad/s, drive torque
        out = _call(vm, [25.0, 0.0, 0.3, 83.0, 83.0, 84.05, 83.95], [0.03, 0.6, 0.0], [1.0, 7.5])
        assert out["T_cap"][0] > 0
        slip_err.append(abs(out["T_bias"][0] + out["T_cap"][0]) / out["T_cap"][0])
        # sticking: wheel equilibrium in a gentle right turn under moderate drive
        om = _wheel_trim(vm, [20.0, 0.0, 0.2], [0.0, 0.3, 0.0], [2.0, 4.0])
        out = _call(vm, [20.0, 0.0, 0.2, *om], [0.0, 0.3, 0.0], [2.0, 4.0])
        assert abs(out["T_bias"][0]) < 0.5 * out["T_cap"][0]  # well inside the capacity
        stick_dw.append(abs(om[2] - om[3]))
    assert slip_err[0] == pytest.approx(1 - np.tanh(0.1 / EPS_DW), rel=1e-6)
    assert slip_err[1] < 1e-12
    assert stick_dw[0] < 0.1  # locked by the thesis threshold
    assert stick_dw[1] == pytest.approx(stick_dw[0] / 10, rel=0.05)
    # kinematically the free-rolling rear wheels would differ by r t_r / R_r
    cp = chassis_params(car)
    assert stick_dw[0] < 0.05 * 0.2 * cp.t_r / cp.R_r


# --------------------------------------------------------------------------------------------
# loads (Eq 4.4-4.11)
# --------------------------------------------------------------------------------------------
def test_static_and_transfer_loads(car):
    p = ld.load_params(car)
    f = ld.build_loads(car)
    m, g, l, h = p.m, p.g, p.l, p.h_g
    for ax, ay in [(0.0, 0.0), (3.0, 0.0), (-9.0, 4.0), (2.0, -11.0)]:
        Fz = np.array(f(ax, ay, 30.0)[1]).ravel()  # unfloored
        assert Fz.sum() == pytest.approx(m * g, rel=1e-12)  # sum Fz = m g
        # front-to-rear transfer m a_x h_g / l (Eq 4.5); pitch moment balance about the CG
        assert (Fz[2] + Fz[3]) - m * g * p.a / l == pytest.approx(m * ax * h / l, abs=1e-8)
        assert (Fz[0] + Fz[1]) * p.a - (Fz[2] + Fz[3]) * p.b == pytest.approx(-m * ax * h,
                                                                              abs=1e-7)
        # left-right per axle, Eq 4.6-4.7 (computed here from the Table D.2 numbers)
        dyf = m * ay / p.t_f * (p.b * p.h_rf / l + p.R_sf * (h - p.h_rc))
        dyr = m * ay / p.t_r * (p.a * p.h_rr / l + p.R_sr * (h - p.h_rc))
        assert Fz[0] - Fz[1] == pytest.approx(2 * dyf, abs=1e-8)
        assert Fz[2] - Fz[3] == pytest.approx(2 * dyr, abs=1e-8)
        # with the linear roll axis, the roll moments add up to m a_y h_g
        assert (Fz[0] - Fz[1]) * p.t_f / 2 + (Fz[2] - Fz[3]) * p.t_r / 2 == pytest.approx(
            m * ay * h, abs=1e-7)


def test_downforce_and_lift_floor(car):
    aero = car.aero.model_copy(update={"downforce_coefficient": 2.0,
                                       "downforce_balance_front": 0.4})
    car2 = car.model_copy(update={"aero": aero})
    p = ld.load_params(car2)
    f = ld.build_loads(car2)
    U = 40.0
    L = 0.5 * p.rho * 2.0 * p.A_f * U**2
    Fz = np.array(f(0.0, 0.0, U)[1]).ravel()
    assert Fz.sum() == pytest.approx(p.m * p.g + L, rel=1e-12)
    assert Fz[0] + Fz[1] - p.m * p.g * p.b / p.l == pytest.approx(0.4 * L, rel=1e-12)
    # wheel lift: the inner loads are floored near min_wheel_load; smooth -> exact as eps -> 0
    ax, ay = 0.0, 25.0
    exact = [float(v) for v in ld.normal_loads_exact(ax, ay, 0.0, p)]
    assert exact[1] == p.Fz_min and exact[3] == p.Fz_min
    errs = []
    for eps in (10.0, 1.0, 0.1):
        smooth = np.array([float(v) for v in ld.normal_loads(ax, ay, 0.0, p, eps)])
        assert np.all(smooth >= np.array(exact) - 1e-12)
        errs.append(np.max(smooth - np.array(exact)))
    assert errs[0] <= 10.0 / 2 + 1e-9
    # away from the lift point the smooth maximum errs by eps^2 / (4 |Fz - Fz_min|)
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] == pytest.approx(errs[1] / 100, rel=1e-3)


# --------------------------------------------------------------------------------------------
# powertrain (Eq 4.12-4.20, 3.1-3.4)
# --------------------------------------------------------------------------------------------
def test_torque_spline_matches_table_and_is_c2(car):
    pt = pw.powertrain_params(car)
    w = ca.SX.sym("w")
    T = pt.curve(w)
    fT = ca.Function("T", [w], [T, ca.gradient(T, w), ca.hessian(T, w)[0]])
    knots = np.array(pt.curve.knots)
    vals = np.array([float(fT(k)[0]) for k in knots])
    np.testing.assert_allclose(vals, car.drivetrain.engine.torque_curve.torque, atol=1e-9)
    grid = np.linspace(knots[0], knots[-1], 57)
    np.testing.assert_allclose([float(fT(g)[0]) for g in grid], pt.curve.exact(grid), atol=1e-9)
    for k in knots[1:-1]:  # value, slope and curvature continuous across interior knots
        lo, hi = fT(k - 1e-7), fT(k + 1e-7)
        for a, b in zip(lo, hi, strict=True):
            assert float(a) == pytest.approx(float(b), rel=1e-5, abs=1e-6)


def test_engine_torque_clamp_and_throttle(car):
    pt = pw.powertrain_params(car)
    t_hi = float(pt.curve(pt.omega_hi))
    t_mid = float(pt.curve(500.0))
    # inside the range the smooth clamp shifts the speed by ~eps^2 / (4 d) (< 0.1 rad/s here)
    assert float(pw.engine_torque(0.5, 500.0, pt.curve, pt.omega_lo, pt.omega_hi)) == (
        pytest.approx(0.5 * t_mid, rel=1e-4))
    # beyond the rev limit the torque is held at the table's end value (smooth clamp); the
    # clamp error of smooth_min at distance d from the bound is about eps^2 / (4 d)
    slope = abs(t_hi - float(pt.curve(pt.omega_hi - 1.0)))
    devs = []
    for eps in (10.0, 1.0):
        over = float(pw.engine_torque(1.0, pt.omega_hi + 200.0, pt.curve, pt.omega_lo,
                                      pt.omega_hi, eps))
        devs.append(abs(over - t_hi))
        assert devs[-1] <= 2 * slope * eps**2 / (4 * 200.0) + 1e-9
    assert devs[1] < devs[0]
    assert float(pw.engine_torque(0.0, 600.0, pt.curve, pt.omega_lo, pt.omega_hi)) == 0.0


def test_gear_ratio_smooth_approaches_exact(car):
    gb = car.drivetrain.gearbox
    U = np.linspace(5.0, 65.0, 601)
    far = np.min(np.abs(U[:, None] - np.array(gb.shift_speeds)[None, :]), axis=1) > 1.0
    exact = pw.gear_ratio_exact(U, gb.ratios, gb.shift_speeds)
    err = []
    for k in (10.0, 100.0):
        sm = np.array([float(pw.gear_ratio(u, gb.ratios, gb.shift_speeds, k)) for u in U])
        err.append(np.max(np.abs(sm - exact)[far]))
    assert err[1] < err[0] / 50  # the step error decays like 1 / (k d)^2
    assert exact[0] == gb.ratios[0] and exact[-1] == gb.ratios[-1]
    # mid-way through a shift the ratio is the mean of the two gears (Eq 4.14)
    mid = float(pw.gear_ratio(gb.shift_speeds[0], gb.ratios, gb.shift_speeds, gb.shift_gain))
    assert mid == pytest.approx((gb.ratios[0] + gb.ratios[1]) / 2, abs=1e-3)


def test_brakes_balance_and_direction(car):
    """Eq 4.15-4.17: total = brake T_bmax, front share B_f, each opposing its wheel."""
    bf, tmax = car.brakes.front_bias, car.brakes.max_torque
    tb = np.array([float(v) for v in pw.brake_torques(0.6, [100.0] * 4, tmax, bf)])
    assert tb.sum() == pytest.approx(0.6 * tmax, rel=1e-12)
    assert tb[0] + tb[1] == pytest.approx(bf * 0.6 * tmax, rel=1e-12)
    assert tb[0] == tb[1] and tb[2] == tb[3]
    om = np.array([50.0, -50.0, 0.2, -0.02])
    for eps in (0.5, 0.005):
        sm = np.array([float(v) for v in pw.brake_torques(0.6, om, tmax, bf, eps)])
        ex = pw.brake_torques_exact(0.6, om, tmax, bf)
        assert np.all(np.sign(sm) == np.sign(ex))
    assert np.max(np.abs(sm - ex)) < 1e-2 * tmax


def test_driven_axle_closed_form_solves_coupled_equations():
    """The closed-form solve satisfies Eq 4.20 + 4.25-4.26 and equals Eq 4.29-4.30."""
    T_e, G, Tb, FL, FR, bL, bR = 250.0, 7.6, 180.0, 2100.0, 1500.0, 30.0, 10.0
    R, Jw, Je = 0.3, 1.75, 0.05
    wl, wr, TL, TR, Td = pw.driven_axle_accelerations(T_e, G, Tb, FL, FR, bL, bR, R, Jw, Je)
    assert Td == pytest.approx(T_e * G - Je * G**2 * (wl + wr) / 2, rel=1e-12)  # Eq 4.20
    assert Jw * wl == pytest.approx(TL - FL * R - bL, rel=1e-12)  # Eq 4.25
    assert Jw * wr == pytest.approx(TR - FR * R - bR, rel=1e-12)  # Eq 4.26
    assert TL - TR == pytest.approx(Tb, rel=1e-12)
    # thesis Eq 4.29-4.30 with Delta T = -T_bias / 2 (Eq 4.22-4.23)
    dT = -Tb / 2
    k = Je * G**2 / 4
    a1 = 0.5 * T_e * G - dT - FL * R - bL
    a2 = 0.5 * T_e * G + dT - FR * R - bR
    den = Jw**2 + 0.5 * Jw * Je * G**2
    assert wl == pytest.approx((a1 * (Jw + k) - k * a2) / den, rel=1e-12)
    assert wr == pytest.approx((a2 * (Jw + k) - k * a1) / den, rel=1e-12)
    # locked axle (Eq 4.31): with equal accelerations the sum equation is the axle equation
    wl0, wr0, *_ = pw.driven_axle_accelerations(T_e, G, 0.0, FL, FL, bL, bL, R, Jw, Je)
    assert wl0 == wr0
    assert wl0 == pytest.approx((T_e * G - 2 * FL * R - 2 * bL) / (2 * Jw + Je * G**2), rel=1e-12)


def test_diff_input_torque_drive_and_coast(models):
    """Sec 3.1: T_in = T_e G_r on drive (Eq 3.2), -(T_b3 + T_b4) on coast (Eq 3.4)."""
    vm = models["plate"]
    x = [30.0, 0.0, 0.0, 100.0, 100.0, 100.0, 100.0]
    drive = _call(vm, x, [0.0, 0.7, 0.0])
    assert drive["T_in"][0] == pytest.approx(drive["T_e"][0] * drive["G_r"][0], rel=1e-12)
    coast = _call(vm, x, [0.0, 0.0, 0.5])
    assert coast["T_e"][0] == 0.0
    assert coast["T_in"][0] == pytest.approx(-(coast["T_brake"][2] + coast["T_brake"][3]),
                                             rel=1e-12)
    assert coast["T_in"][0] == pytest.approx(
        -0.5 * vm.car.brakes.max_torque * (1 - vm.car.brakes.front_bias), rel=1e-9)


def test_build_from_config_and_layout(car, tyre):
    vm = build_vehicle_from_config(car)
    assert vm.function.name() == "vehicle"
    assert vm.function.name_in() == ["x", "u", "a_lt", "friction"]
    assert vm.function.name_out() == list(VEHICLE_OUTPUTS)
    assert vm.n_x == 7 + vm.diff.n_x and vm.n_u == 3 + vm.diff.n_u
    assert len(vm.x_scale) == vm.n_x and len(vm.u_scale) == vm.n_u
    assert not vm.function.has_free()
    # dynamic plate: the lag state is appended to x and its derivative is the diff's own
    vd = build_vehicle_from_config(car, dynamic_diff=True)
    assert vd.n_x == 8 and vd.x_names[-1] == "diff_T_cap_lag"
    x = [30.0, 0.1, 0.1, 100.0, 99.0, 101.0, 100.2, 400.0]
    out = _call(vd, x, [0.02, 0.5, 0.0], [1.0, 3.0])
    ref = vd.diff.function(T_in=out["T_in"][0], dw=x[5] - x[6], x=x[7], u=ca.DM(0, 1))
    assert out["xdot"][7] == pytest.approx(float(ref["xdot"]), rel=1e-12)
    assert out["T_cap"][0] == 400.0  # the lagged capacity is the state
    # active diff: the clutch pressure is a model input, scaled by its bound
    va = build_vehicle(car, tyre, build_differential(
        load_diff(CONFIGS / "diffs" / "active.yaml"), dynamic=False))
    assert va.u_names == ("delta", "throttle", "brake", "diff_p_clutch")
    assert va.u_scale[3] == pytest.approx(float(np.max(np.abs(va.diff.u_ub))))
    with pytest.raises(ValueError, match="quasi-static passive"):
        build_vehicle(car, tyre, va.diff, bias="input")
