"""Linearisation at trimmed QSS points (thesis Sec 6.3, App. E) and its metrics.

Runtime: about 3 s (one small envelope, a handful of trimmed points).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp.api.car import Car
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.linear import (
    build_linearisation,
    dominant_eig,
    freq_response,
    linearise_points,
    understeer_angle,
    yaw_bandwidth,
)


@pytest.fixture(scope="module")
def open_car():
    """The RWD car with an open diff and a negligible engine inertia: the case in which the
    model's wheel torques do not react to the states, as App. E assumes (T3, T4 as inputs)."""
    car = Car.load(CONFIGS / "rwd_touring_car.yaml", diff=CONFIGS / "diffs" / "open.yaml").config
    eng = car.drivetrain.engine.model_copy(update={"inertia": 1e-9})
    dt = car.drivetrain.model_copy(update={"engine": eng})
    car = car.model_copy(update={"drivetrain": dt})
    vm, tyre = build_models(car)
    return car, vm, tyre, FeasibilitySolver(vm, tyre)


def _appendix_e(car, x, u, kappa, alpha, Fz, tyre):
    """Appendix E's closed-form A_j (6 x 6) and steer column of B_j, Eq E.13-E.25.

    Cornering and slip stiffnesses C_alpha, C_kappa are the tyre's partial derivatives at the
    trimmed (kappa, alpha, Fz).  Eq E.22 is used as a - A9/(2 A8^2): differentiating
    alpha_1 = delta - (V + a r)/(U + t_f r/2) gives a minus sign; the thesis' plus is a typo (its
    own A_j5 for the right wheel, where U_2 = U - t_f r / 2, carries the plus).
    """
    ch = car.vehicle
    m, Izz, a, b = ch.mass, ch.yaw_inertia, ch.a, ch.b
    tf, tr, Rf, Rr, Jw = ch.track_front, ch.track_rear, ch.rolling_radius_front, \
        ch.rolling_radius_rear, ch.wheel_inertia
    U0, V0, r0 = x[0], x[1], x[2]
    w = x[3:7]
    ks, al, fz = (ca.SX.sym(n) for n in ("k", "a", "fz"))
    o = tyre(kappa=ks, alpha=al, Fz=fz, friction=1.0)
    d = ca.Function("d", [ks, al, fz], [ca.jacobian(o["Fx"], ks), ca.jacobian(o["Fy"], al)])
    Ck, Ca = np.zeros(4), np.zeros(4)
    for n in range(4):
        ck, cy = d(kappa[n], alpha[n], Fz[n])
        Ck[n], Ca[n] = float(ck), float(cy)
    A1 = U0 - tr * r0 / 2  # E.17
    A2 = U0 + tr * r0 / 2  # E.18
    A3 = Ca[3] * tr * (V0 - b * r0)  # E.19
    A4 = Ca[2] * tr * (V0 - b * r0)  # E.20
    A7 = U0 - tf * r0 / 2  # E.23
    A8 = U0 + tf * r0 / 2  # E.24
    A9 = tf * (V0 + a * r0)  # E.25
    A5 = Ca[1] * (a / A7 + A9 / (2 * A7**2))  # E.21
    A6 = Ca[0] * (a / A8 - A9 / (2 * A8**2))  # E.22 (sign, see docstring)
    a11 = -(Ca[0] / A8 + Ca[1] / A7 + Ca[2] / A2 + Ca[3] / A1) / m  # E.13
    a12 = (Ca[2] * b / (m * A2) - (A6 + A5) / m + Ca[3] * b / (m * A1)
           + A4 / (2 * m * A2**2) - A3 / (2 * m * A1**2) - U0)  # E.14
    a21 = (b * (Ca[2] / A2 + Ca[3] / A1) - a * (Ca[0] / A8 + Ca[1] / A7)) / Izz  # E.15
    a22 = (-a * (A6 + A5) / Izz
           - b * (Ca[2] * b / A2 + Ca[3] * b / A1 + A4 / (2 * A2**2) - A3 / (2 * A1**2)) / Izz
           - (Ck[0] * Rf * w[0] * tf**2 / (2 * A8**2)
              + Ck[1] * Rf * w[1] * tf**2 / (2 * A7**2)) / (2 * Izz)
           - (Ck[2] * Rr * w[2] * tr**2 / (2 * A2**2)
              + Ck[3] * Rr * w[3] * tr**2 / (2 * A1**2)) / (2 * Izz))  # E.16
    A = np.zeros((6, 6))
    A[0, :2] = a11, a12
    A[1, :2] = a21, a22
    A[1, 2:] = (Ck[0] * Rf * tf / (2 * Izz * A8), -Ck[1] * Rf * tf / (2 * Izz * A7),
                Ck[2] * Rr * tr / (2 * Izz * A2), -Ck[3] * Rr * tr / (2 * Izz * A1))
    U_n = (A8, A7, A2, A1)
    R_n = (Rf, Rf, Rr, Rr)
    t_n = (tf, -tf, tr, -tr)
    for n in range(4):
        A[2 + n, 1] = Ck[n] * R_n[n] ** 2 * w[n] * t_n[n] / (2 * Jw * U_n[n] ** 2)
        A[2 + n, 2 + n] = -Ck[n] * R_n[n] ** 2 / (Jw * U_n[n])
    b_steer = np.zeros(6)
    b_steer[0] = (Ca[0] + Ca[1]) / m
    b_steer[1] = a * (Ca[0] + Ca[1]) / Izz
    return A, b_steer


