"""Tests of the transient minimum-time OCP (thesis Chapter 7; issue 5).

The thesis comparisons (Tables 7.2-7.3) are checked "in spirit" on a 3 m mesh to keep the
file's run time down.  The mesh-step check shows the time at 2 m within 0.2 % of the 1 m one
(from 3 m to 1.5 m it moved by 0.23 % on the short bend); the comparisons are between modes on
the same mesh.  Every solve is shared through module-scoped fixtures.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import yaml
from conftest import CONFIGS, ROOT
from scipy.integrate import solve_ivp

from lsd_ocp import results
from lsd_ocp.config.ocp import IpoptSettings, TransientSettings
from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.errors import SolverError
from lsd_ocp.jobs.lap_transient import run_transient
from lsd_ocp.models.differential import LOCK_THRESHOLD
from lsd_ocp.ocp.collocation import collocation
from lsd_ocp.ocp.result import GROUP, from_group, wear_energy
from lsd_ocp.ocp.strategy import ocp_model as _models
from lsd_ocp.ocp.strategy import solve_lap as solve_transient

COMPARE_STEP = 3.0  # m, mesh of the open/locked/optimal comparisons
SETTINGS = TransientSettings(step=COMPARE_STEP)
SHORT = [{"straight": 50}, {"arc": {"radius": 30, "angle_deg": 45, "direction": "right"}},
         {"straight": 40}]


def _track_file(tmp_path, segments, name="short", width=10.0):
    data = {
        "name": name,
        "vehicle": str(CONFIGS / "rwd_touring_car.yaml"),
        "method": "transient",
        "source": {"type": "segments", "segments": segments, "width": width, "closed": False,
                   "transition": 5.0, "step": 1.0},
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _load(path):
    cfg, _ = load_lap_config(path)
    return cfg.vehicle, cfg.source.build(cfg.name)


# --------------------------------------------------------------------------------------------
# Collocation coefficients
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["radau", "legendre"])
@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_collocation_exact_on_polynomials(scheme, degree):
    col = collocation(degree, scheme)
    # quadrature order: Radau exact to degree 2d - 2, Gauss-Legendre to 2d - 1
    top = 2 * degree - 2 if scheme == "radau" else 2 * degree - 1
    for k in range(top + 1):
        assert col.B @ col.tau**k == pytest.approx(1.0 / (k + 1), abs=1e-12)
    # derivative and end value exact for polynomials of degree <= d through the d+1 points
    pts = np.r_[0.0, col.tau]
    for k in range(degree + 1):
        vals = pts**k
        dz = vals @ col.C
        assert dz == pytest.approx(k * col.tau ** max(k - 1, 0) if k else 0.0 * col.tau,
                                   abs=1e-10)
        assert vals @ col.D == pytest.approx(1.0, abs=1e-12)


def test_collocation_rejects_bad_scheme():
    with pytest.raises(ValueError, match="scheme"):
        collocation(3, "chebyshev")


# --------------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------------
def test_settings_defaults_and_errors():
    st = TransientSettings()
    assert st.mesh_step(closed=False) == 0.5 and st.mesh_step(closed=True) == 3.0
    assert st.degree == 3 and st.ipopt.linear_solver == "mumps"
    with pytest.raises(ValueError, match="degree"):
        TransientSettings.model_validate({"degree": 0})
    with pytest.raises(ValueError, match="Extra inputs"):
        TransientSettings.model_validate({"mesh": 1.0})
    with pytest.raises(ValueError, match="at most 10 homotopy steps"):
        TransientSettings.model_validate({"homotopy_eps_dw": [1.0] * 11})
    with pytest.raises(ValueError, match="decreasing"):
        TransientSettings.model_validate({"mesh_sequence": [2.0, 4.0]})


# --------------------------------------------------------------------------------------------
# OCP model per mode
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def car():
    cfg, _ = load_lap_config(ROOT / "tracks" / "bend_90.yaml")
    return cfg.vehicle


def _state(model, U=30.0, dw=0.0, kappa=1 / 30.0):
    car = model.transient.car
    R = car.vehicle.rolling_radius_rear
    vals = {"U": U, "V": 0.3, "r": U * kappa, "n": 0.5, "psi": 0.02, "delta": 0.06,
            "gamma_t": 800.0, "T_mag": 600.0}
    for i in range(4):
        vals[f"omega{i + 1}"] = U / R * 1.01
        vals[f"Fz{i + 1}"] = car.vehicle.mass * 9.81 / 4
    vals["omega3"] += dw / 2
    vals["omega4"] -= dw / 2
    vals["omega34"] = U / R * 1.01
    return np.array([vals.get(n, 0.0) for n in model.z_names])


def test_locked_reduction_keeps_wheels_together(car):
    """The locked model's bias, applied in the full model, gives omega3_dot = omega4_dot."""
    locked = _models(car, "locked", SETTINGS)
    z = _state(locked)
    kap, p = 1 / 30.0, locked.parameters.pack(friction=1.0, eps_dw=0.05)
    T_bias = float(locked.outputs(z, np.zeros(2), kap, p)[1])
    tm = locked.transient
    zz = {n: z[i] for i, n in enumerate(locked.z_names)}
    x14 = [zz["U"], zz["V"], zz["r"], zz["omega1"], zz["omega2"], zz["omega34"], zz["omega34"],
           zz["Fz1"], zz["Fz2"], zz["Fz3"], zz["Fz4"], 0.0, zz["n"], zz["psi"]]
    xdot = np.array(tm.function(x=x14, u=[zz["delta"], zz["gamma_t"], T_bias],
                                kappa_track=kap, friction=1.0,
                                **tm.car_inputs())["xdot"]).ravel()
    assert abs(xdot[5] - xdot[6]) < 1e-9 * max(1.0, abs(xdot[5]))
    # and the axle speed rate is the mean of the two (Eq 4.25-4.26 summed)
    dz = np.array(locked.rhs(z, np.zeros(2), kap, p)[0]).ravel()
    Sf = float(locked.rhs(z, np.zeros(2), kap, p)[1])
    assert dz[locked.index("omega34")] == pytest.approx(0.5 * (xdot[5] + xdot[6]) * Sf,
                                                        rel=1e-9)


