"""Plate (Salisbury) limited-slip differential: locking capacity, thesis Sec 3.1-3.4.

Pure functions of CasADi symbols (SX, MX or floats) for the three-regime locking curve
(Eq 3.5-3.13) and the drive/coast capacity (Eq 3.54-3.55) with the clutch friction of
Eq 3.44-3.46.  The parameters and their static algebra (the friction law, ramp and preload
gradients, clicks, transition geometry) are config (:mod:`lsd_ocp.config.clutch`,
:mod:`lsd_ocp.config.plate_params`), used here.  Each smoothed law has its exact piecewise form
beside it (``*_exact``, plain numpy) so that tests can compare the two.  The Function factory
lives in :mod:`lsd_ocp.models.differential`.

Locking-torque convention (see ``docs/differential.md``): every torque here is the *full*
left/right torque difference ``T_lock = |T_left - T_right|`` of thesis Chapter 3.  ``T_cap`` is
the capacity of the clutch, the largest ``|T_bias|`` it can carry; ``T_in`` (``T_d`` of the
thesis) is the signed input torque, positive on drive and negative on coast.

Smoothing widths (named, in the units of their argument):

* :data:`EPS_T_IN` [Nm]: drive/coast selection ``w = 0.5 (1 + tanh(T_in / EPS_T_IN))``;
* :data:`EPS_PLATE` [Nm]: the Eq 3.13 blend ``0.5 (1 + sin(atan((T_d - t_p) / EPS_PLATE)))``
  (the thesis' own gain, 1 /Nm), the smooth clamp that keeps the square root of Eq 3.6 inside
  its domain, and the floor ``2 EPS_PLATE`` on the transition radius;
* the friction law's floors (:data:`~lsd_ocp.config.clutch.SLIP_SPEED_FLOOR_RPM`,
  :data:`~lsd_ocp.config.clutch.CLAMP_FORCE_FLOOR`) are those of :mod:`lsd_ocp.config.clutch`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp.config.clutch import clutch_friction, clutch_friction_exact, clutch_radius_factor
from lsd_ocp.config.plate_params import PLATE_PARAM_NAMES, PlateParams, transition_geometry
from lsd_ocp.smooth import atan_step, smooth_max, smooth_min, smooth_step

__all__ = [
    "EPS_PLATE",
    "EPS_T_IN",
    "plate_capacity",
    "plate_capacity_exact",
    "plate_capacity_function",
    "plate_locking_curve",
    "plate_locking_curve_exact",
]

#: Input-torque width of the smooth drive/coast selection (Eq 3.54-3.55), Nm.  5 Nm is far below
#: the preload torques (20-150 Nm) and the input torques of a lap (kNm).
EPS_T_IN = 5.0
#: Width of the Eq 3.13 regime blend, Nm (the thesis' atan gain of 1 /Nm).
EPS_PLATE = 1.0


# --------------------------------------------------------------------------------------------
# Three-regime locking curve, Eq 3.5-3.13
# --------------------------------------------------------------------------------------------
def plate_locking_curve(T_d: Any, grad_pp: Any, T_pp: Any, grad_r: Any, T_np: Any, T_pg: Any,
                        eps: float = EPS_PLATE) -> Any:
    """Locking torque of one ramp side against its input torque, Eq 3.5-3.13 (smooth) [Nm].

    ``T_lock = T_p + s1 ((T_tr - T_p) + s2 (T_r - T_tr))`` (Eq 3.13) with the thesis steps
    ``s_i = 0.5 (1 + sin(atan((T_d - t_pi) / eps)))``.  The square root of Eq 3.6 is only
    defined inside the circle, so it is evaluated at the input torque smoothly clamped into
    ``[t_p1, t_p2]`` and continued outside along the tangent lines (the weights then select T_p
    or T_r; a constant continuation made the blend dip below the preload slope next to
    ``t_p1`` when ``t_p1 > 0``); the radius is floored at ``2 eps``.  The argument of the
    root then stays above ``(q_r (1 - g) - eps/2)^2 > 0`` for ``nabla_pp < 1``, so the curve is
    finite and C-infinity for every ``T_d``; it tends to :func:`plate_locking_curve_exact` as
    ``eps -> 0``.

    Parameters
    ----------
    T_d : SX, MX or float
        Input torque of this side [Nm] (>= 0 where the side is active).
    grad_pp : SX, MX or float
        Positive-preload gradient nabla_pp [1], 0 <= nabla_pp < 1.
    T_pp : SX, MX or float
        Static positive preload torque [Nm].
    grad_r : SX, MX or float
        Ramp locking gradient nabla_r [1], > nabla_pp.
    T_np : SX, MX or float
        Negative preload (threshold input torque) [Nm].
    T_pg : SX, MX or float
        Transition preload gain [1].
    eps : float
        Blend and clamp width [Nm].

    Returns
    -------
    SX, MX or float
        T_lock [Nm].
    """
    g = transition_geometry(grad_pp, T_pp, grad_r, T_np, T_pg, q_r_floor=2.0 * eps)
    t_p1, t_p2 = g["t_p1"], g["t_p2"]
    T_p = grad_pp * T_d + T_pp  # Eq 3.5
    T_r = grad_r * (T_d - T_np)  # Eq 3.12
    x_1 = smooth_max(T_d, t_p1, eps)
    x_c = smooth_min(x_1, t_p2, eps)
    # Eq 3.6 at the clamped torque, continued outside [t_p1, t_p2] along its tangent lines (slope
    # nabla_pp below t_p1; nabla_r above t_p2, faded out by 1 - s2 where T_r takes over), so that
    # the blend does not mix a flat piece in next to the tangent points
    s1 = atan_step(T_d - t_p1, 1.0 / eps)
    s2 = atan_step(T_d - t_p2, 1.0 / eps)
    T_tr = (g["q_y"] - ca.sqrt(g["q_r"] ** 2 - (x_c - g["q_x"]) ** 2)  # Eq 3.6
            + grad_pp * (T_d - x_1) + (1.0 - s2) * grad_r * (x_1 - x_c))
    return T_p + s1 * ((T_tr - T_p) + s2 * (T_r - T_tr))  # Eq 3.13


def plate_locking_curve_exact(T_d: Any, grad_pp: float, T_pp: float, grad_r: float,
                              T_np: float, T_pg: float) -> np.ndarray:
    """Piecewise locking curve of Eq 3.5, 3.6 and 3.12 (no blending), numpy [Nm].

    ``T_p`` for ``T_d <= t_p1``, the circular arc for ``t_p1 < T_d <= t_p2``, ``T_r`` beyond.
    With ``q_r = 0`` (no preload) the arc is empty and the curve has a corner.
    """
    T_d = np.asarray(T_d, dtype=float)
    g = {k: float(v) for k, v in transition_geometry(grad_pp, T_pp, grad_r, T_np, T_pg).items()}
    T_p = grad_pp * T_d + T_pp
    T_r = grad_r * (T_d - T_np)
    inside = np.clip(g["q_r"] ** 2 - (T_d - g["q_x"]) ** 2, 0.0, None)
    T_tr = g["q_y"] - np.sqrt(inside)
    return np.where(T_d <= g["t_p1"], T_p, np.where(T_d <= g["t_p2"], T_tr, T_r))


# --------------------------------------------------------------------------------------------
# The drive/coast capacity
# --------------------------------------------------------------------------------------------
def _blend(T_in: Any, drive: Any, coast: Any, eps_t_in: float) -> Any:
    w = smooth_step(T_in, eps_t_in)  # Eq 3.54-3.55, smooth
    return w * drive + (1.0 - w) * coast


def plate_capacity(T_in: Any, dw: Any, params: PlateParams, eps_t_in: float = EPS_T_IN,
                   eps_plate: float = EPS_PLATE) -> Any:
    """Static locking capacity T_cap of a plate LSD, Eq 3.5-3.13, 3.43-3.46, 3.54-3.55 [Nm].

    The drive curve is evaluated at ``T_d = T_in`` and the coast curve at ``T_d = -T_in``; the
    sign of T_in selects between them through ``w = 0.5 (1 + tanh(T_in / eps_t_in))``.  The
    clutch friction mu_p(|dw|, F_clamp) scales T_pp and nabla_r from the reference friction
    (``params.friction.mu_ref``); for ``speed_load`` the clamp load is the one that carries the
    reference-friction capacity, ``F = T_cap,ref / (2/3 z_f mu_ref (r2^3-r1^3)/(r2^2-r1^2))``.

    Parameters
    ----------
    T_in : SX, MX or float
        Signed differential input torque [Nm], > 0 on drive, < 0 on coast.
    dw : SX, MX or float
        Differential speed omega_left - omega_right [rad/s] (clutch slip speed, sign ignored).
    params : PlateParams
        Plate parameters (fields may be symbols).
    eps_t_in : float
        Drive/coast selection width [Nm].
    eps_plate : float
        Eq 3.13 blend width [Nm].

    Returns
    -------
    SX, MX or float
        T_cap >= 0 [Nm], the full left/right torque difference the clutch can carry.
    """
    fr = params.friction
    F_clamp = None
    if fr.model == "speed_load":
        ref = params.sides()
        T_ref = _blend(T_in, plate_locking_curve(T_in, *ref["drive"], eps=eps_plate),
                       plate_locking_curve(-T_in, *ref["coast"], eps=eps_plate), eps_t_in)
        F_clamp = T_ref / (2.0 / 3.0 * params.friction_faces * fr.mu_ref
                           * clutch_radius_factor(params.clutch_inner_radius,
                                                  params.clutch_outer_radius))
    mu = clutch_friction(dw, F_clamp, fr)
    sides = params.sides(mu)
    drive = plate_locking_curve(T_in, *sides["drive"], eps=eps_plate)
    coast = plate_locking_curve(-T_in, *sides["coast"], eps=eps_plate)
    return _blend(T_in, drive, coast, eps_t_in)


def plate_capacity_exact(T_in: Any, dw: Any, params: PlateParams) -> np.ndarray:
    """Piecewise static capacity: sign switch (Eq 3.54-3.55) and exact curves, numpy [Nm].

    The friction is Eq 3.44-3.46 without the slip-speed floor (and, for ``speed_load``, the
    clamp load of the exact reference-friction curve); ``T_in = 0`` takes the drive side.
    """
    T_in, dw = np.broadcast_arrays(np.asarray(T_in, float), np.asarray(dw, float))
    fr = params.friction
    ref = params.sides()
    K = float(clutch_radius_factor(params.clutch_inner_radius, params.clutch_outer_radius))

    def curve(side_args: dict[str, tuple[Any, ...]], t: float) -> float:
        side = "drive" if t >= 0 else "coast"
        return float(plate_locking_curve_exact(abs(t), *[float(a) for a in side_args[side]]))

    out = np.empty(T_in.shape)
    for i in np.ndindex(T_in.shape):
        t = float(T_in[i])
        F = None
        if fr.model == "speed_load":
            F = curve(ref, t) / (2.0 / 3.0 * float(params.friction_faces) * fr.mu_ref * K)
        mu = float(clutch_friction_exact(dw[i], F, fr))
        out[i] = curve(params.sides(mu), t)
    return out


def plate_capacity_function(params: PlateParams | None = None, eps_t_in: float = EPS_T_IN,
                            eps_plate: float = EPS_PLATE) -> ca.Function:
    """``plate_capacity(T_in, dw, p) -> T_cap`` as a CasADi Function, for fitters.

    ``p`` holds the parameters named in :data:`PLATE_PARAM_NAMES` (SI: rad, 1, Nm, m); the
    friction law is fixed from ``params.friction``.  Use ``.map(n)`` to evaluate many points or
    many parameter sets at once.

    Parameters
    ----------
    params : PlateParams, optional
        Supplies the friction law (default: Table 3.2, Eq 3.44).
    eps_t_in, eps_plate : float
        Smoothing widths [Nm].
    """
    base = params if params is not None else PlateParams(0.6, 0.8, 12)
    T_in = ca.SX.sym("T_in")
    dw = ca.SX.sym("dw")
    p = ca.SX.sym("p", len(PLATE_PARAM_NAMES))
    T_cap = plate_capacity(T_in, dw, base.with_vector(p), eps_t_in, eps_plate)
    f = ca.Function("plate_capacity", [T_in, dw, p], [T_cap], ["T_in", "dw", "p"], ["T_cap"])
    if f.has_free():
        raise RuntimeError("plate_capacity Function has free symbols")
    return f
