"""The QSS lap solver against closed forms, on synthetic GG-V maps (thesis Sec 5.3)."""

from __future__ import annotations

import numpy as np
import pytest

from lsd_ocp.qss.envelope import GGVMap, envelope_area
from lsd_ocp.qss.lap import qss_lap

G = 9.81


def friction_circle_map(mu: float, speeds=(5.0, 20.0, 40.0, 60.0, 80.0), n: int = 73,
                        accel_cap: float | None = None) -> GGVMap:
    th = np.linspace(0.0, np.pi, n)
    ax = np.array([mu * G * np.cos(th) for _ in speeds])
    if accel_cap is not None:
        ax = np.minimum(ax, accel_cap)
    ay = np.array([mu * G * np.sin(th) for _ in speeds])
    return GGVMap(np.asarray(speeds), ax, ay, np.ones_like(ax, dtype=bool))


def test_envelope_area_of_a_circle():
    th = np.linspace(0, np.pi, 721)
    assert envelope_area(10 * np.cos(th), 10 * np.sin(th)) == pytest.approx(np.pi * 100, rel=1e-4)


def test_constant_radius_speed_is_sqrt_mu_g_r():
    # Closed form: steady cornering on radius R with friction-circle grip mu -> U = sqrt(mu g R).
    mu, R = 1.4, 60.0
    s = np.linspace(0, 2 * np.pi * R, 800, endpoint=False)
    lap = qss_lap(friction_circle_map(mu), s, np.full_like(s, 1 / R), closed=True)
    assert lap.U == pytest.approx(np.sqrt(mu * G * R), rel=1e-3)
    assert lap.lap_time == pytest.approx(2 * np.pi * R / np.sqrt(mu * G * R), rel=1e-3)


def test_straight_acceleration_and_braking_match_constant_acceleration_kinematics():
    # Open straight of 400 m, start at 10 m/s; accel capped at 4 m/s^2, braking at mu g.
    mu, a_cap = 1.2, 4.0
    ggv = friction_circle_map(mu, accel_cap=a_cap)
    s = np.linspace(0.0, 400.0, 4001)
    lap = qss_lap(ggv, s, np.zeros_like(s), closed=False, v_start=10.0)
    v_expected = np.minimum(np.sqrt(10.0**2 + 2 * a_cap * s), 80.0)
    assert lap.U == pytest.approx(v_expected, rel=2e-3)


def test_braking_into_a_hairpin_follows_v2_equals_v_apex2_plus_2bd():
    mu, R = 1.3, 20.0
    ggv = friction_circle_map(mu, accel_cap=3.0)
    s = np.linspace(0.0, 600.0, 6001)
    kappa = np.where((s > 300) & (s < 300 + np.pi * R), 1 / R, 0.0)
    lap = qss_lap(ggv, s, kappa, closed=False, v_start=60.0)
    v_apex = np.sqrt(mu * G * R)
    assert lap.U[(s > 305) & (s < 355)] == pytest.approx(v_apex, rel=2e-3)
    d = 300.0 - s[(s > 200) & (s < 290)]
    v_brake = np.sqrt(v_apex**2 + 2 * mu * G * d)
    assert lap.U[(s > 200) & (s < 290)] == pytest.approx(np.minimum(v_brake, 80), rel=5e-3)


def test_profile_never_leaves_the_envelope():
    ggv = friction_circle_map(1.5, accel_cap=5.0)
    s = np.arange(0.0, 3000.0, 1.0)
    kappa = 0.03 * np.sin(s / 90.0) ** 7
    lap = qss_lap(ggv, s, kappa, closed=True)
    for k in range(0, len(s), 7):
        assert ggv.contains(lap.U[k], lap.ax[k], lap.ay[k], tol=0.05), k
    # closed: periodic speed and a lap time equal to the integral of ds / U
    assert lap.U[0] == pytest.approx(lap.U[-1], rel=0.02)
    assert lap.lap_time == pytest.approx(np.sum(np.r_[np.diff(s), 1.0] / lap.U), rel=5e-3)


def test_unconverged_points_are_never_used():
    ggv = friction_circle_map(1.0)
    ax, ay = ggv.ax.copy(), ggv.ay.copy()
    conv = np.ones_like(ax, dtype=bool)
    ay[:, 36] = 99.0  # a garbage lateral peak, flagged as unconverged
    conv[:, 36] = False
    ggv2 = GGVMap(ggv.speeds, ax, ay, conv)
    assert ggv2.ay_peak(30.0) < 1.0 * G + 1e-9