def test_optimal_sign_condition_tanh_law(car):
    """Eq 7.14 with ``clutch_law: tanh``: the bias has the sign of omega4 - omega3 for any
    T_mag >= 0; the smooth law tends to the exact T_mag sgn(omega4 - omega3) as eps_dw -> 0."""
    opt = _models(car, "optimal", SETTINGS.model_copy(update={"clutch_law": "tanh"}))
    rng = np.random.default_rng(3)
    for dw in rng.uniform(-2.0, 2.0, 20):
        z = _state(opt, dw=dw)
        T = float(opt.outputs(z, np.zeros(3), 0.0,
                              opt.parameters.pack(friction=1.0, eps_dw=0.05))[1])
        assert T * dw <= 0.0
        T_sharp = float(opt.outputs(z, np.zeros(3), 0.0,
                                    opt.parameters.pack(friction=1.0, eps_dw=1e-4))[1])
        if abs(dw) > 0.01:
            assert T_sharp == pytest.approx(600.0 * np.sign(-dw), rel=1e-6)


def test_stick_slip_law_sticks_within_capacity_and_slips_at_it(car):
    """The default clutch law (ocp/problem.py stick_slip_bias): with the wheels together and
    the locking need within the capacity the bias is the exact locked one (equal driven-wheel
    accelerations, as the locked mode); the bias never exceeds the capacity; far into a slip
    it is the Coulomb value -T_cap sgn(dw) (Eq 7.14)."""
    from lsd_ocp.ocp.problem import EPS_CLIP_NM, stick_slip_bias

    opt = _models(car, "optimal", SETTINGS)
    locked = _models(car, "locked", SETTINGS)
    J_w = opt.transient.car.vehicle.wheel_inertia
    kap, p = 1 / 30.0, opt.parameters.pack(friction=1.0, eps_dw=0.05)
    assert locked.parameters.names == opt.parameters.names  # the same car parameters
    zl = _state(locked)
    T_need = float(locked.outputs(zl, np.zeros(2), kap, p)[1])
    for T_mag in (abs(T_need) + 300.0, 4000.0):
        z = _state(opt, dw=0.0)
        z[opt.index("T_mag")] = T_mag
        T = float(opt.outputs(z, np.zeros(3), kap, p)[1])
        # the smooth clip is exact to EPS_CLIP^2 / (4 margin) well inside the capacity
        tol = EPS_CLIP_NM**2 / (4 * (T_mag - abs(T_need))) + 1e-9
        assert T == pytest.approx(T_need, abs=tol)
        dz = np.array(opt.rhs(z, np.zeros(3), kap, p)[0]).ravel()
        Sf = float(opt.rhs(z, np.zeros(3), kap, p)[1])
        # equal driven-wheel accelerations up to that torque error
        assert abs(dz[opt.index("omega3")] - dz[opt.index("omega4")]) * J_w / Sf <= tol * 1.01
    rng = np.random.default_rng(5)
    for _ in range(50):
        need, dw, cap = rng.uniform(-3000, 3000), rng.uniform(-5, 5), rng.uniform(0, 2500)
        T = float(stick_slip_bias(need, dw, cap, J_w))
        assert abs(T) <= cap + EPS_CLIP_NM
    for dw in (-50.0, 50.0):
        T = float(stick_slip_bias(800.0, dw, 1000.0, J_w))
        assert T == pytest.approx(-1000.0 * np.sign(dw), abs=EPS_CLIP_NM)


