"""The QSS GG-V envelope (thesis Chapter 5) against closed forms and the thesis' findings.

Absolute numbers depend on tyre and engine data the thesis does not give (docs/parameters.md),
so these tests check closed forms, orderings, signs and relative sizes (reference README).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import CONFIGS, ROOT

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import gg_result_file
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.gg_problem import build_gg_problem
from lsd_ocp.qss.lap import qss_lap
from lsd_ocp.qss.nlp import Solver

G = 9.81


def _solver(diff: str, points: int = 73) -> tuple[GGSolver, object]:
    car = Car.load(CONFIGS / "rwd_touring_car.yaml", diff=CONFIGS / "diffs" / f"{diff}.yaml")
    vm, tyre = build_models(car.config)
    return GGSolver(vm, tyre, car.config.gg.model_copy(update={"points": points})), car


@pytest.fixture(scope="module")
def maps_20_60():
    """Envelopes at 20 and 60 m/s for the open, locked, plate and active differentials."""
    out = {}
    for diff in ("open", "locked", "plate", "active"):
        solver, _ = _solver(diff)
        out[diff] = solver.compute([20.0, 60.0], name=diff)
    return out


def test_every_reported_point_converged(maps_20_60):
    for diff, res in maps_20_60.items():
        assert res.n_failed == 0, diff
        for env in res.envelopes:
            assert all(s == "Solve_Succeeded" for s in env.status), diff


def test_table_5_2_trends(maps_20_60):
    area = {d: [e.area for e in r.envelopes] for d, r in maps_20_60.items()}
    peak = {d: [float(np.max(e.ay)) for e in r.envelopes] for d, r in maps_20_60.items()}
    gain20 = area["locked"][0] / area["open"][0] - 1.0
    assert 0.10 <= gain20 <= 0.35, gain20  # Table 5.2: +23.36 % at 20 m/s
    gain60 = area["locked"][1] / area["open"][1] - 1.0
    assert gain60 > 0.10, gain60  # Table 5.2: +20.52 % at 60 m/s
    assert peak["open"][1] > peak["locked"][1]  # Sec 5.2: 13.67 vs 13.4 m/s^2 at 60 m/s
    # Sec 5.2 / Fig 5.2 (the plate LSD of Table 3.1): the peak lateral acceleration lies below
    # the ax = 0 line, and positive acceleration capability falls with speed (drag, power).
    plate = maps_20_60["plate"].envelopes
    for env in plate:
        assert env.ax[int(np.argmax(env.ay))] < 0.0
    assert np.max(plate[1].ax) < np.max(plate[0].ax)


def test_table_5_5_active_at_least_locked_at_least_open(maps_20_60):
    for j in range(2):
        a_open, a_locked, a_active = (maps_20_60[d].envelopes[j].area
                                      for d in ("open", "locked", "active"))
        assert a_locked > a_open
        assert a_active >= a_locked * (1 - 1e-4)  # Table 5.5: active adds 0.008-0.28 %
    # the optimal pressure respects its 200 bar bound (Eq 5.20)
    p = np.concatenate([e.outputs["diff_u"].ravel() for e in maps_20_60["active"].envelopes])
    assert p.max() <= 200e5 * (1 + 1e-6) and p.min() >= -10.0  # Pa; IPOPT bound tolerance


def test_envelope_is_left_right_symmetric():
    # The car is symmetric, so a left-hand point mirrors a right-hand one (NUMERICS.md: check
    # the symmetry rather than assume it).
    car = Car.load(CONFIGS / "rwd_touring_car.yaml")
    vm, tyre = build_models(car.config)
    solver, _ = _solver("plate", points=9)
    env, sols = solver.envelope(30.0)
    k = 3
    left = build_gg_problem(vm, tyre, side=-1)
    z = sols[k].z
    mirrored = np.r_[-z[0], -z[1], -z[2], z[4], z[3], z[6], z[5], z[7:]]  # swap left/right
    sol = Solver(left).solve(mirrored, np.array([30.0, env.theta[k], env.ax_c, 1.0]))
    assert sol.success
    out = dict(zip(("ax", "ay"), left.unpack(sol.z, [30.0, env.theta[k], env.ax_c, 1.0])[:2],
                   strict=False))
    assert float(out["ay"]) == pytest.approx(-env.ay[k], rel=1e-5)
    assert float(out["ax"]) == pytest.approx(env.ax[k], rel=1e-5, abs=1e-6)


def _ideal_car(tmp_path):
    """Load-insensitive tyres (F.4-F.14 with no load terms), almost no load transfer, no drag.

    The values stay inside the schema's plausible ranges: the CG sits at the 0.01 m floor
    (lateral transfer 1 % of the wheel load at 1 g, which cannot move the peak of a tyre whose
    friction does not depend on load), and the slip stiffness pKy1 Fz0 sin(2 atan(Fz / (pKy2
    Fz0))) is linear in Fz to 0.2 % with pKy2 = 20 (72 Fz, as before).
    """
    data = yaml.safe_load((CONFIGS / "rwd_touring_car.yaml").read_text())
    data["tyre"] = str(CONFIGS / "tyres" / "racing_slick.yaml")
    data["differential"] = str(CONFIGS / "diffs" / "open.yaml")
    tyre = yaml.safe_load((CONFIGS / "tyres" / "racing_slick.yaml").read_text())
    tyre.update(pDx2=0.0, pDy2=0.0, pKx3=0.0, pKy2=20.0, pKy1=72.0 * 10.0)
    (tmp_path / "tyre.yaml").write_text(yaml.safe_dump(tyre))
    data["tyre"] = "tyre.yaml"
    data["vehicle"].update(cg_height=0.01, roll_centre_height_front=0.0,
                           roll_centre_height_rear=0.0)
    data["aero"]["drag_coefficient"] = 0.0
    (tmp_path / "ideal.yaml").write_text(yaml.safe_dump(data))
    return Car.load(tmp_path / "ideal.yaml"), tyre["pDy1"]


def test_steady_cornering_speed_matches_sqrt_mu_g_r(tmp_path):
    # Closed form: with load-insensitive tyres and no load transfer the peak lateral
    # acceleration is mu g, and the QSS speed on radius R is sqrt(mu g R) (issue 3).
    car, mu = _ideal_car(tmp_path)
    vm, tyre = build_models(car.config)
    res = GGSolver(vm, tyre, car.config.gg.model_copy(update={"points": 37})).compute(
        [30.0, 40.0, 50.0])
    assert res.n_failed == 0
    for env in res.envelopes:
        assert np.max(env.ay) == pytest.approx(mu * G, rel=5e-3)
    R = 120.0
    s = np.linspace(0.0, 2 * np.pi * R, 600, endpoint=False)
    lap = qss_lap(res.ggv_map(), s, np.full_like(s, 1 / R), closed=True)
    assert lap.U == pytest.approx(np.sqrt(mu * G * R), rel=1e-2)


def test_qss_speed_on_brands_hatch_stays_inside_the_map_and_orders_the_diffs():
    from lsd_ocp.track import track_from_csv

    track = track_from_csv(ROOT / "tracks" / "data" / "BrandsHatch.csv", step=2.0)
    s, kappa = track.s[:-1], track.kappa[:-1]
    times = {}
    for diff in ("open", "locked", "active"):
        solver, _ = _solver(diff, points=25)
        ggv = solver.compute([12.0, 25.0, 40.0, 55.0, 63.0]).ggv_map()
        lap = qss_lap(ggv, s, kappa, closed=True)
        times[diff] = lap.lap_time
        for k in range(0, len(s), 5):  # the QSS speed never exceeds what the map allows
            assert ggv.contains(lap.U[k], lap.ax[k], lap.ay[k], tol=0.15), (diff, k)
    # Table 5.4: open 121.78 s > locked 118.05 s >= active 117.96 s
    assert times["open"] > times["locked"] >= times["active"] - 1e-3


def test_result_file_round_trip(tmp_path, maps_20_60):
    car = Car.load(CONFIGS / "rwd_touring_car.yaml", diff=CONFIGS / "diffs" / "open.yaml")
    res = maps_20_60["open"]
    res.meta.setdefault("diff", "open")
    path = results.write(tmp_path / "gg.h5", gg_result_file(res, config_yaml=car.yaml_text,
                                                            config_file=str(car.path)))
    back = results.read(path)
    assert back.kind == "gg" and back.attrs["config_yaml"] == car.yaml_text
    assert np.array_equal(back.groups["/"]["speeds"].data, [20.0, 60.0])
    env = back.groups["envelope"]
    assert np.array_equal(env["ax"].data, np.array([e.ax for e in res.envelopes]))
    assert np.allclose(env["area"].data, [e.area for e in res.envelopes])
    assert env["converged"].data.all() and env["ay"].units == "m/s^2"
    pts = back.groups["points"]
    assert pts["T_lock"].units == "N m" and pts["Fz"].data.shape == (2, 73, 4)
    assert np.allclose(pts["T_lock"].data, np.abs(pts["T_bias"].data))
