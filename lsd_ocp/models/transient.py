"""The transient vehicle model of thesis Chapter 7 (Eq 7.1-7.8, 7.19-7.20) in track coordinates.

Fourteen states ``x = [U, V, r, omega_1..omega_4, F_z1..F_z4, s_t, n, psi]`` (Eq 7.7) and three
controls ``u = [delta, gamma_t, T_bias]`` (Eq 7.8).  Compared with the 7-DOF model of
:mod:`lsd_ocp.models.vehicle`:

- each normal load lags its quasi-static value with ``tau_z F_z_dot + F_z = F_zss`` (Eq 7.1),
  where ``F_zss`` is Eq 4.8-4.11 evaluated with the accelerations of the current tyre forces
  (no algebraic loop: the tyres see the lagged loads);
- there is no engine, gearbox or brake model: ``gamma_t`` [Nm] is the total wheel torque,
  positive driving and negative braking, split front/rear by ``k_p`` (Eq 7.2-7.3);
- the driven-axle bias ``T_bias = T_left - T_right`` [Nm] is a control
  (``T_bias = 2 T_lock`` of Eq 7.3);
- the position on the track is tracked in curvilinear coordinates (Eq 7.4-7.6).

Axes are SAE; ``n`` is the lateral offset from the centreline, positive to the RIGHT, ``psi``
the heading relative to the centreline tangent, positive clockwise (like ``r``), and the track
curvature ``kappa_track`` is positive for RIGHT-hand turns.  With these signs Eq 7.4-7.6 and
7.15-7.16 hold as printed (derivation in ``docs/vehicle.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from lsd_ocp.models.loads import LoadParams, load_params, normal_loads
from lsd_ocp.models.vehicle import (
    ChassisParams,
    chassis_forces,
    chassis_params,
    diff_yaw_moment,
    drag_force,
    slips,
)
from lsd_ocp.smooth import smooth_step

#: Torque width of the smooth switch of the front/rear split k_p between braking and driving,
#: Nm.  The per-axle torques k_p gamma_t are continuous but have a kink at gamma_t = 0; a
#: narrow switch (10 Nm was tried) turns it into a near-kink of curvature ~1/EPS_GAMMA that the
#: OCP crosses at every drive/brake transition, and IPOPT then needed twice the iterations
#: (docs/ocp.md).  200 Nm moves at most |gamma_t| |k_drive - k_brake| / 2 <= 65 Nm between the
#: axles, only while |gamma_t| < 200 Nm (a few % of the braking torques).
EPS_GAMMA = 200.0

__all__ = [
    "EPS_GAMMA",
    "TRANSIENT_OUTPUTS",
    "TRANSIENT_PARAMETERS",
    "TransientModel",
    "TransientParams",
    "build_transient_vehicle",
    "curvilinear_kinematics",
    "driven_axle_torque",
    "torque_split",
    "track_edges",
    "transient_params",
    "wheel_torques",
]


# --------------------------------------------------------------------------------------------
# Pure models
# --------------------------------------------------------------------------------------------
def torque_split(gamma_t, k_drive: Any, k_brake: Any, eps: float = EPS_GAMMA):
    """Rear share ``k_p`` of ``gamma_t``: ``k_drive`` when driving, ``k_brake`` when braking.

    ``k_p = k_brake + (k_drive - k_brake) * 0.5 (1 + tanh(gamma_t / eps))`` [-] (Sec 7.1.1:
    ``k_p = 1`` on drive for the RWD car and ``1 - B_f`` on braking); ``gamma_t`` [Nm].
    """
    return k_brake + (k_drive - k_brake) * smooth_step(gamma_t, eps)


def driven_axle_torque(gamma_t, k_drive: Any, k_brake: Any, layout: str,
                       eps: float = EPS_GAMMA):
    """The driven axle's share of ``gamma_t`` [Nm]: the differential's input torque ``T_in``.

    ``k_p gamma_t`` for a rear-driven car, ``(1 - k_p) gamma_t`` for a front-driven one
    (:func:`torque_split`): positive on drive (drive ramp), minus the driven axle's brake torque
    on braking (coast ramp), the sign convention of the differential models' ``T_in``.
    """
    k_p = torque_split(gamma_t, k_drive, k_brake, eps)
    return (k_p if layout == "rwd" else 1.0 - k_p) * gamma_t


def wheel_torques(gamma_t, T_bias, k_p, layout: str = "rwd") -> list:
    """Wheel torques T_1..T_4, Eq 7.2-7.3 with ``T_bias = T_3 - T_4 = 2 T_lock`` [Nm].

    ``T_{1,2} = (1 - k_p) gamma_t / 2`` and ``T_{3,4} = k_p gamma_t / 2 +/- T_bias / 2``; for a
    front-driven layout the bias is applied to the front pair instead.
    """
    f = (1.0 - k_p) * gamma_t / 2.0
    r = k_p * gamma_t / 2.0
    if layout == "rwd":
        return [f, f, r + T_bias / 2.0, r - T_bias / 2.0]
    return [f + T_bias / 2.0, f - T_bias / 2.0, r, r]


def curvilinear_kinematics(U, V, r, n, psi, kappa_track) -> tuple:
    """Track-coordinate rates, Eq 7.4-7.6.

    ``s_dot = (U cos psi - V sin psi) / (1 - n kappa)``, ``n_dot = U sin psi + V cos psi``,
    ``psi_dot = r - kappa s_dot``, with ``n`` [m] positive to the right of the centreline,
    ``psi`` [rad] positive clockwise, ``kappa`` [1/m] positive for right-hand turns (the centre
    of curvature lies on the +n side, so a point at offset ``n`` is on radius ``1/kappa - n``).

    Returns
    -------
    tuple
        ``(s_dot [m/s], n_dot [m/s], psi_dot [rad/s])``.
    """
    v_t = U * ca.cos(psi) - V * ca.sin(psi)
    s_dot = v_t / (1.0 - n * kappa_track)
    n_dot = U * ca.sin(psi) + V * ca.cos(psi)
    psi_dot = r - kappa_track * s_dot
    return s_dot, n_dot, psi_dot


def track_edges(n, psi, a: float, b: float) -> tuple:
    """Lateral offsets of the front and rear axle centres, Eq 7.15-7.16 [m].

    ``n_front = n + a sin psi`` and ``n_rear = n - b sin psi`` (positive to the right); the
    track-edge constraints are ``-t_l <= n_front, n_rear <= t_r``.
    """
    return n + a * ca.sin(psi), n - b * ca.sin(psi)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
#: The car quantities of the Chapter 7 model that may be given as symbols (SI), by name:
#: ``m`` mass [kg], ``I_zz`` yaw inertia [kg m^2], ``a`` CG to front axle [m] (with the
#: wheelbase ``l = a + b`` kept: ``b = l - a``), ``h_g`` CG height [m], ``R_sf`` front
#: roll-stiffness share [-] (``R_sr = (R_sf + R_sr) - R_sf`` keeps the config's sum), ``k_drive``
#: rear share of ``gamma_t`` on drive [-], ``B_f`` front share of the braking torque [-]
#: (``k_brake = 1 - B_f``, Sec 7.1.1) and ``P_max`` the power limit [W] (Eq 7.12).
TRANSIENT_PARAMETERS = ("m", "I_zz", "a", "h_g", "R_sf", "k_drive", "B_f", "P_max")


@dataclass(frozen=True)
class TransientParams:
    """The parameters of the Chapter 7 model (fields may hold CasADi symbols).

    Attributes
    ----------
    chassis : ChassisParams
        Planar-model parameters (Eq 4.1-4.3, 4.38-4.46).
    loads : LoadParams
        Load-transfer parameters (Eq 4.4-4.11).
    k_drive, k_brake : Any
        Rear share of ``gamma_t`` on drive and on braking [-] (Eq 7.2-7.3).
    max_power : Any
        P_max [W] (Eq 7.12).
    tau_z : float
        Load lag [s] (Eq 7.1).
    """

    chassis: ChassisParams
    loads: LoadParams
    k_drive: Any
    k_brake: Any
    max_power: Any
    tau_z: float


def transient_params(car, values: Mapping[str, Any] | None = None) -> TransientParams:
    """The Chapter 7 model's parameters of ``car``, with the quantities named in ``values``
    (keys of :data:`TRANSIENT_PARAMETERS`, SI numbers or symbols) replacing the config's.

    Derived quantities follow the named ones: ``a`` moves the CG with the wheelbase ``l`` kept
    (``b = l - a``) and, unless ``vehicle.roll_centre_height_cg`` is given, the roll-axis height
    at the CG ``h_rc = h_rf + (h_rr - h_rf) a / l`` (Eq 4.6-4.7); ``R_sf`` moves roll stiffness
    between the axles (``R_sr = (R_sf + R_sr)_config - R_sf``); ``B_f`` gives the braking
    split ``k_brake = 1 - B_f`` (Sec 7.1.1).  Without ``values`` every field is the config's
    float, as before (``k_brake`` = ``limits.brake_split_rear`` when given, else
    ``1 - brakes.front_bias``).

    Parameters
    ----------
    car : CarConfig
        Validated car configuration.
    values : mapping, optional
        ``{name: value}`` for names of :data:`TRANSIENT_PARAMETERS`.
    """
    values = dict(values or {})
    unknown = sorted(set(values) - set(TRANSIENT_PARAMETERS))
    if unknown:
        raise ValueError(f"unknown transient model parameter(s) {', '.join(unknown)}; "
                         f"expected some of {', '.join(TRANSIENT_PARAMETERS)}")
    ch, lim = car.vehicle, car.limits
    common: dict[str, Any] = {}
    loads: dict[str, Any] = {}
    if "m" in values:
        common["m"] = values["m"]
    if "a" in values:
        a = values["a"]
        wheelbase = ch.a + ch.b
        common["a"], common["b"] = a, wheelbase - a
        if ch.roll_centre_height_cg is None:
            hf, hr = ch.roll_centre_height_front, ch.roll_centre_height_rear
            loads["h_rc"] = hf + (hr - hf) * a / wheelbase
    if "h_g" in values:
        loads["h_g"] = values["h_g"]
    if "R_sf" in values:
        total = ch.roll_distribution_front + ch.roll_distribution_rear
        loads["R_sf"], loads["R_sr"] = values["R_sf"], total - values["R_sf"]
    chassis = {**common, **({"I_zz": values["I_zz"]} if "I_zz" in values else {})}
    k_drive = values.get("k_drive", float(lim.drive_split_rear))
    if "B_f" in values:
        k_brake = 1.0 - values["B_f"]
    else:
        k_brake = float(lim.brake_split_rear if lim.brake_split_rear is not None
                        else 1.0 - car.brakes.front_bias)
    return TransientParams(
        chassis=chassis_params(car, **chassis), loads=load_params(car, **common, **loads),
        k_drive=k_drive, k_brake=k_brake, max_power=values.get("P_max", float(lim.max_power)),
        tau_z=float(lim.load_lag),
    )


# --------------------------------------------------------------------------------------------
# Assembled model
# --------------------------------------------------------------------------------------------
#: Output names of the ``"vehicle_ch7"`` Function, in order.
TRANSIENT_OUTPUTS = (
    "xdot", "Sf", "dxds", "ax", "ay", "kappa", "alpha", "Fx", "Fy", "Fz_ss", "power", "T_wheel",
    "N_diff", "n_front", "n_rear",
)

_X_NAMES = ("U", "V", "r", "omega1", "omega2", "omega3", "omega4", "Fz1", "Fz2", "Fz3", "Fz4",
            "s", "n", "psi")
_X_UNITS = ("m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "N", "N", "N", "N",
            "m", "m", "rad")
_U_NAMES = ("delta", "gamma_t", "T_bias")
_U_UNITS = ("rad", "Nm", "Nm")


@dataclass(frozen=True)
class TransientModel:
    """A built Chapter 7 model.

    Attributes
    ----------
    function : casadi.Function
        ``"vehicle_ch7"``: inputs ``x, u, kappa_track, friction`` (and ``car``, the values of
        :attr:`parameter_names`, when there are any); outputs :data:`TRANSIENT_OUTPUTS`.
    x_names, u_names, x_units, u_units : tuple of str
        State and control names and units.
    x_scale, u_scale : numpy.ndarray
        Nominal magnitudes for NLP scaling.
    layout : str
        Axle carrying ``T_bias`` (``"rwd"`` or ``"fwd"``).
    k_drive, k_brake : float
        Rear torque share on drive and on braking [-] of :attr:`car` (numbers also when they
        are inputs of the Function).
    tau_z : float
        Load lag [s].
    car : Any
        The car configuration used.
    eps_gamma : float
        Width of the drive/brake switch of the torque split [Nm].
    parameter_names : tuple of str
        Names (:data:`TRANSIENT_PARAMETERS`) of the ``car`` input of the Function, in order;
        empty: every car quantity is a constant of the Function.
    """

    function: ca.Function
    x_names: tuple[str, ...]
    u_names: tuple[str, ...]
    x_units: tuple[str, ...]
    u_units: tuple[str, ...]
    x_scale: np.ndarray
    u_scale: np.ndarray
    layout: str
    k_drive: float
    k_brake: float
    tau_z: float
    car: Any = field(repr=False)
    eps_gamma: float = EPS_GAMMA
    parameter_names: tuple[str, ...] = ()

    @property
    def n_x(self) -> int:
        """Number of states (14)."""
        return len(self.x_names)

    @property
    def n_u(self) -> int:
        """Number of controls (3)."""
        return len(self.u_names)

    def car_inputs(self) -> dict[str, ca.DM]:
        """The keyword input ``car`` of :attr:`function` with the values of :attr:`car` (SI, in
        the order of :attr:`parameter_names`), e.g. ``function(x=x, u=u, kappa_track=k,
        friction=1.0, **tm.car_inputs())``; empty when the Function has no ``car`` input."""
        if not self.parameter_names:
            return {}
        ch, lim = self.car.vehicle, self.car.limits
        bsr = lim.brake_split_rear
        values = {"m": ch.mass, "I_zz": ch.yaw_inertia, "a": ch.a, "h_g": ch.cg_height,
                  "R_sf": ch.roll_distribution_front, "k_drive": lim.drive_split_rear,
                  "B_f": self.car.brakes.front_bias if bsr is None else 1.0 - bsr,
                  "P_max": lim.max_power}
        return {"car": ca.DM([float(values[n]) for n in self.parameter_names])}


def build_transient_vehicle(car, tyre: ca.Function, *,
                            symbolic: Literal["SX", "MX"] = "SX",
                            eps_gamma: float = EPS_GAMMA,
                            parameters: Sequence[str] = ()) -> TransientModel:
    """Assemble the Chapter 7 model into one ``casadi.Function`` named ``"vehicle_ch7"``.

    Parameters
    ----------
    car : CarConfig
        Validated car configuration (``limits`` gives ``tau_z`` and ``k_p``).
    tyre : casadi.Function
        ``"tyre"`` (inputs ``kappa, alpha, Fz`` and the road friction scale; outputs ``Fx,
        Fy``), mapped over the four corners.
    symbolic : {"SX", "MX"}
        Symbol type used to build the Function.
    eps_gamma : float
        Width of the drive/brake switch of the torque split [Nm] (:data:`EPS_GAMMA`).
    parameters : sequence of str
        Car quantities (names of :data:`TRANSIENT_PARAMETERS`, SI) that become the Function's
        input ``car`` instead of constants (:func:`transient_params`), so that one Function
        serves cars that differ only in them; empty (default): the four inputs below.

    Returns
    -------
    TransientModel
        Function inputs: ``x`` (14) = ``U, V`` [m/s], ``r`` [rad/s], ``omega1..4`` [rad/s],
        ``Fz1..4`` [N], ``s`` [m], ``n`` [m, + right], ``psi`` [rad, + clockwise];
        ``u`` (3) = ``delta`` [rad], ``gamma_t`` [Nm], ``T_bias`` [Nm];
        ``kappa_track`` [1/m, + right-hand turn]; ``friction``, the road friction scale
        λμ of Sec 7.3.1 [-].

        Outputs: ``xdot`` (14, time derivatives: Eq 4.1-4.3, 4.25-4.26 and 4.32-4.33 without
        engine inertia or brake model, 7.1, 7.4-7.6); ``Sf = dt/ds`` [s/m] (Eq 7.20);
        ``dxds = xdot * Sf`` (Eq 7.19); ``ax``, ``ay`` [m/s^2]; ``kappa``, ``alpha``, ``Fx``,
        ``Fy`` (4 each); ``Fz_ss`` (4) [N]; ``power`` [W] (Eq 7.12, see Notes); ``T_wheel`` (4)
        [Nm]; ``N_diff`` [Nm] (Eq 6.7); ``n_front``, ``n_rear`` [m] (Eq 7.15-7.16).

    Notes
    -----
    ``power = gamma_t / 2 (k_p (omega_3 + omega_4) + (1 - k_p)(omega_1 + omega_2))``: the power
    delivered by the torque source to both axles (the differential's clutch losses are not
    counted), which is Eq 7.12's ``gamma_t / 2 (omega_3 + omega_4)`` for the RWD car on drive.
    """
    if symbolic not in ("SX", "MX"):
        raise ValueError(f"symbolic must be 'SX' or 'MX', got {symbolic!r}")
    names = tuple(parameters)
    num = transient_params(car)
    layout = car.drivetrain.layout
    S = ca.SX if symbolic == "SX" else ca.MX
    x = S.sym("x", 14)
    u = S.sym("u", 3)
    kap = S.sym("kappa_track")
    friction = S.sym("friction")
    pc = S.sym("car", len(names))
    tp = transient_params(car, {n: pc[i] for i, n in enumerate(names)}) if names else num
    outs = _transient_equations(x, u, kap, friction, tp.chassis, tp.loads, tyre, tp.k_drive,
                                tp.k_brake, tp.tau_z, layout, eps_gamma)
    ins, in_names = [x, u, kap, friction], ["x", "u", "kappa_track", "friction"]
    if names:
        ins, in_names = [*ins, pc], [*in_names, "car"]
    f = ca.Function("vehicle_ch7", ins, [outs[k] for k in TRANSIENT_OUTPUTS], in_names,
                    list(TRANSIENT_OUTPUTS))
    if f.has_free():
        raise RuntimeError(f"vehicle_ch7 Function has free symbols: {f.get_free()}")
    lp = num.loads
    fz0 = lp.m * lp.g / 4.0
    x_scale = [30.0, 3.0, 0.5, 100.0, 100.0, 100.0, 100.0, fz0, fz0, fz0, fz0, 100.0, 1.0, 0.1]
    u_scale = [0.1, 1000.0, 1000.0]
    return TransientModel(
        function=f, x_names=_X_NAMES, u_names=_U_NAMES, x_units=_X_UNITS, u_units=_U_UNITS,
        x_scale=np.asarray(x_scale), u_scale=np.asarray(u_scale), layout=layout,
        k_drive=num.k_drive, k_brake=num.k_brake, tau_z=num.tau_z, car=car,
        eps_gamma=float(eps_gamma), parameter_names=names,
    )


def _transient_equations(x, u, kap, friction, cp: ChassisParams, lp: LoadParams, tyre: ca.Function,
                         k_drive: Any, k_brake: Any, tau_z: float, layout: str,
                         eps_gamma: float = EPS_GAMMA) -> dict:
    """Symbolic Chapter 7 equations (``friction`` = λμ, Sec 7.3.1); returns a dict of named
    outputs."""
    U, V, r = x[0], x[1], x[2]
    omega = [x[3 + i] for i in range(4)]
    Fz = [x[7 + i] for i in range(4)]
    n, psi = x[12], x[13]
    delta, gamma_t, T_bias = u[0], u[1], u[2]

    kappa, alpha = slips(U, V, r, omega, delta, cp)
    res = tyre.map(4)(kappa=ca.horzcat(*kappa), alpha=ca.horzcat(*alpha), Fz=ca.horzcat(*Fz),
                      friction=ca.repmat(friction, 1, 4))
    Fx = [res["Fx"][i] for i in range(4)]
    Fy = [res["Fy"][i] for i in range(4)]

    k_p = torque_split(gamma_t, k_drive, k_brake, eps_gamma)
    T = wheel_torques(gamma_t, T_bias, k_p, layout)
    omega_dot = [(T[i] - Fx[i] * cp.radii[i]) / cp.J_w for i in range(4)]

    F_X, F_Y, M_z = chassis_forces(Fx, Fy, delta, drag_force(U, cp), cp)
    ax, ay = F_X / cp.m, F_Y / cp.m
    Fz_ss = normal_loads(ax, ay, U, lp)
    Fz_dot = [(Fz_ss[i] - Fz[i]) / tau_z for i in range(4)]

    s_dot, n_dot, psi_dot = curvilinear_kinematics(U, V, r, n, psi, kap)
    xdot = ca.vertcat(ax + V * r, ay - U * r, M_z / cp.I_zz, *omega_dot, *Fz_dot,
                      s_dot, n_dot, psi_dot)
    Sf = 1.0 / s_dot
    n_front, n_rear = track_edges(n, psi, cp.a, cp.b)
    power = gamma_t / 2.0 * (k_p * (omega[2] + omega[3]) + (1.0 - k_p) * (omega[0] + omega[1]))
    if layout == "rwd":
        N_diff = diff_yaw_moment(T_bias, cp.t_r, cp.R_r)
    else:
        N_diff = diff_yaw_moment(T_bias, cp.t_f, cp.R_f)
    return {
        "xdot": xdot,
        "Sf": Sf,
        "dxds": xdot * Sf,
        "ax": ax,
        "ay": ay,
        "kappa": ca.vertcat(*kappa),
        "alpha": ca.vertcat(*alpha),
        "Fx": ca.vertcat(*Fx),
        "Fy": ca.vertcat(*Fy),
        "Fz_ss": ca.vertcat(*Fz_ss),
        "power": power,
        "T_wheel": ca.vertcat(*T),
        "N_diff": N_diff,
        "n_front": n_front,
        "n_rear": n_rear,
    }