def test_distance_domain_rates(car):
    """Eq 7.19-7.20: dz/ds = (dz/dt) Sf, with Sf = (1 - n kappa)/(U cos psi - V sin psi)."""
    opn = _models(car, "open", SETTINGS)
    z = _state(opn)
    kap = 1 / 30.0
    Sf = float(opn.rhs(z, np.zeros(2), kap, [1.0, 0.05])[1])
    zz = dict(zip(opn.z_names, z, strict=True))
    expect = (1 - zz["n"] * kap) / (zz["U"] * np.cos(zz["psi"]) - zz["V"] * np.sin(zz["psi"]))
    assert Sf == pytest.approx(expect, rel=1e-12)
    w = np.array([0.3, 2000.0])
    dz = np.array(opn.rhs(z, w, kap, [1.0, 0.05])[0]).ravel()
    assert dz[opn.index("delta")] == pytest.approx(0.3 * Sf, rel=1e-12)
    assert dz[opn.index("gamma_t")] == pytest.approx(2000.0 * Sf, rel=1e-12)


def test_functions_have_no_free_symbols(car):
    for mode in ("open", "locked", "optimal"):
        m = _models(car, mode, SETTINGS)
        for f in (m.rhs, m.outputs, m.load_residual):
            assert not f.has_free()
            assert isinstance(f, ca.Function)


def test_jit_and_virtual_backends_agree(car):
    """The compiled point model (derivatives: jit) and CasADi's virtual machine give the same
    values and Jacobians (agreement of two evaluation paths)."""
    from lsd_ocp.ocp.backend import compiler_available

    assert compiler_available(), "a C compiler is needed for the jit back end"
    mj = _models(car, "optimal", SETTINGS.model_copy(update={"derivatives": "jit"}))
    mv = _models(car, "optimal", SETTINGS.model_copy(update={"derivatives": "virtual"}))
    assert mj is not mv
    z, w, kap = _state(mv, dw=0.3), np.array([0.1, 500.0, 20.0]), 1 / 30.0
    p = mv.parameters.pack(friction=1.0, eps_dw=0.05)
    for a, b in zip(mj.rhs(z, w, kap, p), mv.rhs(z, w, kap, p), strict=True):
        assert np.allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12)
    Jj = np.array(mj.rhs.jacobian()(z, w, kap, p, *mj.rhs(z, w, kap, p))[0])
    Jv = np.array(mv.rhs.jacobian()(z, w, kap, p, *mv.rhs(z, w, kap, p))[0])
    assert np.allclose(Jj, Jv, rtol=1e-10, atol=1e-10)


