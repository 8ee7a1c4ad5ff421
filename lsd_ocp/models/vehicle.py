"""The 7-DOF vehicle model of thesis Chapter 4 (Eq 4.1-4.46), built from tyre and diff Functions.

States ``x = [U, V, r, omega_1..omega_4] + diff states``; inputs ``u = [delta, throttle, brake]
+ diff inputs`` (``bias="model"``) or ``+ [T_bias]`` (``bias="input"``).  The thesis' single
longitudinal control is ``u_tb = throttle - brake``.  The quasi-static load transfer takes the
accelerations ``a_lt = [a_x, a_y]`` as an input (see :func:`build_vehicle`).

Axes are SAE (x forward, y right, z down, yaw rate ``r`` positive clockwise seen from above,
steer ``delta`` positive to the right); wheels are 1 FL, 2 FR, 3 RL, 4 RR.  The models are for
forward driving: the wheel-centre forward speeds ``U_n`` must stay positive (the slip
denominators are floored smoothly at :data:`U_MIN_SLIP`).  See ``docs/vehicle.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import casadi as ca
import numpy as np

from lsd_ocp.models.loads import LoadParams, load_params, normal_loads
from lsd_ocp.models.powertrain import (
    Powertrain,
    brake_torques,
    diff_input_torque,
    driven_axle_accelerations,
    engine_speed,
    engine_torque,
    gear_ratio,
    powertrain_params,
)
from lsd_ocp.smooth import EPS_SPEED, smooth_max

#: Floor on the wheel-centre forward speed in the slip definitions, m/s (smoothed with
#: ``EPS_SPEED``).  The models are for forward driving; the floor only keeps iterates finite.
U_MIN_SLIP = 1.0

__all__ = [
    "U_MIN_SLIP",
    "ChassisParams",
    "VehicleModel",
    "build_vehicle",
    "build_vehicle_from_config",
    "chassis_forces",
    "chassis_params",
    "diff_yaw_moment",
    "drag_force",
    "slips",
    "wheel_velocities",
]


# --------------------------------------------------------------------------------------------
# Pure models
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChassisParams:
    """SI chassis parameters of the planar model.

    Attributes
    ----------
    m, I_zz : float
        Mass [kg] and yaw inertia [kg m^2].
    a, b : float
        CG to front / rear axle [m].
    t_f, t_r : float
        Front / rear track [m].
    R_f, R_r : float
        Front / rear rolling radius [m].
    J_w : float
        Wheel inertia [kg m^2].
    C_d, rho, A_f : float
        Drag coefficient [-], air density [kg/m^3], frontal area [m^2].
    """

    m: float
    I_zz: float
    a: float
    b: float
    t_f: float
    t_r: float
    R_f: float
    R_r: float
    J_w: float
    C_d: float
    rho: float
    A_f: float

    @property
    def radii(self) -> list[float]:
        """Rolling radius of each wheel (FL, FR, RL, RR) [m]."""
        return [self.R_f, self.R_f, self.R_r, self.R_r]


def chassis_params(car, **values: Any) -> ChassisParams:
    """Collect :class:`ChassisParams` from a :class:`~lsd_ocp.config.car.CarConfig`.

    ``values`` replace fields by name (SI; numbers or CasADi symbols), e.g. ``m=m_sym`` for the
    transient OCP's car parameters (:func:`lsd_ocp.models.transient.transient_params`).
    """
    ch, ae = car.vehicle, car.aero
    p = ChassisParams(
        m=ch.mass, I_zz=ch.yaw_inertia, a=ch.a, b=ch.b, t_f=ch.track_front, t_r=ch.track_rear,
        R_f=ch.rolling_radius_front, R_r=ch.rolling_radius_rear, J_w=ch.wheel_inertia,
        C_d=ae.drag_coefficient, rho=ae.air_density, A_f=ae.frontal_area,
    )
    return replace(p, **values) if values else p


def wheel_velocities(U, V, r, p: ChassisParams) -> tuple[list, list]:
    """Wheel-centre velocities in body axes, Eq 4.38-4.41 [m/s].

    ``U_{1,2} = U +/- r t_f / 2``, ``U_{3,4} = U +/- r t_r / 2`` (left wheels at ``y = -t/2``
    move faster in a right turn), ``V_{1,2} = V + a r``, ``V_{3,4} = V - b r``.
    """
    Un = [U + r * p.t_f / 2.0, U - r * p.t_f / 2.0, U + r * p.t_r / 2.0, U - r * p.t_r / 2.0]
    Vn = [V + p.a * r, V + p.a * r, V - p.b * r, V - p.b * r]
    return Un, Vn


def slips(U, V, r, omega, delta, p: ChassisParams) -> tuple[list, list]:
    """Longitudinal slip and slip angle at each wheel, Eq 4.42-4.45 with Eq 5.10 [-, rad].

    ``kappa_n = (R_n omega_n - U_n) / U_n`` (Eq 5.10: positive when driving) and
    ``alpha_n = delta_n - atan(V_n / U_n)`` (the negative of Eq 4.44-4.45, so that a positive
    slip angle gives a positive force along +y); ``delta_n = delta`` at the front, 0 at the rear.
    ``U_n`` in the denominators is floored smoothly at :data:`U_MIN_SLIP` (forward driving only).

    Parameters
    ----------
    U, V, r : symbol
        Body velocities [m/s] and yaw rate [rad/s] (SAE).
    omega : sequence of 4 symbols
        Wheel speeds [rad/s].
    delta : symbol
        Road-wheel steer angle [rad], positive to the right.
    p : ChassisParams
        Parameters.
    """
    Un, Vn = wheel_velocities(U, V, r, p)
    steer = [delta, delta, 0.0, 0.0]
    kappa, alpha = [], []
    for n in range(4):
        u_safe = smooth_max(Un[n], U_MIN_SLIP, EPS_SPEED)
        kappa.append((p.radii[n] * omega[n] - Un[n]) / u_safe)
        alpha.append(steer[n] - ca.atan(Vn[n] / u_safe))
    return kappa, alpha


def drag_force(U, p: ChassisParams):
    """Aerodynamic drag ``F_drag = 0.5 C_d rho A_f U^2`` [N], Eq 4.46 (forward driving)."""
    return 0.5 * p.C_d * p.rho * p.A_f * U * U


def chassis_forces(Fx, Fy, delta, F_drag, p: ChassisParams):
    """Resultant body-axis forces and yaw moment, right-hand sides of Eq 4.1-4.3.

    ``F_X = cos(delta)(F_x1 + F_x2) - sin(delta)(F_y1 + F_y2) + F_x3 + F_x4 - F_drag``,
    ``F_Y = sin(delta)(F_x1 + F_x2) + cos(delta)(F_y1 + F_y2) + F_y3 + F_y4``,
    ``M_z = (cos(delta)(F_x1 - F_x2) - sin(delta)(F_y1 - F_y2)) t_f / 2 + (F_x3 - F_x4) t_r / 2
    + a (sin(delta)(F_x1 + F_x2) + cos(delta)(F_y1 + F_y2)) - b (F_y3 + F_y4)``.

    The front track term carries ``F_y1 - F_y2`` (moment of the body-x components of wheels at
    ``y = -/+ t_f / 2``); the thesis prints ``F_y1 + F_y2`` (typo, see ``docs/vehicle.md``).

    Parameters
    ----------
    Fx, Fy : sequence of 4 symbols
        Tyre forces in wheel axes [N] (Fx forward, Fy to the right of the wheel).
    delta : symbol
        Front steer angle [rad].
    F_drag : symbol
        Drag force [N] acting rearwards.
    p : ChassisParams
        Parameters.

    Returns
    -------
    tuple
        ``(F_X, F_Y, M_z)`` [N, N, Nm]; ``m a_x = F_X``, ``m a_y = F_Y``, ``I_zz r_dot = M_z``.
    """
    c, s = ca.cos(delta), ca.sin(delta)
    fx_f, fy_f = Fx[0] + Fx[1], Fy[0] + Fy[1]
    F_X = c * fx_f - s * fy_f + Fx[2] + Fx[3] - F_drag
    F_Y = s * fx_f + c * fy_f + Fy[2] + Fy[3]
    M_z = (
        (c * (Fx[0] - Fx[1]) - s * (Fy[0] - Fy[1])) * p.t_f / 2.0
        + (Fx[2] - Fx[3]) * p.t_r / 2.0
        + p.a * (s * fx_f + c * fy_f)
        - p.b * (Fy[2] + Fy[3])
    )
    return F_X, F_Y, M_z


def diff_yaw_moment(T_bias, track: float, radius: float):
    """Differential yaw moment, Eq 6.7: ``N_diff = T_bias t / (2 R)`` [Nm].

    ``T_bias = T_left - T_right`` [Nm] is the full left/right torque difference (the Chapter 4
    ``T_lock``), ``t`` and ``R`` the driven axle's track and rolling radius [m].  SAE sign: a
    positive ``N_diff`` turns the car clockwise (to the right), so it is an oversteer moment in a
    right turn (``r > 0``) and an understeer moment in a left turn.
    """
    return T_bias * track / (2.0 * radius)


# --------------------------------------------------------------------------------------------
# Assembled model
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VehicleModel:
    """A built 7-DOF model.

    Attributes
    ----------
    function : casadi.Function
        ``"vehicle"``: inputs ``x, u, a_lt, friction``; outputs listed in :data:`VEHICLE_OUTPUTS`.
    x_names, u_names : tuple of str
        Names of the states and inputs.
    x_scale, u_scale : numpy.ndarray
        Nominal magnitudes for NLP scaling.
    x_units, u_units : tuple of str
        Units of the states and inputs.
    layout : str
        Driven axle, ``"rwd"`` or ``"fwd"``.
    bias : str
        ``"model"`` or ``"input"``.
    diff : Any
        The :class:`~lsd_ocp.models.differential.DiffModel` used.
    car : Any
        The :class:`~lsd_ocp.config.car.CarConfig` used.
    driven : tuple of int
        Zero-based indices (left, right) of the driven wheels.
    """

    function: ca.Function
    x_names: tuple[str, ...]
    u_names: tuple[str, ...]
    x_scale: np.ndarray
    u_scale: np.ndarray
    x_units: tuple[str, ...]
    u_units: tuple[str, ...]
    layout: str
    bias: str
    diff: Any = field(repr=False)
    car: Any = field(repr=False)
    driven: tuple[int, int] = (2, 3)

    @property
    def n_x(self) -> int:
        """Number of states."""
        return len(self.x_names)

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return len(self.u_names)


#: Output names of the ``"vehicle"`` Function, in order.
VEHICLE_OUTPUTS = (
    "xdot", "ax", "ay", "Fz", "kappa", "alpha", "Fx", "Fy", "T_drive", "T_brake", "T_in",
    "T_bias", "T_cap", "omega_e", "T_e", "G_r", "F_drag", "N_diff", "Mz",
)

_CHASSIS_X = ("U", "V", "r", "omega1", "omega2", "omega3", "omega4")
_CHASSIS_X_UNITS = ("m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s")
_CHASSIS_X_SCALE = (30.0, 3.0, 0.5, 100.0, 100.0, 100.0, 100.0)
#: Nominal bias torque for scaling [Nm].
T_BIAS_SCALE = 1000.0


def _diff_scales(values: Any, lb: Any = None, ub: Any = None) -> list[float]:
    """Order-of-magnitude scales from nominal values or bounds (1 where nothing is known)."""
    out = []
    n = len(np.atleast_1d(values)) if values is not None else len(np.atleast_1d(lb))
    v = np.atleast_1d(values if values is not None else np.zeros(n)).astype(float)
    lo = np.atleast_1d(lb if lb is not None else np.zeros(n)).astype(float)
    hi = np.atleast_1d(ub if ub is not None else np.zeros(n)).astype(float)
    for i in range(n):
        cands = [abs(c) for c in (v[i], lo[i], hi[i]) if np.isfinite(c)]
        out.append(max([*cands, 1.0]))
    return out


def build_vehicle(car, tyre: ca.Function, diff, *, bias: Literal["model", "input"] = "model",
                  symbolic: Literal["SX", "MX"] = "SX") -> VehicleModel:
    """Assemble the 7-DOF model of Chapter 4 into one ``casadi.Function`` named ``"vehicle"``.

    Parameters
    ----------
    car : CarConfig
        Validated car configuration.
    tyre : casadi.Function
        ``"tyre"`` with scalar inputs ``kappa, alpha, Fz, friction`` and outputs ``Fx, Fy``;
        evaluated on all four corners with ``tyre.map(4)``.
    diff : DiffModel
        Differential model whose ``function`` has inputs ``T_in, dw, x, u`` and outputs
        ``T_bias, T_cap, xdot``; called once, on the driven axle.
    bias : {"model", "input"}
        ``"model"``: ``T_bias`` comes from the differential law and ``u`` carries the diff's
        inputs.  ``"input"``: ``T_bias`` [Nm] is the last entry of ``u`` (optimal-LSD problems,
        or an exactly locked axle whose problem adds ``omega_left = omega_right``); the diff
        must then be quasi-static and passive (``n_x = n_u = 0``) and only reports ``T_cap``.
    symbolic : {"SX", "MX"}
        Symbol type used to build the Function (SX is faster; MX if a sub-Function needs it).

    Returns
    -------
    VehicleModel
        The Function and its layout.  Function inputs:

        - ``x`` (7 + diff.n_x): ``U`` [m/s], ``V`` [m/s], ``r`` [rad/s], ``omega1..4`` [rad/s],
          then the diff's states;
        - ``u`` (3 + diff.n_u or 4): ``delta`` [rad], ``throttle`` [0..1], ``brake`` [0..1],
          then the diff's inputs or ``T_bias`` [Nm];
        - ``a_lt`` (2): ``[a_x, a_y]`` [m/s^2] used by the quasi-static load transfer
          (Eq 4.5-4.11 with ``U_dot -> a_x`` and ``U r -> a_y``);
        - ``friction`` (1): the road friction scale λμ (Sec 7.3.1) [-].

        Outputs (wheel vectors in order FL, FR, RL, RR): ``xdot``; ``ax = U_dot - V r`` and
        ``ay = V_dot + U r`` [m/s^2] (Eq 4.1-4.2); ``Fz`` [N]; ``kappa`` [-]; ``alpha`` [rad];
        ``Fx``, ``Fy`` [N] (wheel axes); ``T_drive`` [Nm]; ``T_brake`` [Nm] (opposing rotation);
        ``T_in`` [Nm] (diff input); ``T_bias = T_left - T_right`` [Nm]; ``T_cap`` [Nm];
        ``omega_e`` [rad/s] (Eq 4.13, before clamping); ``T_e`` [Nm]; ``G_r`` [-];
        ``F_drag`` [N]; ``N_diff`` [Nm] (Eq 6.7, SAE); ``Mz`` [Nm] (total yaw moment).

    Notes
    -----
    The load transfer takes ``a_lt`` as an input instead of the model's own accelerations, which
    would form an algebraic loop with the tyre forces.  A quasi-static problem passes its target
    accelerations; a time simulation closes the loop with the algebraic equation
    ``a_lt = (ax, ay)``.
    """
    if bias not in ("model", "input"):
        raise ValueError(f"bias must be 'model' or 'input', got {bias!r}")
    if symbolic not in ("SX", "MX"):
        raise ValueError(f"symbolic must be 'SX' or 'MX', got {symbolic!r}")
    n_xd, n_ud = int(diff.n_x), int(diff.n_u)
    if bias == "input" and (n_xd or n_ud):
        raise ValueError(
            "bias='input' needs a quasi-static passive differential (no states, no inputs); "
            f"got kind {getattr(diff, 'kind', '?')!r} with n_x={n_xd}, n_u={n_ud}"
        )
    cp = chassis_params(car)
    lp = load_params(car)
    pt = powertrain_params(car)
    S = ca.SX if symbolic == "SX" else ca.MX

    n_u = 3 + (n_ud if bias == "model" else 1)
    x = S.sym("x", 7 + n_xd)
    u = S.sym("u", n_u)
    a_lt = S.sym("a_lt", 2)
    friction = S.sym("friction", 1)
    outs = _vehicle_equations(x, u, a_lt, friction, cp, lp, pt, tyre, diff, bias)
    f = ca.Function("vehicle", [x, u, a_lt, friction], [outs[k] for k in VEHICLE_OUTPUTS],
                    ["x", "u", "a_lt", "friction"], list(VEHICLE_OUTPUTS))
    if f.has_free():
        raise RuntimeError(f"vehicle Function has free symbols: {f.get_free()}")

    xd_names = tuple(f"diff_{s}" for s in getattr(diff, "x_names", [f"x{i}" for i in range(n_xd)]))
    ud_names = tuple(f"diff_{s}" for s in getattr(diff, "u_names", [f"u{i}" for i in range(n_ud)]))
    x_scale = list(_CHASSIS_X_SCALE) + (
        _diff_scales(getattr(diff, "x0", None)) if n_xd else []
    )
    if bias == "model":
        u_names = ("delta", "throttle", "brake", *ud_names)
        u_units = ("rad", "-", "-", *getattr(diff, "u_units", ["?"] * n_ud))
        u_scale = [0.1, 1.0, 1.0] + (
            _diff_scales(None, getattr(diff, "u_lb", None), getattr(diff, "u_ub", None))
            if n_ud else []
        )
    else:
        u_names = ("delta", "throttle", "brake", "T_bias")
        u_units = ("rad", "-", "-", "Nm")
        u_scale = [0.1, 1.0, 1.0, T_BIAS_SCALE]
    return VehicleModel(
        function=f,
        x_names=_CHASSIS_X + xd_names,
        u_names=u_names,
        x_scale=np.asarray(x_scale, dtype=float),
        u_scale=np.asarray(u_scale, dtype=float),
        x_units=_CHASSIS_X_UNITS + tuple(getattr(diff, "x_units", ["?"] * n_xd)),
        u_units=u_units,
        layout=pt.layout,
        bias=bias,
        diff=diff,
        car=car,
        driven=pt.driven,
    )


def _vehicle_equations(x, u, a_lt, friction, cp: ChassisParams, lp: LoadParams, pt: Powertrain,
                       tyre: ca.Function, diff, bias: str) -> dict:
    """Symbolic 7-DOF equations; returns a dict of named outputs (see :func:`build_vehicle`)."""
    U, V, r = x[0], x[1], x[2]
    omega = [x[3 + n] for n in range(4)]
    x_d = x[7:]
    delta, throttle, brake = u[0], u[1], u[2]
    il, ir = pt.driven
    R_d = cp.radii[il]
    t_d = cp.t_r if pt.layout == "rwd" else cp.t_f

    # Normal loads (Eq 4.4-4.11 with a_lt, downforce, smooth lift floor)
    Fz = normal_loads(a_lt[0], a_lt[1], U, lp)
    # Slips (Eq 4.38-4.45, 5.10) and tyre forces on all corners
    kappa, alpha = slips(U, V, r, omega, delta, cp)
    tyre4 = tyre.map(4)
    res = tyre4(kappa=ca.horzcat(*kappa), alpha=ca.horzcat(*alpha), Fz=ca.horzcat(*Fz),
                friction=ca.repmat(friction, 1, 4))
    Fx = [res["Fx"][n] for n in range(4)]
    Fy = [res["Fy"][n] for n in range(4)]

    # Powertrain (Eq 4.13-4.17, 3.1-3.4)
    G_r = gear_ratio(U, pt.ratios, pt.shift_speeds, pt.shift_gain)
    omega_e = engine_speed(omega[il], omega[ir], G_r)
    T_e = engine_torque(throttle, omega_e, pt.curve, pt.omega_lo, pt.omega_hi)
    T_b = brake_torques(brake, omega, pt.T_bmax, pt.front_bias)
    T_in = diff_input_torque(T_e, G_r, T_b[il], T_b[ir])

    # Differential (called once)
    dw = omega[il] - omega[ir]
    if bias == "model":
        u_d = u[3:]
    else:
        u_d = type(x)(0, 1)
    dres = diff.function(T_in=T_in, dw=dw, x=x_d, u=u_d)
    T_bias = dres["T_bias"] if bias == "model" else u[3]
    T_cap = dres["T_cap"]
    xdot_d = dres["xdot"]

    # Wheel dynamics: driven axle coupled through the engine inertia (Eq 4.18-4.30), undriven
    # wheels Eq 4.32-4.33
    wd_l, wd_r, T_l, T_r, _ = driven_axle_accelerations(
        T_e, G_r, T_bias, Fx[il], Fx[ir], T_b[il], T_b[ir], R_d, cp.J_w, pt.J_e
    )
    omega_dot = [None] * 4
    T_drive = [0.0] * 4
    omega_dot[il], omega_dot[ir] = wd_l, wd_r
    T_drive[il], T_drive[ir] = T_l, T_r
    for n in range(4):
        if n not in (il, ir):
            omega_dot[n] = (-Fx[n] * cp.radii[n] - T_b[n]) / cp.J_w

    # Chassis (Eq 4.1-4.3, 4.46)
    F_drag = drag_force(U, cp)
    F_X, F_Y, M_z = chassis_forces(Fx, Fy, delta, F_drag, cp)
    ax = F_X / cp.m
    ay = F_Y / cp.m
    xdot = ca.vertcat(ax + V * r, ay - U * r, M_z / cp.I_zz, *omega_dot, xdot_d)

    return {
        "xdot": xdot,
        "ax": ax,
        "ay": ay,
        "Fz": ca.vertcat(*Fz),
        "kappa": ca.vertcat(*kappa),
        "alpha": ca.vertcat(*alpha),
        "Fx": ca.vertcat(*Fx),
        "Fy": ca.vertcat(*Fy),
        "T_drive": ca.vertcat(*T_drive),
        "T_brake": ca.vertcat(*T_b),
        "T_in": T_in,
        "T_bias": T_bias,
        "T_cap": T_cap,
        "omega_e": omega_e,
        "T_e": T_e,
        "G_r": G_r,
        "F_drag": F_drag,
        "N_diff": diff_yaw_moment(T_bias, t_d, R_d),
        "Mz": M_z,
    }


def build_vehicle_from_config(car, *, dynamic_diff: bool = False,
                              bias: Literal["model", "input"] = "model",
                              symbolic: Literal["SX", "MX"] = "SX") -> VehicleModel:
    """Build the tyre and differential from ``car`` and assemble the 7-DOF model.

    Calls ``build_tyre_function(car.tyre)`` and ``build_differential(car.differential,
    dynamic=dynamic_diff)``, then :func:`build_vehicle`.
    """
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.tyre import build_tyre_function

    tyre = build_tyre_function(car.tyre)
    diff = build_differential(car.differential, dynamic=dynamic_diff)
    return build_vehicle(car, tyre, diff, bias=bias, symbolic=symbolic)
