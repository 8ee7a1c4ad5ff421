"""The minimum-time problem of thesis Chapter 7 as a direct-collocation NLP.

Two steps, both pure construction (no solving here):

* :func:`build_ocp_model` turns the Chapter 7 vehicle Function (``"vehicle_ch7"``) and a
  differential mode into the distance-domain dynamics of the OCP states ``z`` with the
  control-rate inputs ``w`` (Functions ``"ocp_rhs"``, ``"ocp_outputs"``, ``"ocp_load_residual"``);
* :func:`build_problem` transcribes them on a mesh in ``s`` (uniform, or any interval edges:
  the error-controlled mesh of :mod:`lsd_ocp.ocp.mesh`) with ``d``-point
  collocation and returns the NLP (variables, parameters, objective, constraints, bounds,
  initial guess and an unpacking Function).

OCP states ``z`` (physical units; the NLP works with ``z / z_scale``):

* the Chapter 7 states of Eq 7.7 without ``s`` (``s`` is the independent variable):
  ``U, V, r, omega1..4, Fz1..4, n, psi``; with the exactly locked axle the two driven wheel
  speeds are one state ``omega34`` (``omega12`` for a front-driven car);
* the controls of Eq 7.8 as states, so that their rates can be bounded (Eq 7.10, 7.11, 7.13):
  ``delta`` [rad], ``gamma_t`` [Nm] and, for the optimal LSD, the bias magnitude ``T_mag`` [Nm];
* for a passive differential, the differential model's own states (e.g. ``T_cap_lag``).

Inputs ``w`` (piecewise constant per interval): the time rates ``delta_rate`` [rad/s],
``gamma_t_rate`` [Nm/s] and ``T_mag_rate`` [Nm/s]; their bounds are the rate limits.

Differential modes (``T_bias = T_left - T_right`` of the driven axle, ``dw = omega_L - omega_R``):

* ``open``: ``T_bias = 0``;
* ``locked``: ``omega_L = omega_R`` exactly (one state fewer); the bias is the torque that
  keeps the wheels together, ``T_bias = (F_xL - F_xR) R`` (reported, not a variable);
* ``optimal``: a clutch whose capacity ``0 <= T_mag <= max_bias`` is the control: by default
  (``clutch_law: stick_slip``) the law of :func:`stick_slip_bias` with ``T_cap = T_mag``,
  or (``clutch_law: tanh``) ``T_bias = -T_mag tanh(dw / eps_dw)``; either way the sign
  condition of Eq 7.14 holds by construction, without a complementarity constraint;
* ``passive``: the clutch capacity (and any viscous torque) from a differential model
  (``"diff"`` Function) fed with the driven axle's share of ``gamma_t`` as input torque
  (``k_p gamma_t`` for RWD: positive on drive, negative on braking) and ``dw``, its lag states
  integrated with the vehicle; the clutch acts by the stick-slip law of
  :func:`stick_slip_bias` (the bias that keeps the wheels together, clipped at the capacity),
  or with ``clutch_law: tanh`` by the model's own regularised Coulomb law.
"""

from __future__ import annotations

import functools
import os
import shlex
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp.cache import CACHE
from lsd_ocp.models.loads import load_params, normal_loads
from lsd_ocp.models.parameters import ParameterLayout
from lsd_ocp.models.transient import TransientModel, driven_axle_torque
from lsd_ocp.models.vehicle import chassis_params, diff_yaw_moment
from lsd_ocp.ocp.car_parameters import model_layout, model_symbols, reference_mass
from lsd_ocp.ocp.collocation import Collocation, collocation
from lsd_ocp.ocp.parameters import MODEL_PARAMETERS
from lsd_ocp.smooth import smooth_max, smooth_min

__all__ = [
    "MODES",
    "OUTPUT_NAMES",
    "OcpModel",
    "OcpProblem",
    "build_ocp_model",
    "build_problem",
]

#: Differential modes understood by :func:`build_ocp_model`.
MODES = ("open", "locked", "optimal", "passive")

#: Outputs of ``"ocp_outputs"`` (all at one point), with units.
OUTPUT_NAMES = {
    "omega": "rad/s", "T_bias": "Nm", "dw": "rad/s", "N_diff": "Nm", "Sf": "s/m",
    "ax": "m/s^2", "ay": "m/s^2", "Fx": "N", "Fy": "N", "Fz_ss": "N", "slip_ratio": "1",
    "slip_angle": "rad", "T_wheel": "Nm", "power": "W", "n_front": "m", "n_rear": "m",
    "T_cap": "Nm",
}

#: Bounds of the physical states (SI), loose: they only keep iterates in the model's domain.
_PHYS_BOUNDS = {
    "V": (-15.0, 15.0), "r": (-3.0, 3.0), "omega": (0.0, 400.0), "psi": (-1.2, 1.2),
}