def test_auto_backend_falls_back_without_a_compiler(monkeypatch):
    from lsd_ocp.ocp import backend

    backend.compiler_available.cache_clear()
    monkeypatch.setattr(backend.shutil, "which", lambda _name: None)
    try:
        assert backend.resolve("auto") == "virtual"
        with pytest.raises(ValueError, match="C compiler"):
            backend.resolve("jit")
        assert backend.resolve("expand") == "expand"
    finally:
        backend.compiler_available.cache_clear()


def test_wear_energy_closed_form():
    """Eq 7.39 with constant |Fx kappa| Fz/Fzref is linear in s."""
    s = np.linspace(0.0, 10.0, 11)
    W = wear_energy(s, np.full(11, 2000.0), np.full(11, -0.05), np.full(11, 4000.0), 2000.0)
    assert W == pytest.approx(2000.0 * 0.05 * 2.0 * s)


# --------------------------------------------------------------------------------------------
# Manoeuvres: Tables 7.2-7.3 in spirit
# --------------------------------------------------------------------------------------------
def _solve_all(track_name):
    cfg, _ = load_lap_config(ROOT / "tracks" / f"{track_name}.yaml")
    track = cfg.source.build(cfg.name)
    out = {}
    for mode in ("locked", "optimal", "open"):  # optimal reuses the locked solution
        out[mode] = solve_transient(cfg.vehicle, track, SETTINGS, mode=mode)[0]
    return out


@pytest.fixture(scope="module")
def bend():
    return _solve_all("bend_90")


@pytest.fixture(scope="module")
def lane():
    return _solve_all("lane_change")


@pytest.mark.parametrize("which", ["bend", "lane"])
def test_open_locked_optimal(which, request):
    res = request.getfixturevalue(which)
    for mode, r in res.items():
        assert r.converged, f"{which} {mode}: {r.ipopt_status}"
    t_open, t_locked, t_opt = (res[m].lap_time for m in ("open", "locked", "optimal"))
    # Table 7.2: open 1.6 % slower than locked on the bend; Table 7.3: 1.9 % on the lane change
    assert 1.005 * t_locked <= t_open <= 1.03 * t_locked
    # the optimal LSD is no slower than locked (to solver tolerance)
    assert t_opt <= t_locked * (1 + 2e-4)


def test_optimal_gain_over_locked_is_small_on_both_manoeuvres(bend, lane):
    """Tables 7.2-7.3: the optimal LSD's gain over the locked axle is a small fraction of the
    open-locked difference (thesis: 0.014 % on the bend, 0.08 % on the lane change, against
    1.6-1.9 % for open).

    Not reproduced here: the thesis' larger gain on the lane change.  In this model the gain is
    at the 1e-4 level on both manoeuvres (bend +0.039 %, lane change +0.027 % at 3 m; +0.037 % /
    +0.027 % at 0.5 m), below what separates the local optima IPOPT finds (docs/ocp.md)."""
    for res in (bend, lane):
        t_open, t_locked, t_opt = (res[m].lap_time for m in ("open", "locked", "optimal"))
        gain = (t_locked - t_opt) / t_locked
        assert abs(gain) < 0.1 * (t_open - t_locked) / t_locked


