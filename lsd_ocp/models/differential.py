"""Differential models: open, locked, plate (Salisbury), viscous coupling, VCP and active.

Entry point of the differential physics (thesis Chapter 3, Sec 4.1.6-4.1.7, Sec 5.7).  The
plate and viscous laws live in :mod:`lsd_ocp.models.plate` and :mod:`lsd_ocp.models.viscous`,
their parameters in :mod:`lsd_ocp.config.clutch`, :mod:`lsd_ocp.config.plate_params` and
:mod:`lsd_ocp.config.viscous_params`, and all are re-exported here; this module adds the clutch
law, the active clutch, the thesis converters, the model values ``lsd-ocp check`` lists
(:func:`derived_rows`) and the factory :func:`build_differential`, which wraps a configured
differential once in a :class:`casadi.Function` named ``"diff"``::

    T_bias, T_cap, xdot = diff(T_in, dw, x, u)

Conventions (``docs/conventions.md``, ``docs/differential.md``):

* ``dw = omega_left - omega_right`` of the driven axle [rad/s];
* ``T_bias = T_left - T_right`` [Nm], the signed difference of the torques delivered to the two
  output shafts; friction and viscous devices move torque to the slower wheel, so ``T_bias``
  has the sign of ``-dw``;
* ``T_lock = |T_bias|``, the full left/right difference of thesis Chapter 3 and Eq 4.22-4.24
  (Chapter 7 and Sec 5.7.1 use half of it: :func:`to_thesis_ch7`, :func:`from_thesis_ch7`);
* ``T_cap >= 0`` [Nm], the capacity of the friction clutch (the largest |T_bias| it can carry;
  0 for the open diff and the pure VC);
* ``T_in`` [Nm], the signed input torque: > 0 on drive, < 0 on coast (Sec 3.1, Eq 3.1-3.4).

The clutch law is ``T_bias = -T_cap tanh(dw / eps_dw) - T_vc(dw, theta)`` (Coulomb-style
regularisation, ``EPS_DW`` of :mod:`lsd_ocp.smooth`); "locked" shows up as
``|dw| << LOCK_THRESHOLD`` with ``|T_bias| < T_cap``.  :func:`coulomb_bias_exact` keeps the
set-valued law beside it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp.config.clutch import (
    CLAMP_FORCE_FLOOR,
    LOCKED_CAPACITY,
    RPM,
    SLIP_SPEED_FLOOR_RPM,
    TABLE_3_2,
    ActiveParams,
    ClutchFriction,
    clutch_friction,
    clutch_friction_exact,
    clutch_radius_factor,
)
from lsd_ocp.config.plate_params import (
    PLATE_PARAM_NAMES,
    PlateParams,
    contact_angles,
    negative_preload_from_clicks,
    preload_from_clicks,
    preload_gradient_from_geometry,
    ramp_force_ratio,
    ramp_gradient,
    transition_geometry,
)
from lsd_ocp.config.viscous_params import KELVIN, ViscousParams
from lsd_ocp.models.plate import (
    EPS_PLATE,
    EPS_T_IN,
    plate_capacity,
    plate_capacity_exact,
    plate_capacity_function,
    plate_locking_curve,
    plate_locking_curve_exact,
)
from lsd_ocp.models.viscous import (
    vc_critical_shear_rate,
    vc_effective_radius,
    vc_shear_rate,
    vc_temperature_rate,
    vc_torque,
    vc_torque_quadrature,
    vc_viscosity,
    vc_viscosity_temperature,
)
from lsd_ocp.smooth import EPS_DW

__all__ = [
    "CLAMP_FORCE_FLOOR",
    "DIFF_INPUTS",
    "DIFF_OUTPUTS",
    "DIFF_PARAMETERS",
    "EPS_DW",
    "EPS_PLATE",
    "EPS_T_IN",
    "KELVIN",
    "LOCKED_CAPACITY",
    "LOCK_THRESHOLD",
    "PLATE_PARAM_NAMES",
    "RPM",
    "SLIP_SPEED_FLOOR_RPM",
    "TABLE_3_2",
    "ActiveParams",
    "ClutchFriction",
    "DiffModel",
    "PlateParams",
    "ViscousParams",
    "active_capacity",
    "build_differential",
    "clutch_friction",
    "clutch_friction_exact",
    "clutch_radius_factor",
    "contact_angles",
    "coulomb_bias",
    "coulomb_bias_exact",
    "derived_rows",
    "from_thesis_ch7",
    "is_locked_state",
    "negative_preload_from_clicks",
    "plate_capacity",
    "plate_capacity_exact",
    "plate_capacity_function",
    "plate_locking_curve",
    "plate_locking_curve_exact",
    "preload_from_clicks",
    "preload_gradient_from_geometry",
    "ramp_force_ratio",
    "ramp_gradient",
    "to_thesis_ch7",
    "transition_geometry",
    "vc_critical_shear_rate",
    "vc_effective_radius",
    "vc_shear_rate",
    "vc_temperature_rate",
    "vc_torque",
    "vc_torque_quadrature",
    "vc_viscosity",
    "vc_viscosity_temperature",
]

#: |dw| below which a clutch is reported as locked, rad/s (thesis Sec 4.1.7, Sec 7.2.1).
LOCK_THRESHOLD = 0.1
#: Input names of the ``diff`` Function.
DIFF_INPUTS = ("T_in", "dw", "x", "u")
#: Output names of the ``diff`` Function.
DIFF_OUTPUTS = ("T_bias", "T_cap", "xdot")
#: Differential quantities that :func:`build_differential` can take as the Function's input
#: ``p`` instead of constants (SI), per type: fields of
#: :class:`~lsd_ocp.config.plate_params.PlateParams` (ramp angles [rad], the positive preload
#: ``preload_torque`` and the negative preloads [Nm] as resolved torques, ``friction_faces``
#: as a real number [1], clutch radii [m]) and of
#: :class:`~lsd_ocp.config.viscous_params.ViscousParams` (``shear_faces`` [1],
#: ``base_viscosity`` [m^2/s]); a VCP names them ``plate.<field>`` and ``viscous.<field>``.
_PLATE_FIELDS = ("ramp_angle_drive", "ramp_angle_coast", "preload_torque",
                 "negative_preload_drive", "negative_preload_coast", "friction_faces",
                 "clutch_inner_radius", "clutch_outer_radius")
_VISCOUS_FIELDS = ("shear_faces", "base_viscosity")
DIFF_PARAMETERS: dict[str, tuple[str, ...]] = {
    "plate": _PLATE_FIELDS,
    "viscous": _VISCOUS_FIELDS,
    "vcp": tuple(f"plate.{n}" for n in _PLATE_FIELDS)
    + tuple(f"viscous.{n}" for n in _VISCOUS_FIELDS),
}


# --------------------------------------------------------------------------------------------
# Clutch law and conventions
# --------------------------------------------------------------------------------------------
def coulomb_bias(T_cap: Any, dw: Any, eps: float = EPS_DW) -> Any:
    """Smooth Coulomb clutch law ``T_bias = -T_cap tanh(dw / eps)`` [Nm].

    Parameters
    ----------
    T_cap : SX, MX or float
        Clutch capacity >= 0 [Nm].
    dw : SX, MX or float
        omega_left - omega_right [rad/s].
    eps : float
        Differential-speed width [rad/s] (``EPS_DW`` = 0.05 rad/s).

    Returns
    -------
    SX, MX or float
        T_bias = T_left - T_right [Nm], opposing dw.
    """
    return -T_cap * ca.tanh(dw / eps)


def coulomb_bias_exact(T_cap: Any, dw: Any, T_demand: Any = 0.0) -> np.ndarray:
    """Set-valued Coulomb law, numpy [Nm].

    Slipping (``dw != 0``): ``T_bias = -T_cap sign(dw)``.  Sticking (``dw == 0``): the clutch
    carries whatever bias the rest of the driveline demands, ``T_demand``, up to its capacity,
    ``T_bias = clip(T_demand, -T_cap, T_cap)``.
    """
    T_cap, dw, T_demand = np.broadcast_arrays(*(np.asarray(a, float) for a in
                                                (T_cap, dw, T_demand)))
    return np.where(dw != 0.0, -T_cap * np.sign(dw), np.clip(T_demand, -T_cap, T_cap))


def is_locked_state(dw: Any) -> np.ndarray:
    """Report the lock state with the thesis threshold ``|dw| < 0.1 rad/s`` (Sec 4.1.7)."""
    return np.abs(np.asarray(dw, float)) < LOCK_THRESHOLD


def to_thesis_ch7(T: Any) -> Any:
    """lsd-ocp T_bias or T_lock -> the T_lock of thesis Eq 7.3 and Sec 5.7.1 (half) [Nm].

    Eq 7.3 gives ``T3 - T4 = 2 T_lock,ch7``, so ``T_lock,ch7 = T_bias / 2`` (sign kept: Eq 7.14
    makes T_lock,ch7 positive when the right wheel is faster, as T_bias is).
    """
    return 0.5 * T


def from_thesis_ch7(T_ch7: Any) -> Any:
    """The T_lock of thesis Eq 7.3 / Sec 5.7.1 -> lsd-ocp T_bias or T_lock (double) [Nm]."""
    return 2.0 * T_ch7


# --------------------------------------------------------------------------------------------
# Active clutch, Eq 5.18
# --------------------------------------------------------------------------------------------
def active_capacity(p: Any, dw: Any, params: ActiveParams) -> Any:
    """Capacity of the pressure-actuated clutch, Eq 5.18 (corrected) [Nm].

    ``T_cap = 2/3 p H_a z_f mu_p (r2^3 - r1^3)/(r2^2 - r1^2)``: Eq 3.41 with the clamp load
    ``F = p H_a`` on ``z_f`` faces.  (Eq 5.18 prints ``H_p / H_a`` and omits z_f; force is
    pressure times area.)  Linear in p for the ``constant`` and ``speed`` friction laws.

    Parameters
    ----------
    p : SX, MX or float
        Clutch pressure H_p [Pa].
    dw : SX, MX or float
        Differential (slip) speed [rad/s].
    params : ActiveParams
        Clutch parameters.
    """
    F = p * params.piston_area
    mu = clutch_friction(dw, F, params.friction)
    K = clutch_radius_factor(params.clutch_inner_radius, params.clutch_outer_radius)
    return 2.0 / 3.0 * F * params.friction_faces * mu * K


def derived_rows(cfg: Any) -> list[tuple[str, float, str]]:
    """(name, value, unit) rows of model values that ``lsd-ocp check`` lists after a
    differential section's own ``describe()`` rows: for a viscous coupling the viscosity at
    its operating temperature (Eq 3.56) and the torque at 50 rpm (Eq 3.66), for the active
    clutch its capacity at the highest pressure (Eq 5.18); none for the other types.

    Parameters
    ----------
    cfg : DiffConfig
        A validated ``differential:`` section (a VCP's rows are its coupling's, ``viscous.``).
    """
    if cfg.type == "vcp":
        return [(f"viscous.{n}", v, u) for n, v, u in derived_rows(cfg.viscous)]
    if cfg.type == "viscous":
        p = cfg.params()
        theta = p.operating_temperature
        return [
            ("viscosity_at_operating_temperature", float(vc_viscosity_temperature(theta, p)),
             "m^2/s"),
            ("T_vc_at_50rpm", float(vc_torque(50.0 * RPM, theta, p)), "Nm"),
        ]
    if cfg.type == "active":
        p = cfg.params()
        ref = p.friction.reference_slip_speed
        return [("T_cap_at_pressure_max", float(active_capacity(p.pressure_max, ref, p)), "Nm")]
    return []


# --------------------------------------------------------------------------------------------
# Factory
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DiffModel:
    """A differential wrapped as ``diff(T_in, dw, x, u) -> (T_bias, T_cap, xdot)``.

    Attributes
    ----------
    function : casadi.Function
        Named ``"diff"``; inputs ``T_in`` [Nm], ``dw`` [rad/s], ``x`` (n_x), ``u`` (n_u);
        outputs ``T_bias`` [Nm], ``T_cap`` [Nm], ``xdot`` (n_x).
    kind : str
        ``open``, ``locked``, ``plate``, ``viscous``, ``vcp`` or ``active``.
    n_x, x_names, x_units, x0 : int, tuple, tuple, numpy.ndarray
        States (``T_cap_lag`` [Nm], ``theta_vc`` [K]) and their initial values.
    n_u, u_names, u_units, u_lb, u_ub : int, tuple, tuple, numpy.ndarray, numpy.ndarray
        Inputs (``p_clutch`` [Pa] for the active diff) and their bounds.
    is_locked : bool
        True for the locked axle: a problem builder may impose omega_left = omega_right
        exactly instead of using the stiff law.
    is_open : bool
        True for the open differential (T_bias = 0).
    dynamic : bool
        Whether the lag / fluid-temperature states are included.
    eps_dw : float
        Width of the clutch law [rad/s].
    p_names : tuple of str
        Names (:data:`DIFF_PARAMETERS`) of the Function's fifth input ``p``, in order; empty:
        the Function has the four inputs of :data:`DIFF_INPUTS`.
    """

    function: ca.Function
    kind: str
    n_x: int
    x_names: tuple[str, ...]
    x_units: tuple[str, ...]
    x0: np.ndarray
    n_u: int
    u_names: tuple[str, ...]
    u_units: tuple[str, ...]
    u_lb: np.ndarray
    u_ub: np.ndarray
    is_locked: bool
    is_open: bool
    dynamic: bool
    eps_dw: float
    p_names: tuple[str, ...] = ()


def build_differential(cfg: Any, dynamic: bool = False, *, eps_dw: float = EPS_DW,
                       parameters: Sequence[str] = ()) -> DiffModel:
    """Wrap a configured differential once in the ``diff`` Function.

    Parameters
    ----------
    cfg : DiffConfig
        A validated ``differential:`` section (:mod:`lsd_ocp.config.differential`).
    dynamic : bool
        False (QSS and GG problems): no states; T_cap is the static capacity and the VC fluid
        sits at its operating temperature.  True (time simulation, transient OCP): the plate
        capacity follows its static value with the first-order lag of Eq 3.52
        (``dT_cap/dt = (T_cap,static - T_cap) / tau``, state ``T_cap_lag``, x0 = 0 Nm) and the
        VC fluid temperature obeys Eq 3.68 (state ``theta_vc``, x0 = operating temperature).
    eps_dw : float
        Width of the clutch law ``tanh(dw / eps_dw)`` [rad/s].
    parameters : sequence of str
        Quantities of :data:`DIFF_PARAMETERS` (SI) that become the Function's fifth input
        ``p`` (in this order) instead of constants, so that one Function serves differentials
        that differ only in them (the transient OCP's car parameters).

    Returns
    -------
    DiffModel
        The Function and its state/input metadata.
    """
    kind = cfg.type
    p_names = tuple(parameters)
    allowed = DIFF_PARAMETERS.get(kind, ())
    bad = [n for n in p_names if n not in allowed]
    if bad:
        raise ValueError(f"the {kind!r} differential has no parameter {', '.join(bad)}"
                         + (f" (it has {', '.join(allowed)})" if allowed else ""))
    p_sym = ca.SX.sym("p", len(p_names))
    given = {n: p_sym[i] for i, n in enumerate(p_names)}

    def _with(params: Any, prefix: str) -> Any:
        """``params`` with the fields named in ``given`` (under ``prefix``) as symbols."""
        fields = {n[len(prefix):]: v for n, v in given.items() if n.startswith(prefix)}
        return replace(params, **fields) if fields else params

    T_in = ca.SX.sym("T_in")
    dw = ca.SX.sym("dw")
    x_names: list[str] = []
    x_units: list[str] = []
    x0: list[float] = []
    u_names: list[str] = []
    u_units: list[str] = []
    u_lb: list[float] = []
    u_ub: list[float] = []

    plate: PlateParams | None = None
    visc: ViscousParams | None = None
    if kind in ("plate", "vcp"):
        plate = _with(cfg.plate_params() if kind == "vcp" else cfg.params(),
                      "plate." if kind == "vcp" else "")
        if dynamic:
            x_names.append("T_cap_lag")
            x_units.append("Nm")
            x0.append(0.0)
    if kind in ("viscous", "vcp"):
        visc = _with(cfg.viscous_params() if kind == "vcp" else cfg.params(),
                     "viscous." if kind == "vcp" else "")
        if dynamic:
            x_names.append("theta_vc")
            x_units.append("K")
            x0.append(visc.operating_temperature)
    if kind == "active":
        active: ActiveParams = cfg.params()
        u_names.append("p_clutch")
        u_units.append("Pa")
        u_lb.append(active.pressure_min)
        u_ub.append(active.pressure_max)

    x = ca.SX.sym("x", len(x_names))
    u = ca.SX.sym("u", len(u_names))
    xdot: list[Any] = []
    T_cap: Any = ca.SX(0.0)
    T_visc: Any = ca.SX(0.0)

    if kind == "open":
        pass
    elif kind == "locked":
        T_cap = ca.SX(float(cfg.capacity))
    elif kind == "active":
        T_cap = active_capacity(u[0], dw, active)
    elif kind not in ("plate", "viscous", "vcp"):
        raise ValueError(f"unknown differential type {kind!r}")

    if plate is not None:
        T_static = plate_capacity(T_in, dw, plate)
        if dynamic:
            T_cap = x[0]
            xdot.append((T_static - x[0]) / plate.lag_time_constant)  # Eq 3.52, 3.54-3.55
        else:
            T_cap = T_static
    if visc is not None:
        theta = x[len(x_names) - 1] if dynamic else visc.operating_temperature
        T_visc = vc_torque(dw, theta, visc)  # Eq 3.66
        if dynamic:
            xdot.append(dw * T_visc / (visc.fluid_mass * visc.specific_heat))  # Eq 3.68

    T_bias = coulomb_bias(T_cap, dw, eps_dw) - T_visc  # Eq 3.69-3.70 for the VCP
    xdot_v = ca.vertcat(*xdot) if xdot else ca.SX(0, 1)
    ins, in_names = [T_in, dw, x, u], list(DIFF_INPUTS)
    if p_names:
        ins, in_names = [*ins, p_sym], [*in_names, "p"]
    f = ca.Function("diff", ins, [T_bias, T_cap, xdot_v], in_names, list(DIFF_OUTPUTS))
    if f.has_free():
        raise RuntimeError(f"diff Function ({kind}) has free symbols: {f.get_free()}")
    return DiffModel(
        function=f,
        kind=kind,
        n_x=len(x_names),
        x_names=tuple(x_names),
        x_units=tuple(x_units),
        x0=np.array(x0, dtype=float),
        n_u=len(u_names),
        u_names=tuple(u_names),
        u_units=tuple(u_units),
        u_lb=np.array(u_lb, dtype=float),
        u_ub=np.array(u_ub, dtype=float),
        is_locked=kind == "locked",
        is_open=kind == "open",
        dynamic=dynamic,
        eps_dw=eps_dw,
        p_names=p_names,
    )