def test_jacobian_matches_appendix_e(open_car):
    # App. E closed form at a trimmed point (20 m/s, light braking in a 4 m/s^2 turn).  The
    # exact Jacobian keeps what App. E drops (combined-slip cross terms dFy/dkappa and
    # dFx/dalpha, atan and cos(delta)); at this mild point they are small, so the dominant
    # entries must agree to a few per cent and the eigenvalues to 3 %.
    car, vm, tyre, fs = open_car
    U, ax, ay = 20.0, -1.0, 4.0
    sol = fs.solve_point(U, ax, ay)
    assert sol.success
    o, x, u, a = fs.point_values(sol, U, ax, ay)
    assert u[1] < 1e-3  # closed throttle: the engine torque does not react to omega_e
    A, B = linearise_points(build_linearisation(vm), x, u, a)
    A, B = A[0], B[0]
    Ae, be = _appendix_e(car, x, u, o["kappa"], o["alpha"], o["Fz"], tyre)
    scale = np.abs(Ae).max(axis=1, keepdims=True)
    assert np.max(np.abs(A - Ae) / scale) < 0.03
    # a21 = (b C_alpha,r - a C_alpha,f) / I_zz is a difference of two large terms, so it is
    # held to the row-scaled bound above only.
    for i, j in [(0, 0), (0, 1), (1, 1), (2, 2), (3, 3), (4, 4), (5, 5)]:
        assert A[i, j] == pytest.approx(Ae[i, j], rel=0.03), (i, j)
    assert B[:2, 0] == pytest.approx(be[:2], rel=0.03)
    ev = np.sort_complex(np.linalg.eigvals(A))
    ev_e = np.sort_complex(np.linalg.eigvals(Ae))
    assert np.allclose(ev, ev_e, rtol=0.03, atol=0.05)


def test_jacobian_matches_finite_differences(open_car):
    # The AD Jacobian agrees with central differences of the vehicle Function.
    _car, vm, _tyre, fs = open_car
    sol = fs.solve_point(30.0, 1.0, 6.0)
    assert sol.success
    _, x, u, a = fs.point_values(sol, 30.0, 1.0, 6.0)
    A, _ = linearise_points(build_linearisation(vm), x, u, a)
    f = vm.function
    h = 1e-5
    Afd = np.zeros((6, 6))
    for j in range(6):
        xp, xm = x.copy(), x.copy()
        xp[1 + j] += h
        xm[1 + j] -= h
        fp = np.asarray(f(x=xp, u=u, a_lt=a, friction=1.0)["xdot"]).ravel()[1:7]
        fm = np.asarray(f(x=xm, u=u, a_lt=a, friction=1.0)["xdot"]).ravel()[1:7]
        Afd[:, j] = (fp - fm) / (2 * h)
    assert np.allclose(A[0], Afd, rtol=1e-5, atol=1e-4 * np.abs(Afd).max())


def _first_order(K: np.ndarray, tau: np.ndarray):
    """(A, B) of H(s) = K / (tau s + 1) in state 1 (the "yaw rate"), beside a fast mode."""
    N = len(K)
    A = np.zeros((N, 2, 2))
    B = np.zeros((N, 2, 1))
    A[:, 1, 1] = -1.0 / tau
    A[:, 0, 0] = -50.0  # an unrelated fast mode
    B[:, 1, 0] = K / tau
    return A, B