def test_braking_bias_is_understeer(bend):
    """Sec 7.2.1 / Fig 7.4d: under braking into the right-hand bend the bias is negative
    (towards the inner, right wheel): a stabilising understeer yaw moment N_diff < 0."""
    r = bend["optimal"]
    s, g, yaw = r["s"], r["gamma_t"], r["r"]
    braking = (g < 0.3 * g.min()) & (yaw > 0.1) & (s < 125.0)
    assert braking.sum() >= 3
    assert np.mean(r["N_diff"][braking]) < 0.0
    assert np.mean(r["T_bias"][braking]) < 0.0


def test_lock_state_and_wear_outputs(bend):
    r = bend["locked"]
    assert np.all(r["lock_state"] == 1)  # exact spool: dw = 0
    o = bend["open"]
    assert np.array_equal(o["lock_state"].astype(bool), np.abs(o["dw"]) < LOCK_THRESHOLD)
    assert np.all(np.abs(o["T_bias"]) < 1e-9)  # open: no bias
    for res in bend.values():
        W = res["wear_energy"]
        assert W.shape == (2, res["s"].size) and np.all(np.diff(W, axis=1) >= -1e-9)


def test_passive_never_faster_than_optimal(tmp_path):
    """A passive differential (the car's plate LSD, with its lag) is one admissible T_lock
    history: it cannot beat the optimal LSD (short bend, to keep the test fast)."""
    car, track = _load(_track_file(tmp_path, SHORT))
    t = {}
    for mode in ("locked", "optimal", "passive"):
        res = solve_transient(car, track, SETTINGS, mode=mode)[0]
        assert res.converged, f"{mode}: {res.ipopt_status}"
        t[mode] = res.lap_time
    assert t["passive"] >= t["optimal"] * (1 - 2e-4)
    assert t["optimal"] <= t["locked"] * (1 + 2e-4)
    # a friction clutch: the bias stays within the capacity and, where the wheels slip,
    # opposes the slip (Eq 7.14)
    from lsd_ocp.ocp.problem import EPS_CLIP_NM

    assert np.all(np.abs(res["T_bias"]) <= res["T_cap"] + EPS_CLIP_NM)
    slipping = np.abs(res["dw"]) > LOCK_THRESHOLD
    assert np.all(res["T_bias"][slipping] * res["dw"][slipping] <= 1e-6)
    assert np.all(res["T_cap_lag"] >= -1e-6)


# --------------------------------------------------------------------------------------------
# Discretisation and the model
# --------------------------------------------------------------------------------------------
def _open_time(car, track, **settings) -> tuple[float, object]:
    """Manoeuvre time [s] and problem of a converged open-diff solve from the simple guess."""
    res, prob, _ = solve_transient(car, track, TransientSettings(guess="simple", **settings),
                                   mode="open")
    assert res.converged, res.ipopt_status
    return res.lap_time, prob


def test_mesh_halving(tmp_path):
    car, track = _load(_track_file(tmp_path, SHORT))
    t = {step: _open_time(car, track, step=step)[0] for step in (2.0, 1.0)}
    assert abs(t[1.0] - t[2.0]) / t[1.0] < 2e-3


def test_collocation_degrees_agree(tmp_path):
    """Radau IIA with 2 and with 3 points per interval (order 3 and 5) on the same 2 m mesh give
    the same manoeuvre time to well within the mesh-halving tolerance (docs/ocp.md quotes the
    same agreement on the bend and Brands Hatch: 0.001 % and 0.005 %)."""
    car, track = _load(_track_file(tmp_path, SHORT))
    t = {}
    for degree in (2, 3):
        t[degree], prob = _open_time(car, track, step=2.0, degree=degree)
        assert prob.colloc.degree == degree
    assert abs(t[2] - t[3]) / t[3] < 5e-4