@dataclass(frozen=True, eq=False)
class OcpModel:
    """Distance-domain dynamics of one differential mode.

    Attributes
    ----------
    mode : str
        ``open``, ``locked``, ``optimal`` or ``passive``.
    z_names, z_units : tuple of str
        OCP states.
    z_scale, z_lb, z_ub : numpy.ndarray
        Nominal magnitudes and (physical) bounds of the states.
    w_names, w_units : tuple of str
        Control-rate inputs.
    w_scale : numpy.ndarray
        Rate limits (the scaled rates are bounded by +-1).
    rhs : casadi.Function
        ``"ocp_rhs"``: inputs ``z, w, kappa_track`` [1/m], ``params`` (laid out by
        :attr:`parameters`: ``friction`` = λμ of Sec 7.3.1, ``eps_dw`` [rad/s]); outputs
        ``dzds`` (d z / d s), ``Sf`` [s/m], ``path`` = ``[power / P_max, n_front, n_rear]``.
    outputs : casadi.Function
        ``"ocp_outputs"``: same inputs; outputs :data:`OUTPUT_NAMES`.
    load_residual : casadi.Function
        ``"ocp_load_residual"``: inputs ``z, kappa_track, params``; output ``res`` =
        ``(Fz - Fz_ss) / z_scale`` (4), zero at the quasi-static loads.
    transient : TransientModel
        The Chapter 7 vehicle model.
    diff : Any
        The differential model (passive mode) or None.
    max_power : float
        P_max [W] (Eq 7.12).
    parameters : ParameterLayout
        Layout of the Functions' ``params`` input
        (:data:`~lsd_ocp.ocp.parameters.MODEL_PARAMETERS`).
    """

    mode: str
    z_names: tuple[str, ...]
    z_units: tuple[str, ...]
    z_scale: np.ndarray
    z_lb: np.ndarray
    z_ub: np.ndarray
    w_names: tuple[str, ...]
    w_units: tuple[str, ...]
    w_scale: np.ndarray
    rhs: ca.Function
    outputs: ca.Function
    load_residual: ca.Function
    transient: TransientModel = field(repr=False)
    diff: Any = field(default=None, repr=False)
    max_power: float = 0.0
    parameters: ParameterLayout = MODEL_PARAMETERS

    @property
    def n_z(self) -> int:
        """Number of OCP states."""
        return len(self.z_names)

    @property
    def n_w(self) -> int:
        """Number of control-rate inputs."""
        return len(self.w_names)

    def index(self, name: str) -> int:
        """Position of state ``name`` in ``z``."""
        return self.z_names.index(name)


