"""The QSS GG-envelope NLP (thesis Sec 5.1, Eq 5.1-5.12, 5.18-5.20), built once per car.

Decision vector (each entry scaled to order one):

* ``delta`` road-wheel steer, ``V`` lateral velocity, ``r`` yaw rate;
* ``w1..w4`` wheel speeds as ``R omega / U`` (1 = free rolling at the CG speed);
* ``u_tb`` the thesis' throttle/brake control in [-1, 1] (throttle = max(u_tb, 0),
  brake = max(-u_tb, 0), smoothed with ``EPS_UNIT``);
* the differential's own inputs (the active clutch pressure, bounded at 200 bar, Eq 5.18-5.20)
  or, for a locked axle, the internal bias torque that keeps both wheels at one speed;
* ``rho`` the envelope radius.

Parameters :data:`GG_PARAMETERS` (``U``, ``theta``, ``ax_c``, ``friction``, read and packed by
name): speed, the direction in the (ax, ay) plane and the centre of the polar sweep
(``ax = ax_c + rho cos theta``, ``ay = rho sin theta``); with ``form="slice"`` the thesis'
fixed-ax form is used instead (``ax = ax_c``, ``ay = rho``, Eq 5.7-5.8).  Points A and B
(Eq 5.4-5.6) are the polar directions theta = 0 and pi about 0.

Equalities (Eq 5.9): a_x and a_y equal their targets (V-dot = 0, U r = ay), r-dot = 0, and each
wheel's slip ratio is steady (Eq 5.12, written as R w-dot - (1 + kappa) U-dot = 0 in m/s^2).
Inequalities (Eq 5.9): engine speed below the rev limit; the outside tyres on the rising side
of their lateral force curve (dFy/dalpha >= 0, which is the thesis' "peak slip angle
recomputed for load and combined slip"); sideslip within beta_max; inside wheel loads above
F_zmin.  The car is left/right symmetric, so only right-hand turns (ay >= 0) are solved.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from lsd_ocp.models.parameters import ParameterLayout
from lsd_ocp.qss.nlp import Problem
from lsd_ocp.smooth import EPS_UNIT, smooth_relu

#: Names of the per-point outputs of ``Problem.unpack`` (see :func:`build_gg_problem`).
POINT_OUTPUTS = (
    "ax",
    "ay",
    "delta",
    "V",
    "r",
    "omega",
    "throttle",
    "brake",
    "u_tb",
    "beta",
    "Fz",
    "kappa",
    "alpha",
    "Fx",
    "Fy",
    "T_in",
    "T_bias",
    "T_cap",
    "T_lock",
    "N_diff",
    "omega_e",
    "T_e",
    "diff_u",
)
POINT_UNITS = {
    "ax": "m/s^2",
    "ay": "m/s^2",
    "delta": "rad",
    "V": "m/s",
    "r": "rad/s",
    "omega": "rad/s",
    "throttle": "1",
    "brake": "1",
    "u_tb": "1",
    "beta": "rad",
    "Fz": "N",
    "kappa": "1",
    "alpha": "rad",
    "Fx": "N",
    "Fy": "N",
    "T_in": "N m",
    "T_bias": "N m",
    "T_cap": "N m",
    "T_lock": "N m",
    "N_diff": "N m",
    "omega_e": "rad/s",
    "T_e": "N m",
    "diff_u": "Pa",
}

#: Parameters of the GG NLP: speed U [m/s], polar direction theta [rad] (in the slice form:
#: unused), centre ax_c of the sweep (slice form: the fixed ax) [m/s^2], road friction scale
#: friction (λμ, Sec 7.3.1) [-].
GG_PARAMETERS = ParameterLayout((("U", 1), ("theta", 1), ("ax_c", 1), ("friction", 1)))


def build_gg_problem(
    vm,
    tyre: ca.Function,
    *,
    form: str = "polar",
    max_sideslip: float = np.radians(8.0),
    min_inside_load: float = 100.0,
    side: int = 1,
) -> Problem:
    """Build the GG NLP for the 7-DOF model ``vm`` (a ``VehicleModel`` with static diff).

    Parameters
    ----------
    vm : VehicleModel built with ``dynamic_diff=False`` (``bias="input"`` for a locked axle).
    tyre : the tyre Function (for the slope constraint dFy/dalpha of the outside tyres).
    form : ``"polar"`` or ``"slice"`` (see the module docstring).
    max_sideslip : beta_max [rad].  min_inside_load : F_zmin [N].
    side : +1 for right-hand turns (ay >= 0, the default), -1 for left-hand turns; the car is
        symmetric, so -1 exists to check that symmetry rather than assume it.
    """
    if side not in (1, -1):
        raise ValueError(f"side must be +1 or -1, got {side!r}")
    if form not in ("polar", "slice"):
        raise ValueError(f"form must be 'polar' or 'slice', got {form!r}")
    car = vm.car
    locked_exact = vm.bias == "input"
    if vm.n_x != 7:
        raise ValueError("the GG problem needs the static model (dynamic_diff=False)")
    R = np.array([car.vehicle.rolling_radius_front] * 2 + [car.vehicle.rolling_radius_rear] * 2)
    half_l = 0.5 * car.vehicle.l
    extra_names = list(vm.u_names[3:])
    extra_scale = np.asarray(vm.u_scale[3:], dtype=float)

    names = ["delta", "V", "r", "w1", "w2", "w3", "w4", "u_tb", *extra_names, "rho"]
    scale = np.r_[0.1, 2.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, extra_scale, 10.0]
    z = ca.SX.sym("z", len(names))
    layout = GG_PARAMETERS
    p = ca.SX.sym("p", layout.size)
    U, theta, ax_c, friction = (layout.get(p, name) for name in ("U", "theta", "ax_c", "friction"))
    w = z * scale
    delta, V, r = w[0], w[1], w[2]
    omega = w[3:7] * U / R
    u_tb = w[7]
    extra = w[8 : 8 + len(extra_names)]
    rho = w[-1]
    if form == "polar":
        ax_t, ay_t = ax_c + rho * ca.cos(theta), side * rho * ca.sin(theta)
    else:
        ax_t, ay_t = ax_c, side * rho

    throttle = smooth_relu(u_tb, EPS_UNIT)
    brake = smooth_relu(-u_tb, EPS_UNIT)
    x = ca.vertcat(U, V, r, omega)
    u = ca.vertcat(delta, throttle, brake, extra)
    out = vm.function(x=x, u=u, a_lt=ca.vertcat(ax_t, ay_t), friction=friction)
    xdot, kappa, alpha, Fz = out["xdot"], out["kappa"], out["alpha"], out["Fz"]
    Udot = ax_t + V * r

    g_eq = [out["ax"] - ax_t, xdot[1], U * r - ay_t, xdot[2] * half_l]
    g_names = ["ax", "Vdot", "Ur-ay", "rdot"]
    for n in range(4):
        g_eq.append(R[n] * xdot[3 + n] - (1 + kappa[n]) * Udot)
        g_names.append(f"wheel{n + 1}")
    if locked_exact:
        i, j = vm.driven
        g_eq.append((omega[i] - omega[j]) * R[i])
        g_names.append("locked")

    dfy = tyre.factory("dFy_dalpha", ["kappa", "alpha", "Fz", "friction"], ["jac:Fy:alpha"])
    outside, inside = ((0, 2), (1, 3)) if side == 1 else ((1, 3), (0, 2))
    # dFy/dalpha / Fz of each outside tyre: positive before the force peak.  (The slope of an
    # odd force curve is even in alpha, so the same test holds in left-hand turns.)
    slope = [dfy(kappa[n], alpha[n], Fz[n], friction) / Fz[n] for n in outside]
    engine_max = car.drivetrain.engine.max_speed
    g_in = [out["omega_e"] / engine_max, V / U, *slope, Fz[inside[0]] / 1e3, Fz[inside[1]] / 1e3]
    g_in_names = [
        "engine_speed",
        "sideslip",
        "slope_front_outside",
        "slope_rear_outside",
        "Fz_front_inside",
        "Fz_rear_inside",
    ]
    tb = np.tan(max_sideslip)
    lbg = np.r_[np.zeros(len(g_eq)), -np.inf, -tb, 0.0, 0.0, [min_inside_load / 1e3] * 2]
    ubg = np.r_[np.zeros(len(g_eq)), 1.0, tb, np.inf, np.inf, np.inf, np.inf]

    steer = car.limits.max_steer
    lb = np.r_[-steer, -30.0, -3.0, 0.3, 0.3, 0.3, 0.3, -1.0, _bounds(vm, 0), 0.0]
    ub = np.r_[steer, 30.0, 3.0, 2.0, 2.0, 2.0, 2.0, 1.0, _bounds(vm, 1), 40.0]

    T_bias = out["T_bias"]
    outputs = {
        "ax": ax_t,
        "ay": ay_t,
        "delta": delta,
        "V": V,
        "r": r,
        "omega": omega,
        "throttle": throttle,
        "brake": brake,
        "u_tb": u_tb,
        "beta": ca.atan2(V, U),
        "Fz": Fz,
        "kappa": kappa,
        "alpha": alpha,
        "Fx": out["Fx"],
        "Fy": out["Fy"],
        "T_in": out["T_in"],
        "T_bias": T_bias,
        "T_cap": out["T_cap"],
        "T_lock": ca.fabs(T_bias),
        "N_diff": out["N_diff"],
        "omega_e": out["omega_e"],
        "T_e": out["T_e"],
        "diff_u": extra if (len(extra_names) and not locked_exact) else ca.DM.zeros(1),
    }
    unpack = ca.Function(
        "gg_point", [z, p], [outputs[k] for k in POINT_OUTPUTS], ["z", "p"], list(POINT_OUTPUTS)
    )
    return Problem(
        z=z,
        p=p,
        f=-rho / 10.0,
        g=ca.vertcat(*g_eq, *g_in),
        lbz=lb / scale,
        ubz=ub / scale,
        lbg=lbg,
        ubg=ubg,
        z_names=tuple(names),
        p_names=layout.names,
        g_names=tuple(g_names + g_in_names),
        unpack=unpack,
        meta={
            "parameters": layout,
            "scale": scale,
            "form": form,
            "locked_exact": locked_exact,
            "n_extra": len(extra_names),
        },
    )


def _bounds(vm, which: int) -> np.ndarray:
    """Bounds of the extra inputs (diff inputs, or the locked axle's internal bias torque)."""
    if vm.bias == "input":
        return np.array([-1e5 if which == 0 else 1e5])
    diff = vm.diff
    if diff.n_u == 0:
        return np.zeros(0)
    return np.asarray(diff.u_lb if which == 0 else diff.u_ub, dtype=float)


def initial_guess(problem: Problem, U: float, ax: float, ay: float, wheelbase: float) -> np.ndarray:
    """A physically plausible start: kinematic steer, free-rolling wheels, matching u_tb."""
    scale = problem.meta["scale"]
    r = ay / U
    delta = wheelbase * ay / U**2 + 0.01 * np.sign(ay)
    u_tb = np.clip(ax / 8.0, -0.9, 0.9)
    slip = 0.02 * np.sign(ax)
    w = np.r_[
        delta,
        0.0,
        r,
        1.0,
        1.0,
        1.0 + slip,
        1.0 + slip,
        u_tb,
        np.zeros(problem.meta["n_extra"]),
        max(np.hypot(ax, ay), 1.0),
    ]
    return np.clip(w / scale, problem.lbz, problem.ubz)