def test_mesh_sequence_reaches_the_direct_solution(tmp_path):
    """Solving on 4 m first and interpolating onto 2 m gives the 2 m solution of the direct
    solve (same time to solver tolerance); and a solution interpolated onto its own mesh is
    itself (guess_from_mesh round trip)."""
    from lsd_ocp.ocp.guess import guess_from_mesh
    from lsd_ocp.ocp.strategy import _solve

    car, track = _load(_track_file(tmp_path, SHORT))
    st = TransientSettings(step=2.0, guess="simple", mesh_sequence=[])
    res, prob, out, _ = _solve(car, track, st, "open", 1.0, lambda _m: None)
    seq = st.model_copy(update={"mesh_sequence": [4.0]})
    msgs: list[str] = []
    res_seq, prob_seq, _, _ = _solve(car, track, seq, "open", 1.0, msgs.append)
    assert res.converged and res_seq.converged
    assert prob_seq.N == prob.N and any("4 m mesh first" in m for m in msgs)
    assert res_seq.attrs["guess"] == "4 m solution"
    assert res_seq.lap_time == pytest.approx(res.lap_time, rel=2e-4)
    g = guess_from_mesh(prob, out.v, prob.s_nodes, prob.s_colloc, res.lap_time)
    Zn, Zc, W = (np.array(a) for a in prob.unpack(out.v))
    assert np.allclose(g["Zn"], Zn) and np.allclose(g["Zc"], Zc) and np.allclose(g["W"], W)


def test_straight_matches_forward_integration(tmp_path):
    """Straight line from a given 20 m/s start: the OCP's time equals a forward integration of
    the same model (in time) driven by the OCP's controls."""
    car, track = _load(_track_file(tmp_path, [{"straight": 80}], name="straight"))
    st = TransientSettings(step=1.0, guess="simple", initial="given", initial_speed=20.0)
    res, _, _ = solve_transient(car, track, st, mode="open")
    assert res.converged, res.ipopt_status
    tm = _models(car, "open", st).transient
    t_n = res["t"]
    x0 = [res[k][0] for k in ("U", "V", "r", "omega1", "omega2", "omega3", "omega4",
                              "Fz1", "Fz2", "Fz3", "Fz4")] + [0.0, res["n"][0], res["psi"][0]]
    f = tm.function

    def rhs(t, x):
        u = [np.interp(t, t_n, res["delta"]), np.interp(t, t_n, res["gamma_t"]), 0.0]
        return np.array(f(x=x, u=u, kappa_track=0.0, friction=1.0)["xdot"]).ravel()

    def reach(t, x):
        return x[11] - track.length

    reach.terminal = True
    sim = solve_ivp(rhs, (0.0, 2 * t_n[-1]), x0, method="LSODA", events=reach, rtol=1e-8,
                    atol=1e-8)
    t_sim = float(sim.t_events[0][0])
    assert t_sim == pytest.approx(res.lap_time, rel=5e-3)
    assert sim.y_events[0][0][0] == pytest.approx(res["U"][-1], rel=5e-3)
    # straight-line acceleration at the power limit (Eq 7.12) for most of the run
    assert np.median(res["power"] / car.limits.max_power) > 0.95


# --------------------------------------------------------------------------------------------
# The job: files, round trip, failure
# --------------------------------------------------------------------------------------------
def test_job_writes_file_and_round_trips(tmp_path):
    path = _track_file(tmp_path, SHORT)
    out = tmp_path / "out" / "short.h5"
    job = run_transient(path, diff="open", output=out,
                        settings=TransientSettings(step=2.0, guess="simple"))
    assert job.converged and out.exists()
    # the HDF5 and the map, traces, wear and mesh PNGs
    assert {p.suffix for p in job.files} == {".h5", ".png"} and len(job.files) == 5
    rf = results.read(out)
    grp, attrs = rf.groups[GROUP], rf.group_attrs[GROUP]
    back = from_group(grp, attrs)
    assert back.lap_time == pytest.approx(job.lap_time) and back.converged
    assert attrs["ipopt_status"] == job.ipopt_status and attrs["iterations"] == job.iterations
    for name in ("s", "t", "U", "V", "r", "omega1", "omega4", "Fz1", "n", "psi", "delta",
                 "gamma_t", "T_bias", "kappa", "lock_state", "wear_energy"):
        assert name in grp
    assert grp["U"].units == "m/s" and grp["wear_energy"].units == "J"
    assert "vehicle" in rf.attrs["config_yaml"]
    assert np.allclose(back["t"], job.result["t"])


