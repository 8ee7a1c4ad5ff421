"""Feasibility grid inside the GG envelope and the handling maps on it (thesis Sec 6.1-6.5).

Runtime: about 10 s (one 20 m/s envelope of 25 points per car, grids of 1.5 m/s^2).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp import results
from lsd_ocp.config.handling import HandlingSettings, Weights
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import build_models, load_car
from lsd_ocp.jobs.handling import check_grid_step, grid_group
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.handling import (
    handling_maps,
    handling_optimal_active,
    phase_table,
    weights,
)

U = 20.0
STEP = 1.5
HS = HandlingSettings()


def _setup(diff: str | None):
    lc = load_car(CONFIGS / "rwd_touring_car.yaml", CONFIGS / "diffs" / diff if diff else None)
    car = lc.car
    vm, tyre = build_models(car)
    gg = GGSolver(vm, tyre, car.gg.model_copy(update={"points": 25})).compute([U])
    fs = FeasibilitySolver(vm, tyre)
    return car, vm, fs, gg.ggv_map()


@pytest.fixture(scope="module")
def plate():
    """The RWD car with its plate LSD (30/45 deg ramps as Table 6.2) and its 20 m/s maps."""
    car, vm, fs, ggv = _setup(None)
    grid = fs.grid(ggv, U, STEP)
    return car, vm, fs, ggv, grid, handling_maps(fs, grid, HS)


def test_grid_points_inside_envelope_and_feasible(plate):
    _, _, _, ggv, grid, _ = plate
    AX, AY = np.meshgrid(grid.ax, grid.ay, indexing="ij")
    inside = np.array([ggv.contains(U, a, b) for a, b in zip(AX.ravel(), AY.ravel(),
                                                                 strict=True)])
    assert np.array_equal(inside.reshape(AX.shape), grid.inside)
    assert grid.n_points > 40
    assert grid.n_feasible >= 0.95 * grid.n_points
    assert grid.feasible[np.argmin(np.abs(grid.ax)), 0]  # ax = ay = 0 is a grid point


def test_trims_satisfy_the_qss_equations(plate):
    # Eq 6.1-6.4 checked with the vehicle Function itself: the model's accelerations equal the
    # grid targets, V_dot = r_dot = 0 and U r = ay.
    _, vm, _, _, grid, _ = plate
    m = grid.feasible
    for x, u, a in zip(grid.x[m][::3], grid.u[m][::3], grid.a_lt[m][::3], strict=True):
        out = vm.function(x=x, u=u, a_lt=a, p=1.0)
        assert float(out["ax"]) == pytest.approx(a[0], abs=1e-6)
        assert float(out["ay"]) == pytest.approx(a[1], abs=1e-6)
        xd = np.asarray(out["xdot"]).ravel()
        assert abs(xd[1]) < 1e-6 and abs(xd[2]) < 1e-6
        assert x[0] * x[2] == pytest.approx(a[1], abs=1e-8)


def test_warm_started_grid_agrees_with_cold_solves(plate):
    # Two methods: the row-wise warm-started solution and a cold solve of the same point.
    _, _, fs, _, grid, _ = plate
    idx = np.argwhere(grid.feasible)[:: max(1, grid.n_feasible // 6)]
    for i, j in idx:
        sol = fs.solve_point(U, grid.ax[i], grid.ay[j])
        assert sol.success
        _, x, _, _ = fs.point_values(sol, U, grid.ax[i], grid.ay[j])
        assert np.allclose(x, grid.x[i, j], rtol=1e-5, atol=1e-6)


def test_plate_yaw_moment_understeer_braking_oversteer_drive(plate):
    # Sec 6.2.1 / Fig 6.2: a plate LSD gives an understeer (negative) moment under braking
    # throughout, switching to oversteer (positive) at high lateral acceleration under drive.
    _, _, _, _, grid, maps = plate
    N = maps.maps["N_diff"]
    AX, AY = np.meshgrid(grid.ax, grid.ay, indexing="ij")
    brake = grid.feasible & (AX <= -3.0) & (AY > 0)
    assert brake.sum() > 5 and np.all(N[brake] < 0)
    drive = grid.feasible & (AX > 0)
    hi = drive & (AY >= 0.8 * np.nanmax(np.where(drive, AY, np.nan)))
    assert np.nanmax(N[hi]) > 0
    lo = drive & (AY > 0) & (AY <= 4.0)
    assert np.all(N[lo] < np.nanmax(N[hi]))  # the oversteer moment needs lateral load transfer


def test_stability_falls_under_combined_braking_and_cornering(plate):
    # Sec 6.3.2 / Fig 6.9: eigenvalues rise (less stable) under braking, and along a heavy
    # braking row with lateral acceleration.
    _, _, _, _, grid, maps = plate
    E = maps.maps["eig_max"]
    i0 = int(np.argmin(np.abs(grid.ax)))
    ib = int(np.argmin(np.abs(grid.ax + 0.7 * abs(grid.ax.min()))))
    j = 2  # ay = 3 m/s^2
    assert grid.feasible[ib, j] and grid.feasible[i0, j]
    assert E[ib, j] > E[i0, j] + 1.0
    row = E[ib][grid.feasible[ib]]
    assert row[-1] > row[0]


def test_normalised_bandwidth_and_understeer(plate):
    # Sec 6.3.3: normalised by the value at ax = ay = 0; Eq 6.32-6.33 at ay = 0 is ~0.
    car, _, _, _, grid, maps = plate
    i0 = int(np.argmin(np.abs(grid.ax)))
    assert maps.maps["yaw_bandwidth_norm"][i0, 0] == pytest.approx(1.0)
    assert maps.bandwidth_ref > 0
    ua = maps.maps["understeer_angle"][:, 0]
    assert np.nanmax(np.abs(ua)) < 1e-4  # straight line: no steer, no yaw rate
    expect = maps.maps["yaw_bandwidth"] / maps.bandwidth_ref
    assert np.allclose(maps.maps["yaw_bandwidth_norm"], expect, equal_nan=True)
    del car


def test_grid_group_round_trip(plate, tmp_path):
    _, _, _, _, grid, maps = plate
    grp, attrs = grid_group([maps])
    rf = results.ResultFile(kind="gg", groups={"grid": grp}, group_attrs={"grid": attrs})
    back = results.read(results.write(tmp_path / "g.h5", rf))
    g = back.groups["grid"]
    for name, unit in (("eig_max", "1/s"), ("N_diff", "N m"), ("yaw_bandwidth_norm", "1"),
                       ("understeer_angle", "rad"), ("ax", "m/s^2"), ("T_lock", "N m")):
        assert g[name].units == unit
    assert np.array_equal(g["feasible"].data[0], grid.feasible)
    assert np.allclose(g["eig_max"].data[0], maps.maps["eig_max"], equal_nan=True)
    assert back.group_attrs["grid"]["grid_step"] == STEP


@pytest.mark.parametrize("bad", [0, -0.2, "abc", float("nan"), 100.0, 0.001, None])
def test_bad_grid_steps(bad):
    with pytest.raises(InputError, match="--grid"):
        check_grid_step(bad)


def test_phase_table_braking_setups_a_b():
    # Table 6.6 (20 m/s) compares setups A (60/60 deg ramps) and B (30/40 deg) at the braking
    # point ax = -11.0, ay = 5.2 m/s^2 and finds B more stable (Re(lambda) 0.91 vs 1.67).  In
    # lsd-ocp's model both setups hold the rear axle locked there (|dw| below the 0.1 rad/s
    # lock threshold of Sec 4.1.7), because the coast ramp is fed by the rear brake torque
    # (Eq 3.3-3.4); their trims then coincide and the thesis' gap is NOT reproduced (see
    # docs/handling.md).  What the model must still show: B carries at least A's understeer
    # moment, locks tighter, and is as stable as A to within 1 %.
    _, _, fa, gga = _setup("plate_setup_a.yaml")
    _, _, fb, _ = _setup("plate_setup_b.yaml")
    pts = [("braking", -11.0, 5.2)]  # Table 6.6 braking point
    assert gga.contains(U, -11.0, 5.2)
    ra = phase_table(fa, "A", U, pts, HS)
    rb = phase_table(fb, "B", U, pts, HS)
    assert np.isfinite(ra.eig_max[0]) and np.isfinite(rb.eig_max[0])
    assert rb.eig_max[0] == pytest.approx(ra.eig_max[0], rel=0.01)
    assert rb.N_diff[0] <= ra.N_diff[0] < 0  # understeer moment under braking, B >= A
    dws = []
    for fs in (fa, fb):
        sol = fs.solve_point(U, -11.0, 5.2)
        _, x, _, _ = fs.point_values(sol, U, -11.0, 5.2)
        dws.append(abs(x[5] - x[6]))
    assert dws[1] < dws[0] < 0.1


def test_weights_eq_6_38_6_39():
    w = Weights()
    ws, wa = weights(np.array([0.0, 5.0, 10.0]), 10.0, w)
    assert ws == pytest.approx([0.0, 0.5, 1.0])  # Eq 6.38
    assert wa == pytest.approx(1.0 - ws)  # Eq 6.39


def test_handling_optimal_active_beats_fixed_pressures():
    # Sec 6.5: the chosen pressure minimises J = Ws lambda - Wa f at each point, so J there is
    # no larger than with the clutch open (0 bar) or fully pressed (200 bar).
    _, _, fs, ggv = _setup("active.yaml")
    grid = fs.grid(ggv, U, 4.0)
    hs = HandlingSettings(pressure_levels=3)
    opt = handling_optimal_active(fs, grid, hs, golden_steps=3)
    assert opt.grid.feasible.sum() >= 3
    p = opt.maps["diff_u"][opt.grid.feasible]
    assert np.all((p >= -1.0) & (p <= 200e5 + 1.0))
    for hs_fixed in (0, -1):
        lb, ub = fs.problem.lbz.copy(), fs.problem.ubz.copy()
        val = (lb if hs_fixed == 0 else ub)[8]
        lb[8] = ub[8] = val
        i, j = np.argwhere(opt.grid.feasible)[-1]
        from lsd_ocp.qss.handling import _fixed
        from lsd_ocp.qss.linear import build_linearisation

        r = _fixed(fs, U, grid.ax[i], grid.ay[j], 1.0, build_linearisation(fs.vm),
                   opt.bandwidth_ref, hs, lb, ub, grid.z[i, j])
        if r["ok"]:
            ay_max = grid.ay[np.nonzero(grid.feasible[i])[0][-1]]
            ws, wa = weights(grid.ay[j], ay_max, hs.weights)
            f = r["yaw_bandwidth_norm"] if np.isfinite(r["yaw_bandwidth_norm"]) else 0.0
            assert opt.maps["objective"][i, j] <= ws * r["eig_max"] - wa * f + 1e-9