def build_ocp_model(tm: TransientModel, mode: str, settings: Any, diff: Any = None, *,
                    jit: bool = False) -> OcpModel:
    """Wrap the Chapter 7 model for one differential mode (see the module docstring).

    Parameters
    ----------
    tm : TransientModel
        From :func:`lsd_ocp.models.transient.build_transient_vehicle`.
    mode : {"open", "locked", "optimal", "passive"}
        Differential mode.
    settings : TransientSettings
        ``max_bias``, ``max_wheel_torque`` and ``min_speed`` are used.
    diff : DiffModel, optional
        Passive mode: a ``build_differential(cfg, dynamic=True)`` model without inputs.
    jit : bool
        Compile ``"ocp_rhs"`` and the derivative functions CasADi generates from it to C with
        the system compiler (:func:`jit_options`); the mapped NLP then evaluates compiled code.

    Returns
    -------
    OcpModel
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if mode == "passive":
        if diff is None:
            raise ValueError("passive mode needs a differential model")
        if diff.n_u:
            raise ValueError(
                f"a passive differential has no inputs; the {diff.kind!r} model has "
                f"{', '.join(diff.u_names)} (use the optimal mode for an active differential)"
            )
    car = tm.car
    cp = chassis_params(car)
    lp = load_params(car)
    lim = car.limits
    rwd = tm.layout == "rwd"
    iL, iR = (2, 3) if rwd else (0, 1)
    t_drv, R_drv = (cp.t_r, cp.R_r) if rwd else (cp.t_f, cp.R_f)
    fz0 = reference_mass(tm) * lp.g / 4.0  # the scale mass when the mass is a parameter

    names: list[str] = ["U", "V", "r", "omega1", "omega2", "omega3", "omega4",
                        "Fz1", "Fz2", "Fz3", "Fz4", "n", "psi"]
    units: list[str] = ["m/s", "m/s", "rad/s"] + ["rad/s"] * 4 + ["N"] * 4 + ["m", "rad"]
    scale: list[float] = [30.0, 3.0, 0.5] + [100.0] * 4 + [fz0] * 4 + [1.0, 0.1]
    v_max = 100.0
    lb: list[float] = [settings.min_speed, *_PHYS_BOUNDS["V"][:1], _PHYS_BOUNDS["r"][0]]
    ub: list[float] = [v_max, _PHYS_BOUNDS["V"][1], _PHYS_BOUNDS["r"][1]]
    lb += [_PHYS_BOUNDS["omega"][0]] * 4 + [0.0] * 4 + [-50.0, _PHYS_BOUNDS["psi"][0]]
    ub += [_PHYS_BOUNDS["omega"][1]] * 4 + [16.0 * fz0] * 4 + [50.0, _PHYS_BOUNDS["psi"][1]]
    if mode == "locked":  # one driven-axle speed
        k = 3 + iR
        names[3 + iL] = f"omega{iL + 1}{iR + 1}"
        for lst in (names, units, scale, lb, ub):
            del lst[k]
    n_phys = len(names)
    names += ["delta", "gamma_t"]
    units += ["rad", "Nm"]
    scale += [0.1, 1000.0]
    lb += [-lim.max_steer, -settings.max_wheel_torque]
    ub += [lim.max_steer, settings.max_wheel_torque]
    w_names = ["delta_rate", "gamma_t_rate"]
    w_units = ["rad/s", "Nm/s"]
    w_scale = [lim.max_steer_rate, lim.max_torque_rate]
    if mode == "optimal":
        names.append("T_mag")
        units.append("Nm")
        scale.append(1000.0)
        lb.append(0.0)
        ub.append(settings.max_bias)
        w_names.append("T_mag_rate")
        w_units.append("Nm/s")
        w_scale.append(lim.max_bias_rate)
    n_d = 0
    if mode == "passive":
        n_d = diff.n_x
        names += list(diff.x_names)
        units += list(diff.x_units)
        for u_, x0 in zip(diff.x_units, diff.x0, strict=True):
            # a lagged capacity [Nm] is >= 0 (a free initial state must not start it negative);
            # a fluid temperature [K] stays within 200-600 K
            scale.append(1000.0 if u_ == "Nm" else max(abs(float(x0)), 1.0))
            lb.append(0.0 if u_ == "Nm" else 200.0)
            ub.append(1e5 if u_ == "Nm" else 600.0)

    nz = len(names)
    z = ca.SX.sym("z", nz)
    w = ca.SX.sym("w", len(w_names))
    kap = ca.SX.sym("kappa_track")
    layout = model_layout(tm, diff)  # MODEL_PARAMETERS, then the named car parameters
    params = ca.SX.sym("params", layout.size)
    par = layout.split(params)
    friction, eps_dw = par["friction"], par["eps_dw"]
    tp, tm_in, diff_in = model_symbols(layout, tm, diff, params)

    U, V, r = z[0], z[1], z[2]
    if mode == "locked":
        om_ax = z[3 + iL]
        om = [z[3], z[4], z[5]]
        om.insert(iR, om_ax)  # the removed slot repeats the axle speed
        rest = z[3 + 3:n_phys]
    else:
        om = [z[3 + i] for i in range(4)]
        rest = z[7:n_phys]
    Fz = [rest[i] for i in range(4)]
    n, psi = rest[4], rest[5]
    delta, gamma_t = z[n_phys], z[n_phys + 1]
    dw = om[iL] - om[iR]
    T_cap = ca.SX(0.0)
    xd_dot: list = []
    stick = getattr(settings, "clutch_law", "stick_slip") == "stick_slip"
    T_visc = ca.SX(0.0)
    if mode == "optimal":
        T_cap = z[n_phys + 2]
        T_bias = ca.SX(0.0) if stick else -T_cap * ca.tanh(dw / eps_dw)
    elif mode == "passive":
        T_in = driven_axle_torque(gamma_t, tp.k_drive, tp.k_brake, tm.layout, tm.eps_gamma)
        xd = z[n_phys + 2:n_phys + 2 + n_d]
        dres = diff.function(T_in=T_in, dw=dw, x=xd, u=ca.SX(0, 1), **diff_in)
        T_cap = dres["T_cap"]
        # the model's bias = clutch part -T_cap tanh(dw / eps) + viscous part (VC / VCP)
        T_visc = dres["T_bias"] + T_cap * ca.tanh(dw / diff.eps_dw)
        xd_dot = [dres["xdot"][i] for i in range(n_d)]
        T_bias = ca.SX(0.0) if stick else dres["T_bias"]
    else:
        T_bias = ca.SX(0.0)
    x14 = ca.vertcat(U, V, r, *om, *Fz, 0.0, n, psi)
    res = tm.function(x=x14, u=ca.vertcat(delta, gamma_t, T_bias), kappa_track=kap,
                      friction=friction, **tm_in)
    xdot, Sf = res["xdot"], res["Sf"]
    om_dot = [xdot[3 + i] for i in range(4)]
    applied = stick and mode in ("optimal", "passive")
    if applied:  # the bias of the stick-slip law, from the accelerations without it
        T_bias = T_visc + stick_slip_bias(-cp.J_w * (om_dot[iL] - om_dot[iR]) - T_visc, dw,
                                          T_cap, cp.J_w)
        # the bias enters only the two driven wheels' spin equations, linearly (Eq 7.3)
        om_dot = list(om_dot)
        om_dot[iL] = om_dot[iL] + T_bias / (2.0 * cp.J_w)
        om_dot[iR] = om_dot[iR] - T_bias / (2.0 * cp.J_w)
    if mode == "locked":
        # the bias that keeps the driven wheels together: J_w (om_dot_L - om_dot_R) = T_bias - ...
        T_bias = -cp.J_w * (om_dot[iL] - om_dot[iR])
        om_states_dot = [om_dot[i] for i in range(4) if i not in (iL, iR)]
        om_states_dot.insert(iL, 0.5 * (om_dot[iL] + om_dot[iR]))
        T_wheel = res["T_wheel"] + ca.vertcat(
            *[(T_bias / 2.0 if i == iL else -T_bias / 2.0 if i == iR else 0.0) for i in range(4)]
        )
        T_cap = ca.fabs(T_bias)
    elif applied:
        om_states_dot = om_dot
        T_wheel = res["T_wheel"] + ca.vertcat(
            *[(T_bias / 2.0 if i == iL else -T_bias / 2.0 if i == iR else 0.0) for i in range(4)]
        )
    else:
        om_states_dot = om_dot
        T_wheel = res["T_wheel"]
    dzdt = ca.vertcat(xdot[0], xdot[1], xdot[2], *om_states_dot, xdot[7], xdot[8], xdot[9],
                      xdot[10], xdot[12], xdot[13], w, *xd_dot)
    dzds = dzdt * Sf
    path = ca.vertcat(res["power"] / tp.max_power, res["n_front"], res["n_rear"])
    rhs = ca.Function("ocp_rhs", [z, w, kap, params], [dzds, Sf, path],
                      ["z", "w", "kappa_track", "params"], ["dzds", "Sf", "path"],
                      jit_options() if jit else {})
    outs = {
        "omega": ca.vertcat(*om), "T_bias": T_bias, "dw": dw,
        "N_diff": diff_yaw_moment(T_bias, t_drv, R_drv), "Sf": Sf,
        "ax": res["ax"], "ay": res["ay"], "Fx": res["Fx"], "Fy": res["Fy"],
        "Fz_ss": res["Fz_ss"], "slip_ratio": res["kappa"], "slip_angle": res["alpha"],
        "T_wheel": T_wheel, "power": res["power"], "n_front": res["n_front"],
        "n_rear": res["n_rear"], "T_cap": T_cap,
    }
    outputs = ca.Function("ocp_outputs", [z, w, kap, params], [outs[k] for k in OUTPUT_NAMES],
                          ["z", "w", "kappa_track", "params"], list(OUTPUT_NAMES))
    Fz_ss = normal_loads(res["ax"], res["ay"], U, tp.loads)
    load_res = ca.vertcat(*[(Fz[i] - Fz_ss[i]) / fz0 for i in range(4)])
    load_residual = ca.Function("ocp_load_residual", [z, kap, params], [load_res],
                                ["z", "kappa_track", "params"], ["res"])
    for f in (rhs, outputs, load_residual):
        if f.has_free():
            raise RuntimeError(f"{f.name()} has free symbols: {f.get_free()}")
    return OcpModel(
        mode=mode, z_names=tuple(names), z_units=tuple(units), z_scale=np.asarray(scale),
        z_lb=np.asarray(lb, dtype=float), z_ub=np.asarray(ub, dtype=float),
        w_names=tuple(w_names), w_units=tuple(w_units), w_scale=np.asarray(w_scale, dtype=float),
        rhs=rhs, outputs=outputs, load_residual=load_residual, transient=tm, diff=diff,
        max_power=float(lim.max_power), parameters=layout,
    )


#: Passive mode: time constant [s] with which a stuck clutch pulls the driven wheels together
#: (the stiffness of :func:`stick_slip_bias` is ``J_w / STICK_TIME_CONSTANT``).  10 ms is fast
#: against the chassis (yaw time constants of 0.1-1 s) but, unlike the 50 us of the tanh law
#: at a 2 kNm capacity, not stiff on a 2-3 m mesh.
STICK_TIME_CONSTANT = 0.01
#: Torque width [Nm] of the smooth clip of :func:`stick_slip_bias` (1 % of a typical capacity).
EPS_CLIP_NM = 20.0


def stick_slip_bias(T_need, dw, T_cap, J_w: float, tau: float = STICK_TIME_CONSTANT,
                    eps: float = EPS_CLIP_NM):
    """Clutch bias of a passive differential as a stick-slip law (used by the OCP) [Nm].

    ``T_bias = clip(T_need - (J_w / tau) dw, -T_cap, T_cap)`` with a smooth clip of width
    ``eps`` [Nm].  ``T_need`` [Nm] is the bias that gives both driven wheels the same spin
    acceleration (the exact locked axle's bias, as in the locked mode); ``dw`` [rad/s] =
    omega_L - omega_R; ``T_cap`` >= 0 [Nm] the clutch capacity (Eq 3.1-3.13, lag Eq 3.52).
    Stuck (``|T_need| < T_cap``): the wheels are pulled together, ``d(dw)/dt = -dw / tau``.
    Slipping: ``|T_bias| = T_cap`` with the sign that opposes ``dw`` (Eq 7.14), as the
    Coulomb law ``-T_cap sgn(dw)``.  It replaces the regularised Coulomb law
    ``-T_cap tanh(dw / eps_dw)``, whose slope ``T_cap / eps_dw`` (40 kNm per rad/s) made the
    wheel-spin dynamics so stiff that IPOPT needed thousands of iterations.
    """
    x = T_need - (J_w / tau) * dw
    return smooth_min(smooth_max(x, -T_cap, eps), T_cap, eps)


def jit_options() -> dict:
    """CasADi options that compile a Function (and its derivatives) with the system C compiler.

    ``-O1``: on the point model of this module it compiles in a few seconds per derivative
    function and evaluates about as fast as ``-O3`` (docs/ocp.md).  Sources and libraries go
    to a temporary directory (:func:`_jit_directory`).  The compiler is called through
    :mod:`lsd_ocp.ocp._jitcc`, which keeps the objects in an on-disk cache keyed by the
    generated source (``LSD_OCP_JIT_CACHE=off`` calls the compiler directly).
    """
    tmp = _jit_directory()
    opts = {"flags": ["-O1"], "verbose": False, "cleanup": True, "directory": str(tmp) + os.sep}
    cc = shutil.which("gcc") or shutil.which("cc") or "gcc"
    if os.environ.get("LSD_OCP_JIT_CACHE", "").lower() != "off":
        script = Path(__file__).with_name("_jitcc.py")
        opts["compiler"] = " ".join(shlex.quote(a) for a in (sys.executable, str(script), cc))
    else:
        opts["compiler"] = shlex.quote(cc)
    return {"jit": True, "compiler": "shell", "jit_cleanup": True, "jit_temp_suffix": True,
            "jit_name": "lsd_ocp_jit", "jit_options": opts}


@functools.cache
def _jit_directory() -> Path:
    """``<tmp>/lsd_ocp_jit_<user>``: CasADi writes uniquely named sources and libraries there and
    removes them when it unloads them (a killed process may leave some behind in ``<tmp>``)."""
    user = os.environ.get("USER") or os.environ.get("USERNAME") or "user"
    path = Path(tempfile.gettempdir()) / f"lsd_ocp_jit_{user}"
    path.mkdir(parents=True, exist_ok=True)
    return path


# --------------------------------------------------------------------------------------------
# Transcription
# --------------------------------------------------------------------------------------------
@dataclass(eq=False)
class OcpProblem:
    """A transcribed minimum-time problem (see :func:`build_problem`).

    Attributes
    ----------
    model : OcpModel
    colloc : Collocation
    N : int
        Number of mesh intervals.
    h : float
        Mean mesh step ``L / N`` [m] (the step of a uniform mesh).
    s_nodes : numpy.ndarray
        (N+1,) interval boundaries [m].
    s_colloc : numpy.ndarray
        (N, d) collocation points [m].
    closed : bool
        Periodic boundary conditions (closed circuit).
    nlp : dict
        ``x`` (scaled decision vector), ``p`` (parameters, laid out by ``parameters``), ``f``,
        ``g`` (MX).
    key : tuple
        Structure key: problems with equal keys share one built solver.
    lbx, ubx, lbg, ubg, x0, p0 : numpy.ndarray
        Bounds, initial guess (scaled) and parameter values (read and change them by name:
        :meth:`parameter`, :meth:`set_parameters`).
    steps : numpy.ndarray
        (N,) interval lengths ``h_k`` [m] (``h * h_ratio``; all ``h`` on a uniform mesh).
    unpack : casadi.Function
        ``"unpack"``: input ``v`` (scaled decision vector); outputs ``Zn`` (n_z, N+1) node
        states, ``Zc`` (n_z, N d) collocation states, ``W`` (n_w, N) rates, all physical.
    g_blocks : dict
        Name -> slice of ``g`` (``defect``, ``continuity``, ``path``, ``boundary``).
    parameters : ParameterLayout
        Names of ``p0``'s slices: the model's parameters, then ``h``, ``nominal_time``,
        ``kappa``, ``kappa_start`` and ``h_ratio`` (:mod:`lsd_ocp.ocp.parameters`).
    """

    model: OcpModel
    colloc: Collocation
    N: int
    h: float
    s_nodes: np.ndarray
    s_colloc: np.ndarray
    closed: bool
    nlp: dict
    key: tuple
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    p0: np.ndarray
    unpack: ca.Function
    g_blocks: dict
    parameters: ParameterLayout
    steps: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_variables(self) -> int:
        """Size of the decision vector."""
        return int(self.lbx.size)

    @property
    def n_constraints(self) -> int:
        """Number of constraints (equalities and inequalities)."""
        return int(self.lbg.size)

    def pack(self, Zn: np.ndarray, Zc: np.ndarray, W: np.ndarray) -> np.ndarray:
        """Scaled decision vector from physical ``Zn`` (n_z, N+1), ``Zc`` (n_z, N d), ``W``."""
        zs = self.model.z_scale[:, None]
        ws = self.model.w_scale[:, None]
        return np.concatenate([
            (np.asarray(Zn) / zs).ravel(order="F"),
            (np.asarray(Zc) / zs).ravel(order="F"),
            (np.asarray(W) / ws).ravel(order="F"),
        ])

    def parameter(self, name: str) -> float | np.ndarray:
        """The value of parameter ``name`` (a float for a scalar parameter)."""
        value = self.p0[self.parameters.slice(name)]
        return float(value[0]) if value.size == 1 else value.copy()

    def set_parameters(self, **values: float | np.ndarray | None) -> None:
        """Change parameter values by name (no rebuild; a value of None is left as it is),
        e.g. ``set_parameters(friction=0.85, eps_dw=0.05)``."""
        for name, value in values.items():
            if value is not None:
                self.p0[self.parameters.slice(name)] = np.asarray(value, dtype=float).ravel()

    @property
    def model_parameters(self) -> np.ndarray:
        """The model Functions' ``params`` input: the model's slice of ``p0``."""
        return self.p0[self.parameters.prefix(self.model.parameters)]


def point_parameters(layout: ParameterLayout, params: np.ndarray,
                     friction: np.ndarray) -> np.ndarray:
    """The model Functions' ``params`` at points (n_params, K) for a mapped call: ``params``
    (the model's slice of the NLP's, laid out by ``layout``) at every point, its
    ``friction`` multiplied by the road's relative friction ``friction`` (K,) there
    (:meth:`lsd_ocp.track.Track.friction_at`)."""
    lam = np.asarray(friction, dtype=float).ravel()
    out = np.repeat(np.asarray(params, dtype=float).reshape(-1, 1), lam.size, axis=1)
    out[layout.slice("friction"), :] *= lam[None, :]
    return out


def nlp_parameters(model: OcpModel, n_points: int, n_intervals: int | None = None
                   ) -> ParameterLayout:
    """The NLP's parameter layout: the model's parameters, the mesh step ``h``, the
    ``nominal_time``, the curvature at the ``n_points`` collocation points and at the start,
    and ``h_ratio``, the ``n_intervals`` interval lengths divided by ``h`` (``h_k = h
    h_ratio_k``: exactly 1 on a uniform mesh, so a uniform mesh evaluates as with a scalar
    step; the mesh edges are parameters, so one built solver serves every mesh of ``N``
    intervals); then ``friction_profile``, the road friction at the collocation points
    relative to the scalar ``friction``, and ``friction_start`` at s = 0 (the point model's
    λμ is ``friction`` times the profile: friction sectors re-solve without a rebuild).
    ``n_intervals`` defaults to ``n_points`` (degree 1)."""
    n_int = n_points if n_intervals is None else int(n_intervals)
    return model.parameters.extended(("h", 1), ("nominal_time", 1), ("kappa", n_points),
                                     ("kappa_start", 1), ("h_ratio", n_int),
                                     ("friction_profile", n_points), ("friction_start", 1))


def collocation_matrices(col: Collocation, N: int) -> dict[str, ca.DM]:
    """Sparse matrices that apply the collocation algebra to all intervals at once.

    With ``Zn`` (n_z, N+1) node states and ``Zc`` (n_z, N d) collocation states (interval-major
    columns), ``h dZ/ds`` at the collocation points is ``Zn[:, :N] @ A + Zc @ B`` and the
    interval end states are ``Zn[:, :N] @ A_end + Zc @ B_end`` (Lagrange interpolation through
    the node and the d collocation points); ``E`` (N, N d) repeats a per-interval column at each
    of its points, and ``w_q`` (N d,) holds the quadrature weights.
    """
    d = col.degree
    k = np.arange(N)
    j = np.arange(d)
    cols = (k[:, None] * d + j[None, :]).ravel()  # (k, j) -> column k d + j, interval-major

    def sparse(rows: np.ndarray, cs: np.ndarray, vals: np.ndarray, shape: tuple) -> ca.DM:
        vals = np.asarray(vals, float)
        nz = vals != 0.0  # no structural zeros (Radau's D is [0, ..., 0, 1])
        return ca.DM.triplet(np.asarray(rows, int)[nz].tolist(), np.asarray(cs, int)[nz].tolist(),
                             vals[nz].tolist(), *shape)

    rows_k = np.repeat(k, d)
    # B: block k holds C[1:, :] (row k d + r - 1, column k d + j)
    rb = (k[:, None, None] * d + j[None, :, None]).repeat(d, axis=2).ravel()
    cb = (k[:, None, None] * d + j[None, None, :]).repeat(d, axis=1).ravel()
    vb = np.tile(np.asarray(col.C[1:, :], dtype=float).ravel(), N)
    return {
        "A": sparse(rows_k, cols, np.tile(col.C[0, :], N), (N, N * d)),
        "B": sparse(rb, cb, vb, (N * d, N * d)),
        "A_end": sparse(k, k, np.full(N, col.D[0]), (N, N)),
        "B_end": sparse(cols, rows_k, np.tile(col.D[1:], N), (N * d, N)),
        "E": sparse(rows_k, cols, np.ones(N * d), (N, N * d)),
        "w_q": np.tile(np.asarray(col.B, dtype=float), N),
    }


def _symbolic_nlp(model: OcpModel, col: Collocation, N: int, closed: bool,
                  regularisation: float, threads: int = 1) -> tuple:
    """MX expressions of the NLP (cached per structure).

    The distance-domain model ``"ocp_rhs"`` (SX) is mapped over all ``N d`` collocation points
    at once; the collocation algebra is linear and applied with the sparse matrices of
    :func:`collocation_matrices`.  Mapping the point model (rather than a whole interval) keeps
    the derivative sweeps of CasADi's sparse AD to the few inputs of one point.
    """
    key = (id(model), col.scheme, col.degree, N, closed, float(regularisation), int(threads))
    hit = CACHE.get("ocp_nlp", key)
    if hit is not None and hit[0] is model:
        return hit[1:]
    nz, nw, d = model.n_z, model.n_w, col.degree
    n_v = nz * (N + 1) + nz * N * d + nw * N
    v = ca.MX.sym("v", n_v)
    i0, i1 = nz * (N + 1), nz * (N + 1) + nz * N * d
    Zn = ca.reshape(v[:i0], nz, N + 1)
    Zc = ca.reshape(v[i0:i1], nz, N * d)
    Wv = ca.reshape(v[i1:], nw, N)
    layout = nlp_parameters(model, N * d, N)
    p = ca.MX.sym("p", layout.size)
    par = layout.split(p)
    model_par = p[layout.prefix(model.parameters)]
    h, T_nom = par["h"], par["nominal_time"]
    kap_c = ca.reshape(par["kappa"], 1, N * d)
    kap_0 = par["kappa_start"]
    # the point model's λμ: the scalar friction times the road's profile at each point; the
    # other model parameters are the same at every point
    i_fr = model.parameters.slice("friction").start
    n_mp = model.parameters.size

    def at_points(prof: ca.MX, n: int) -> ca.MX:
        rows = [model_par[i] * prof if i == i_fr else ca.repmat(model_par[i], 1, n)
                for i in range(n_mp)]
        return ca.vertcat(*rows)

    par_c = at_points(ca.reshape(par["friction_profile"], 1, N * d), N * d)
    par_0 = at_points(par["friction_start"], 1)

    mats = collocation_matrices(col, N)
    # per-interval steps h h_ratio_k, repeated at each collocation point (a ratio of exactly
    # 1 leaves every product and quotient of the uniform mesh bit for bit as it was)
    ratio_pts = ca.mtimes(ca.reshape(par["h_ratio"], 1, N), mats["E"])
    zs = ca.DM(model.z_scale)
    ws = ca.DM(model.w_scale)
    F = model.rhs.map(N * d, "thread", threads) if threads > 1 else model.rhs.map(N * d)
    W_pts = ca.mtimes(Wv, mats["E"])
    f, Sf, path = F(Zc * zs, W_pts * ws, kap_c, par_c)
    Z0 = Zn[:, :N]
    dz = ca.mtimes(Z0, mats["A"]) + ca.mtimes(Zc, mats["B"])
    g_def = ca.vec(dz / ca.repmat(h * ratio_pts, nz, 1) - f / zs)
    z_end = ca.mtimes(Z0, mats["A_end"]) + ca.mtimes(Zc, mats["B_end"])
    g_con = ca.vec(Zn[:, 1:] - z_end)
    g_path = ca.vec(path)
    if closed:
        g_bnd = Zn[:, N] - Zn[:, 0]
    else:
        g_bnd = model.load_residual(Zn[:, 0] * zs, kap_0, par_0)
    J = h * ca.dot(ca.DM(mats["w_q"]).T * ratio_pts, Sf) / T_nom
    if regularisation > 0:
        J = J + regularisation * ca.sumsqr(Wv) / (nw * N)
    g = ca.vertcat(g_def, g_con, g_path, g_bnd)
    sizes = [g_def.numel(), g_con.numel(), g_path.numel(), g_bnd.numel()]
    off = np.cumsum([0, *sizes])
    blocks = {k: slice(int(off[i]), int(off[i + 1]))
              for i, k in enumerate(("defect", "continuity", "path", "boundary"))}
    W_phys = Wv * ws
    unpack = ca.Function("unpack", [v], [Zn * zs, Zc * zs, W_phys], ["v"], ["Zn", "Zc", "W"])
    nlp = {"x": v, "p": p, "f": J, "g": g}
    # the MX graphs are large: weighed by their decision variables (lsd_ocp.cache)
    CACHE.put("ocp_nlp", key, (model, nlp, blocks, unpack, key, layout), size=n_v)
    return nlp, blocks, unpack, key, layout


def build_problem(model: OcpModel, track: Any, settings: Any, guess: dict, *,
                  friction: float = 1.0, edges: np.ndarray | None = None) -> OcpProblem:
    """Transcribe the minimum-time problem on ``track`` (direct collocation in ``s``).

    Parameters
    ----------
    model : OcpModel
        From :func:`build_ocp_model`.
    track : Track
        Centreline, curvature and widths (open or closed).
    settings : TransientSettings
        Mesh step, collocation degree and scheme, boundary conditions, ``eps_dw``,
        ``regularisation``, ``nominal_time``.
    guess : dict
        ``Zn`` (n_z, N+1), ``Zc`` (n_z, N d), ``W`` (n_w, N) physical values on this mesh and
        ``time`` [s] (see :mod:`lsd_ocp.ocp.guess`; :func:`mesh` gives the mesh).
    friction : float
        Road friction scale λμ (Sec 7.3.1).
    edges : numpy.ndarray, optional
        Interval edges [m] (N+1,) from 0 to the track length, increasing: a non-uniform mesh
        (:mod:`lsd_ocp.ocp.mesh`); default the uniform mesh of ``settings`` (:func:`mesh`).

    Returns
    -------
    OcpProblem
        Objective: time / nominal time (Eq 7.22 by collocation quadrature) plus the optional
        rate regularisation.  Constraints: collocation defects, continuity, path constraints
        at every collocation point (power <= P_max, Eq 7.12; front and rear axle within the
        track edges, Eq 7.15-7.16), and the boundary conditions (closed: ``z(L) = z(0)``;
        open: loads start quasi-static, plus the 'given' bounds).
    """
    col = collocation(settings.degree, settings.scheme)
    closed = bool(track.closed)
    s_nodes, s_c, h = mesh(track, settings, edges)
    N = s_nodes.size - 1
    d = col.degree
    steps = np.diff(s_nodes) if edges is not None else np.full(N, h)
    h_ratio = steps / h if edges is not None else np.ones(N)
    nlp, blocks, unpack, key, layout = _symbolic_nlp(
        model, col, N, closed, settings.regularisation, int(getattr(settings, "threads", 1)))
    nw = model.n_w

    zl = model.z_lb / model.z_scale
    zu = model.z_ub / model.z_scale
    lb_n = np.tile(zl[:, None], (1, N + 1))
    ub_n = np.tile(zu[:, None], (1, N + 1))
    if not closed and settings.initial == "given":
        U0 = settings.initial_speed if settings.initial_speed is not None else guess["Zn"][0, 0]
        for name, val in (("U", U0), ("V", 0.0), ("r", 0.0), ("psi", 0.0),
                          ("n", settings.initial_offset)):
            i = model.index(name)
            lb_n[i, 0] = ub_n[i, 0] = val / model.z_scale[i]
    lbx = np.concatenate([lb_n.ravel(order="F"), np.tile(zl, N * d), -np.ones(nw * N)])
    ubx = np.concatenate([ub_n.ravel(order="F"), np.tile(zu, N * d), np.ones(nw * N)])

    s_flat = s_c.ravel()  # interval-major, as the mapped path output
    wl = track.width_left_at(s_flat)
    wr = track.width_right_at(s_flat)
    lb_path = np.stack([np.full_like(s_flat, -np.inf), -wl, -wl]).ravel(order="F")
    ub_path = np.stack([np.ones_like(s_flat), wr, wr]).ravel(order="F")
    n_def = blocks["defect"].stop - blocks["defect"].start
    n_con = blocks["continuity"].stop - blocks["continuity"].start
    n_bnd = blocks["boundary"].stop - blocks["boundary"].start
    lbg = np.concatenate([np.zeros(n_def + n_con), lb_path, np.zeros(n_bnd)])
    ubg = np.concatenate([np.zeros(n_def + n_con), ub_path, np.zeros(n_bnd)])

    kap_c = track.kappa_at(s_c).T.ravel(order="F")  # (d, N) column-major = interval-major
    T_nom = settings.nominal_time or float(guess.get("time", N * h / 30.0))
    p0 = layout.pack(friction=friction, eps_dw=settings.eps_dw, h=h, nominal_time=T_nom,
                     kappa=kap_c, kappa_start=float(track.kappa_at(0.0)), h_ratio=h_ratio,
                     friction_profile=track.friction_at(s_c).T.ravel(order="F"),
                     friction_start=float(track.friction_at(0.0)))
    prob = OcpProblem(
        model=model, colloc=col, N=N, h=h, s_nodes=s_nodes, s_colloc=s_c, closed=closed,
        nlp=nlp, key=key, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, x0=np.zeros(lbx.size), p0=p0,
        unpack=unpack, g_blocks=blocks, parameters=layout, steps=h * h_ratio,
    )
    x0 = prob.pack(guess["Zn"], guess["Zc"], guess["W"])
    prob.x0 = np.clip(x0, lbx, ubx)
    return prob


def mesh(track: Any, settings: Any, edges: np.ndarray | None = None
         ) -> tuple[np.ndarray, np.ndarray, float]:
    """The mesh on ``track``: nodes (N+1,), collocation points (N, d) [m] and the (mean) step.

    Without ``edges`` the uniform mesh of ``settings.mesh_step`` (``N = ceil(L / step)``);
    with ``edges`` (N+1,) [m], increasing from 0 to the track length, that mesh (the
    collocation points at ``s_k + tau_j h_k``) and its mean step ``L / N``.
    """
    col = collocation(settings.degree, settings.scheme)
    L = float(track.length)
    if edges is not None:
        s_nodes = np.asarray(edges, dtype=float).copy()
        if (s_nodes.ndim != 1 or s_nodes.size < 3 or abs(s_nodes[0]) > 1e-9
                or abs(s_nodes[-1] - L) > 1e-6 * max(L, 1.0) or np.any(np.diff(s_nodes) <= 0)):
            raise ValueError(f"mesh edges must increase from 0 to the track length {L:g} m "
                             "(at least 2 intervals)")
        s_nodes[0], s_nodes[-1] = 0.0, L
        steps = np.diff(s_nodes)
        return s_nodes, s_nodes[:-1, None] + steps[:, None] * col.tau[None, :], L / steps.size
    step = settings.mesh_step(bool(track.closed))
    N = max(2, int(np.ceil(L / step - 1e-9)))
    h = L / N
    s_nodes = np.linspace(0.0, L, N + 1)
    s_c = s_nodes[:-1, None] + h * col.tau[None, :]
    return s_nodes, s_c, h