def test_bandwidth_first_order_closed_form():
    # Sec 6.3.3: the bandwidth is where the gain reaches the absolute level 1/sqrt(2) rad/s/rad.
    # For H(s) = K / (tau s + 1), |H(j w)|^2 = K^2 / (1 + w^2 tau^2) = 1/2 gives
    # f = sqrt(2 K^2 - 1) / (2 pi tau) for K > 1/sqrt(2); below that there is no crossing (NaN).
    # K = 1 is the relative -3 dB point 1 / (2 pi tau); the other gains tell the two apart.
    K = np.array([1.0, 3.0, 6.0, 0.8, 0.7, 0.2])
    tau = np.array([0.05, 0.2, 1.0, 0.1, 0.1, 0.1])
    A, B = _first_order(K, tau)
    bw, h0 = yaw_bandwidth(A, B, f_min=1e-3, f_max=100.0, n_freq=60)
    assert h0 == pytest.approx(K, rel=1e-12)
    f = np.sqrt(2 * K[:4] ** 2 - 1) / (2 * np.pi * tau[:4])
    assert bw[:4] == pytest.approx(f, rel=1e-9)
    assert bw[0] == pytest.approx(1.0 / (2 * np.pi * tau[0]), rel=1e-9)
    assert bw[1] > 2.0 / (2 * np.pi * tau[1])  # well above the relative -3 dB frequency
    assert np.all(np.isnan(bw[4:]))  # K < 1/sqrt(2): the gain never reaches the level
    # another level: |H| = 1 at f = sqrt(K^2 - 1) / (2 pi tau)
    bw1, _ = yaw_bandwidth(A[1:3], B[1:3], f_min=1e-3, f_max=100.0, level=1.0)
    assert bw1 == pytest.approx(np.sqrt(K[1:3] ** 2 - 1) / (2 * np.pi * tau[1:3]), rel=1e-9)


def test_bandwidth_above_the_range_or_singular_is_nan():
    # |H| still above the level at f_max (crossing at 2.3 kHz), a singular A (pure integrator)
    # and a non-finite A give NaN; the finite neighbours in the same batch are unaffected.
    A, B = _first_order(np.array([100.0, 3.0, 3.0, 3.0]), np.array([1e-2, 0.2, 0.2, 0.2]))
    A[2, 1, 1] = 0.0  # integrator: A singular, no static gain
    A[3, 0, 1] = np.nan
    bw, h0 = yaw_bandwidth(A, B, f_min=0.01, f_max=100.0)
    assert np.isnan(bw[0]) and h0[0] == pytest.approx(100.0)
    assert bw[1] == pytest.approx(np.sqrt(17.0) / (2 * np.pi * 0.2), rel=1e-9)
    assert np.isnan(bw[2]) and np.isnan(h0[2])
    assert np.isnan(bw[3]) and np.isnan(h0[3])


def test_bandwidth_second_order_and_resonance():
    # H = K wn^2 / (s^2 + 2 z wn s + wn^2): with x = (w / wn)^2, |H|^2 = 1/2 is
    # x^2 - 2 q x + 1 - 2 K^2 = 0, q = 1 - 2 z^2, so the falling crossing is
    # x = q + sqrt(q^2 + 2 K^2 - 1).  With K < 1/sqrt(2) and a light damping the resonance lifts
    # |H| above the level between two crossings: the bandwidth is the falling one (the lowest
    # frequency where |H| goes from above the level to below it), not the rising one.
    wn = 12.0
    cases = [(1.0, 0.3), (4.0, 0.7), (0.5, 0.1)]
    A = np.array([[[0.0, 1.0], [-(wn**2), -2 * z * wn]] for _, z in cases])
    B = np.array([[[0.0], [K * wn**2]] for K, _ in cases])
    bw, _ = yaw_bandwidth(A, B, steer_col=0, yaw_row=0, f_min=0.01, f_max=100.0)
    for (K, z), b in zip(cases, bw, strict=True):
        q = 1 - 2 * z**2
        disc = q**2 + 2 * K**2 - 1
        assert b == pytest.approx(wn * np.sqrt(q + np.sqrt(disc)) / (2 * np.pi), rel=1e-8)
    x_rise = q - np.sqrt(disc)  # last case: the rising crossing exists below the answer
    assert 0 < x_rise and wn * np.sqrt(x_rise) / (2 * np.pi) < bw[2]
    # the modal evaluation agrees with the direct solve of (sI - A) x = b at the crossing
    H = freq_response(A, B[:, :, 0], np.array([1.0, 0.0]), bw)
    assert np.abs(np.diag(H)) == pytest.approx(np.full(3, 1 / np.sqrt(2)), rel=1e-8)


def test_dominant_eig_and_understeer():
    A = np.array([np.diag([-1.0, -3.0]), [[0.5, 2.0], [-2.0, 0.5]]])
    re, _ = dominant_eig(A)
    assert re == pytest.approx([-1.0, 0.5])
    # Eq 6.32-6.33: steering exactly the kinematic angle gives zero understeer angle
    assert understeer_angle(2.75 * 0.3 / 20.0, 0.3, 20.0, 2.75) == pytest.approx(0.0)
    assert understeer_angle(0.05, 0.3, 20.0, 2.75) > 0
