"""Feasibility grid inside the GG envelope and the handling maps on it (thesis Sec 6.1-6.5).

Runtime: about 13 s (one 20 m/s envelope of 25 points per car, grids of 1.5 m/s^2).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import check_grid_step, grid_group
from lsd_ocp.api.phases import phases_group
from lsd_ocp.config.handling import HandlingSettings, Weights
from lsd_ocp.errors import InputError
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.handling import (
    handling_maps,
    handling_optimal_active,
    phase_table,
    point_metrics,
    reference_bandwidth,
    weights,
)
from lsd_ocp.qss.linear import freq_response

U = 20.0
STEP = 1.5
HS = HandlingSettings()


def _setup(diff: str | None):
    car = Car.load(CONFIGS / "rwd_touring_car.yaml",
                   diff=CONFIGS / "diffs" / diff if diff else None).config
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
        out = vm.function(x=x, u=u, a_lt=a, friction=1.0)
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


def _lin_index(grid, i: int, j: int) -> int:
    """Index of grid point (i, j) in HandlingMaps.A / .B (the feasible points in C order)."""
    flat = np.ravel_multi_index((i, j), grid.feasible.shape)
    assert grid.feasible[i, j]
    return int(np.searchsorted(np.flatnonzero(grid.feasible), flat))


def test_normalised_bandwidth_and_understeer(plate):
    # Sec 6.3.3: normalised by the value at ax = ay = 0; Eq 6.32-6.33 at ay = 0 is ~0.
    car, _, fs, _, grid, maps = plate
    i0 = int(np.argmin(np.abs(grid.ax)))
    assert maps.maps["yaw_bandwidth_norm"][i0, 0] == pytest.approx(1.0)
    # the reference from the grid equals a cold solve of ax = ay = 0 (reference_bandwidth), and
    # there |H| is 1/sqrt(2) rad/s/rad by the direct solve of (sI - A) x = B_tf (Eq 6.31)
    assert reference_bandwidth(fs, U, HS) == pytest.approx(maps.bandwidth_ref, rel=1e-6)
    k0 = _lin_index(grid, i0, 0)
    c = np.zeros(maps.A.shape[1])
    c[1] = 1.0
    H = freq_response(maps.A[k0:k0 + 1], maps.B[k0:k0 + 1, :, 0], c, [maps.bandwidth_ref])
    assert abs(H[0, 0]) == pytest.approx(1 / np.sqrt(2), rel=1e-6)
    ua = maps.maps["understeer_angle"][:, 0]
    assert np.nanmax(np.abs(ua)) < 1e-4  # straight line: no steer, no yaw rate
    expect = maps.maps["yaw_bandwidth"] / maps.bandwidth_ref
    assert np.allclose(maps.maps["yaw_bandwidth_norm"], expect, equal_nan=True)
    del car


def test_bandwidth_map_follows_sec_6_3_3(plate):
    # Sec 6.3.3 / Fig 6.12 (20 m/s, plate LSD): the normalised bandwidth peaks above 1 (about
    # 1.1) under heavy straight-line braking, falls as lateral acceleration is added while
    # braking, is lower under drive, and diminishes (to about 0.3) at the lateral limit.
    _, _, _, _, grid, maps = plate
    bn, f = maps.maps["yaw_bandwidth_norm"], grid.feasible
    heavy = np.nonzero(grid.ax <= -0.5 * abs(grid.ax.min()))[0]
    assert heavy.size >= 3 and f[heavy, 0].all()
    assert np.all(bn[heavy, 0] > 1.0) and np.max(bn[heavy, 0]) < 1.3
    for i in heavy:  # along each heavy braking row the bandwidth falls with ay
        row = bn[i][f[i] & np.isfinite(bn[i])]
        assert row.size >= 4 and np.all(np.diff(row) < 0)
    drive = np.nonzero(grid.ax > 0)[0]
    assert drive.size and np.all(bn[drive, 0] < 1.0)
    # lateral limit at light ax: the last feasible point of each row with |ax| <= 3 m/s^2.
    # Where no bandwidth exists the gain must stay below 1/sqrt(2) at every frequency.
    c = np.zeros(maps.A.shape[1])
    c[1] = 1.0
    freqs = np.logspace(-2, np.log10(HS.freq_max), 400)
    for i in np.nonzero(np.abs(grid.ax) <= 3.0)[0]:
        j = int(np.nonzero(f[i])[0][-1])
        assert grid.ay[j] >= 12.0
        if np.isfinite(bn[i, j]):
            assert bn[i, j] < 0.5
        else:
            k = _lin_index(grid, i, j)
            H = freq_response(maps.A[k:k + 1], maps.B[k:k + 1, :, 0], c, freqs)
            assert np.abs(H).max() < 1 / np.sqrt(2)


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


def _solver(diff_file) -> FeasibilitySolver:
    """Feasibility solver of the RWD car with the differential ``diff_file`` (no envelope)."""
    vm, tyre = build_models(Car.load(CONFIGS / "rwd_touring_car.yaml", diff=diff_file).config)
    return FeasibilitySolver(vm, tyre)


def test_phase_table_braking_setups_a_b(tmp_path):
    # Table 6.6 (20 m/s) compares setups A (60/60 deg ramps) and B (30/40 deg) at the braking
    # point ax = -11.0, ay = 5.2 m/s^2 and finds B more stable (Re(lambda) 0.91 vs 1.67).  Two
    # setups can only differ there if a clutch slips: a locked axle fixes the trim whatever the
    # capacity.  In lsd-ocp's model (Ch. 3 equations with the Table 3.5/3.7 geometry, coast input
    # = rear brake torque, Eq 3.3-3.4) both shipped setups hold the axle locked: A's coast
    # capacity is about 2.8x the bias the axle needs.  Their trims coincide and the thesis' gap is
    # NOT reproduced (docs/handling.md lists the evidence that the thesis' vehicle-level capacity
    # was several times lower).  Checked here: (1) the equality and its cause (both locked, B
    # tighter, B at least A's understeer moment); (2) the thesis' mechanism: with A's coast
    # capacity cut below the need (a what-if, not a thesis reading: 4 friction faces instead of
    # 16, i.e. nabla_r / 4), A slips and B is the more stable setup, as in Table 6.6.
    # The shipped setups carry the vehicle clutch (issue 20, tests/test_vehicle_clutch.py);
    # this test is about the rig clutch of Tables 3.5/3.7, so it puts that back.
    rig = {}
    for k in "ab":
        rig[k] = tmp_path / f"rig_{k}.yaml"
        rig[k].write_text((CONFIGS / "diffs" / f"plate_setup_{k}.yaml").read_text().replace(
            "clutch_inner_radius_mm: 10.89", "clutch_inner_radius_mm: 70.0").replace(
            "clutch_outer_radius_mm: 13.91", "clutch_outer_radius_mm: 89.4"))
    _, _, fa, gga = _setup(rig["a"])
    fb = _solver(rig["b"])
    pts = [("braking", -11.0, 5.2)]  # Table 6.6 braking point
    assert gga.contains(U, -11.0, 5.2)
    ra = phase_table(fa, "A", U, pts, HS)
    rb = phase_table(fb, "B", U, pts, HS)
    assert np.isfinite(ra.eig_max[0]) and np.isfinite(rb.eig_max[0])
    for r in (ra, rb):  # locked (Sec 4.1.7 threshold), the need below the capacity
        assert abs(r.dw[0]) < 0.1 and r.T_lock[0] < r.T_cap[0]
    assert abs(rb.dw[0]) < abs(ra.dw[0])
    assert rb.eig_max[0] == pytest.approx(ra.eig_max[0], rel=0.01)
    assert rb.N_diff[0] <= ra.N_diff[0] < 0  # understeer moment under braking, B >= A

    text = rig["a"].read_text()
    assert "friction_faces: 16" in text and "clutch_outer_radius_mm: 89.4" in text
    (tmp_path / "a_quarter.yaml").write_text(text.replace("friction_faces: 16",
                                                          "friction_faces: 4"))
    rq = phase_table(_solver(tmp_path / "a_quarter.yaml"), "A/4", U, pts, HS)
    assert abs(rq.dw[0]) > 0.1  # slipping: the clutch carries its full capacity
    assert rq.T_lock[0] == pytest.approx(rq.T_cap[0], rel=1e-3)
    assert rq.T_cap[0] < ra.T_lock[0]  # below the need of the locked axle
    assert rb.eig_max[0] < rq.eig_max[0]  # Table 6.6's order: B more stable under braking
    assert rb.N_diff[0] < rq.N_diff[0] < 0  # B carries the larger understeer moment (Sec 6.4.1)

    # HDF5 group ``phases`` (run_phases): the clutch state round-trips with its units
    back = results.read(results.write(tmp_path / "ph.h5", results.ResultFile(
        kind="phases", groups={"phases": phases_group([ra, rb, rq])})))
    g = back.groups["phases"]
    for name, unit in (("T_cap", "N m"), ("T_lock", "N m"), ("dw", "rad/s"), ("eig_max", "1/s"),
                       ("yaw_bandwidth_norm", "1")):
        assert g[name].units == unit
    for name in ("T_cap", "T_lock", "dw"):
        assert np.array_equal(g[name].data[:, 0], [getattr(r, name)[0] for r in (ra, rb, rq)])
    assert list(g["setup"].data) == ["A", "B", "A/4"]


def test_phase_point_reached_by_continuation():
    # Setup C at 60 m/s, light drive near the lateral limit (ax = 0.79, ay = 9.05 m/s^2, 0.9 of
    # the envelope edge): IPOPT does not reach it from the cold guess, the walk in from
    # ax = ay = 0 does.  C's drive negative preload (225 Nm) is below the input torque there, so
    # B and C both hold the axle locked and must share the trim and its eigenvalue.
    rc = point_metrics(_solver(CONFIGS / "diffs" / "plate_setup_c.yaml"), 60.0, 0.79, 9.05, HS)
    rb = point_metrics(_solver(CONFIGS / "diffs" / "plate_setup_b.yaml"), 60.0, 0.79, 9.05, HS)
    assert rc["ok"] and rb["ok"]
    assert abs(rc["dw"]) < 0.1 and abs(rb["dw"]) < 0.1
    assert rc["T_cap"] < rb["T_cap"]  # the negative preload lowers C's drive capacity
    assert rc["eig_max"] == pytest.approx(rb["eig_max"], rel=0.01)
    assert rc["T_lock"] == pytest.approx(rb["T_lock"], rel=0.01)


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


def test_phases_pairs_differential_files_with_the_car_before_them():
    """`gg CAR.yaml A.yaml B.yaml --phases`: each differential file replaces the car's
    differential; car files on their own are setups; a leading differential file is refused."""
    from lsd_ocp.errors import InputError
    from lsd_ocp.jobs.handling import pair_setups

    car = CONFIGS / "rwd_touring_car.yaml"
    fwd = CONFIGS / "fwd_touring_car.yaml"
    a, b = CONFIGS / "diffs" / "plate_setup_a.yaml", CONFIGS / "diffs" / "plate_setup_b.yaml"
    assert pair_setups([car, a, b]) == [(car, a), (car, b)]
    assert pair_setups([car, fwd]) == [(car, None), (fwd, None)]
    assert pair_setups([car, a, fwd]) == [(car, a), (fwd, None)]
    with pytest.raises(InputError, match="needs a car config before it"):
        pair_setups([a, car])