def test_job_failure_writes_unconverged_file(tmp_path):
    path = _track_file(tmp_path, SHORT)
    out = tmp_path / "fail.h5"
    st = TransientSettings(step=2.0, guess="simple", ipopt=IpoptSettings(max_iter=2))
    with pytest.raises(SolverError, match="did not converge"):
        run_transient(path, diff="open", output=out, settings=st)
    rf = results.read(out)
    assert rf.group_attrs[GROUP]["converged"] is False or not rf.group_attrs[GROUP]["converged"]
    assert "Maximum" in rf.group_attrs[GROUP]["ipopt_status"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_line_qp_agrees_with_dense_bvls_on_the_bend():
    """The sparse QP (IPOPT) and scipy's dense bounded-variable least squares give the same
    minimum (two methods; the offsets differ by millimetres along the flat directions)."""
    from scipy.optimize import lsq_linear

    from lsd_ocp.ocp.guess import bounded_least_squares, line_problem

    cfg, _ = load_lap_config(ROOT / "tracks" / "bend_90.yaml")
    _, kap, _, A, lo, hi = line_problem(cfg.source.build(cfg.name))
    ref = lsq_linear(A.toarray(), -kap, bounds=(lo, hi), method="bvls").x
    x = bounded_least_squares(A, -kap, lo, hi)

    def cost(v):
        return float(np.sum((A @ v + kap) ** 2))

    assert cost(x) == pytest.approx(cost(ref), rel=1e-6)
    assert np.abs(x - ref).max() < 0.02  # m


def test_line_qp_satisfies_kkt_on_a_full_circuit():
    """Norisring (closed, 2 296 samples): the bounded least-squares optimum satisfies its KKT
    conditions — zero gradient inside the bounds, gradient pointing out of an active bound."""
    from lsd_ocp.ocp.guess import bounded_least_squares, line_problem

    cfg, _ = load_lap_config(ROOT / "tracks" / "norisring.yaml")
    _, kap, _, A, lo, hi = line_problem(cfg.source.build(cfg.name))
    x = bounded_least_squares(A, -kap, lo, hi)
    grad = 2 * A.T @ (A @ x + kap)
    tol = 1e-5 * np.abs(2 * A.T @ kap).max()  # 1e-5 of the gradient at the centreline
    at_lo, at_hi = x <= lo + 1e-4, x >= hi - 1e-4  # within 0.1 mm of an edge
    free = ~(at_lo | at_hi)
    assert at_lo.any() and at_hi.any() and free.sum() > 0.5 * x.size
    assert np.all(np.abs(grad[free]) <= tol)
    assert np.all(grad[at_lo] >= -tol) and np.all(grad[at_hi] <= tol)


def test_min_curvature_line_stays_inside_and_flattens_the_bend():
    """The minimum-curvature guess line respects the edges (with its margin) and lowers the
    bend's peak curvature below the centreline's 1/30 m^-1 by using the width (the line's
    radius grows: a larger radius is the point of a racing line)."""
    from lsd_ocp.ocp.guess import LINE_MARGIN, min_curvature_line

    cfg, _ = load_lap_config(ROOT / "tracks" / "bend_90.yaml")
    track = cfg.source.build(cfg.name)
    n, psi, kap, s_line = min_curvature_line(track)
    assert np.all(n <= track.width_right_at(track.s) - LINE_MARGIN + 1e-9)
    assert np.all(n >= -track.width_left_at(track.s) + LINE_MARGIN - 1e-9)
    assert np.abs(kap).max() < 0.8 / 30.0
    # it uses the width: outside (-) on entry, inside (+) at the apex of the right-hand bend
    assert n.min() < -3.0 and n.max() > 1.5
    assert np.all(np.diff(s_line) > 0) and np.all(np.abs(psi) < 0.5)
