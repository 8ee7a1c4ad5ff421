"""Plate (Salisbury) limited-slip differential: locking capacity, thesis Sec 3.1-3.4.

Pure functions of CasADi symbols (SX, MX or floats) for the clutch friction (Eq 3.44-3.46), the
ramp locking gradient (Eq 3.32-3.43), the pinion-mate preload gradient (Eq 3.14-3.31), the
adjuster clicks (Eq 3.48-3.51), the three-regime locking curve (Eq 3.5-3.13) and the
drive/coast selection (Eq 3.54-3.55).  Each smoothed law has its exact piecewise form beside it
(``*_exact``, plain numpy) so that tests can compare the two.  The Function factory lives in
:mod:`lsd_ocp.models.differential`.

Locking-torque convention (see ``docs/differential.md``): every torque here is the *full*
left/right torque difference ``T_lock = |T_left - T_right|`` of thesis Chapter 3.  ``T_cap`` is
the capacity of the clutch, the largest ``|T_bias|`` it can carry; ``T_in`` (``T_d`` of the
thesis) is the signed input torque, positive on drive and negative on coast.

Smoothing widths (named, in the units of their argument):

* :data:`EPS_T_IN` [Nm]: drive/coast selection ``w = 0.5 (1 + tanh(T_in / EPS_T_IN))``;
* :data:`EPS_PLATE` [Nm]: the Eq 3.13 blend ``0.5 (1 + sin(atan((T_d - t_p) / EPS_PLATE)))``
  (the thesis' own gain, 1 /Nm), the smooth clamp that keeps the square root of Eq 3.6 inside
  its domain, and the floor ``2 EPS_PLATE`` on the transition radius;
* :data:`SLIP_SPEED_FLOOR_RPM` [rpm]: the friction fit is evaluated at
  ``sqrt(n**2 + floor**2)`` because its ``n**0.1`` term has an infinite slope at ``n = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

import casadi as ca
import numpy as np

from lsd_ocp.models.smooth import atan_step, smooth_max, smooth_min, smooth_step

__all__ = [
    "CLAMP_FORCE_FLOOR",
    "EPS_CLAMP_FORCE",
    "EPS_PLATE",
    "EPS_T_IN",
    "PLATE_PARAM_NAMES",
    "RPM",
    "SLIP_SPEED_FLOOR_RPM",
    "TABLE_3_2",
    "VEHICLE_CLUTCH_RADII_MM",
    "VEHICLE_CLUTCH_SCALE",
    "ClutchFriction",
    "PlateParams",
    "clutch_friction",
    "clutch_friction_exact",
    "clutch_radius_factor",
    "contact_angles",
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
    "transition_geometry",
]

#: One revolution per minute in rad/s.
RPM = 2.0 * math.pi / 60.0
#: Input-torque width of the smooth drive/coast selection (Eq 3.54-3.55), Nm.  5 Nm is far below
#: the preload torques (20-150 Nm) and the input torques of a lap (kNm).
EPS_T_IN = 5.0
#: Width of the Eq 3.13 regime blend, Nm (the thesis' atan gain of 1 /Nm).
EPS_PLATE = 1.0
#: Slip speed below which the Eq 3.44 fit is not extrapolated, rpm (about the thesis' 0.1 rad/s
#: lock threshold).  The fit is evaluated at sqrt(n**2 + floor**2).
SLIP_SPEED_FLOOR_RPM = 1.0
#: Clamp load below which Eq 3.45 is not extrapolated, N (its c6 < 0 term diverges at 0 N).
CLAMP_FORCE_FLOOR = 500.0
#: Width of the smooth floor on the clamp load, N.
EPS_CLAMP_FORCE = 100.0

#: Molybdenum disc in SAE 75W90 at 80 degC, thesis Table 3.2: (c1, ..., c7).
TABLE_3_2 = (0.075, 1.232, -0.042, 0.095, 3.200, -0.695, 0.105)

#: Clutch of the thesis' Chapter 5-7 vehicle differential (issue 20), which the thesis does not
#: give: the rig clutch radii (70.0 / 89.4 mm, backed out of Table 3.5; the schema's defaults)
#: scaled by one factor s at the rig's ramp contact radius R_rr = 44.49 mm.  s was identified
#: from Fig 5.9 alone by ``scripts/identify_clutch.py`` (s = 0.1556; docs/differential.md,
#: "Vehicle differential"); it scales nabla_r (Eq 3.43) and nothing else.
VEHICLE_CLUTCH_SCALE = 0.1556
#: (r_c1, r_c2) of the vehicle clutch [mm]: 0.1556 x (70.0, 89.4) to 0.01 mm, as in
#: ``configs/diffs/vehicle_plate.yaml`` (a test checks that they agree).  The default clutch of a
#: plate fitted by ``fit-passive`` to an active or optimal source (docs/fit.md).
VEHICLE_CLUTCH_RADII_MM = (10.89, 13.91)


# --------------------------------------------------------------------------------------------
# Clutch friction, Eq 3.44-3.46
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClutchFriction:
    """Clutch-disc friction law mu_p(slip speed, clamp load), thesis Sec 3.1.3.

    Attributes
    ----------
    model : {"constant", "speed", "speed_load"}
        ``constant``: ``mu_p``; ``speed``: Eq 3.44; ``speed_load``: Eq 3.46.
    mu_p : float
        Constant friction coefficient [1] (``model="constant"`` only).
    c : tuple of float
        Curve-fit coefficients c1..c7 of Eq 3.44-3.45 [1]; slip speed in rpm, load in N.
    clamp_force_ref : float
        Reference clamp load F_cref of the speed test [N] (7 kN, Sec 3.1.3).
    clamp_force_floor : float
        Clamp load below which Eq 3.45 is held constant [N].
    reference_slip_speed : float
        Slip speed at which torques given in Nm (the preload) are stated, and at which
        ``mu_ref`` is evaluated [rad/s] (40 rpm, the rig tests of Sec 3.3).
    slip_speed_floor : float
        Slip speed below which Eq 3.44 is not extrapolated [rad/s].
    """

    model: Literal["constant", "speed", "speed_load"] = "speed"
    mu_p: float = 0.11
    c: tuple[float, ...] = TABLE_3_2
    clamp_force_ref: float = 7000.0
    clamp_force_floor: float = CLAMP_FORCE_FLOOR
    reference_slip_speed: float = 40.0 * RPM
    slip_speed_floor: float = SLIP_SPEED_FLOOR_RPM * RPM

    @property
    def mu_ref(self) -> float:
        """Friction at the reference slip speed and reference clamp load [1]."""
        return float(clutch_friction(self.reference_slip_speed, self.clamp_force_ref, self))


def clutch_friction(slip_speed: Any, clamp_force: Any = None,
                    friction: ClutchFriction | None = None) -> Any:
    """Clutch-disc friction coefficient mu_p, Eq 3.44-3.46 (smooth) [1].

    ``mu = (c1 tanh(c2 n) + c3 n**0.1 + c4) * (c5 F**c6 + c7) / (c5 F_cref**c6 + c7)`` with the
    slip speed ``n`` in rpm and the clamp load ``F`` in N.  The slip-speed unit is rpm because
    then the speed fit at 40 rpm (0.109) agrees with the load fit at the reference load of the
    speed test, 7 kN (0.112), within 2.3 %; read in rad/s it would be 0.122 (+8.7 %).

    Parameters
    ----------
    slip_speed : SX, MX or float
        Clutch slip speed [rad/s]; lsd-ocp uses the differential speed ``dw`` (sign ignored).
        The fit is evaluated at ``sqrt(n**2 + n_floor**2)`` (C-infinity, >= the floor).
    clamp_force : SX, MX, float or None
        Pack clamp load F_clamp [N]; used by ``model="speed_load"`` only (smoothly floored at
        ``friction.clamp_force_floor``).
    friction : ClutchFriction, optional
        The law and its coefficients (default: Eq 3.44 with Table 3.2).

    Returns
    -------
    SX, MX or float
        mu_p [1].
    """
    fr = friction if friction is not None else ClutchFriction()
    if fr.model == "constant":
        return fr.mu_p + 0.0 * slip_speed
    c1, c2, c3, c4, c5, c6, c7 = fr.c
    n_floor = fr.slip_speed_floor / RPM
    n = ca.sqrt((slip_speed / RPM) ** 2 + n_floor**2)
    mu = c1 * ca.tanh(c2 * n) + c3 * n**0.1 + c4
    if fr.model == "speed_load":
        if clamp_force is None:
            raise ValueError("friction model 'speed_load' needs the clamp force")
        f = smooth_max(clamp_force, fr.clamp_force_floor, EPS_CLAMP_FORCE)
        mu = mu * (c5 * f**c6 + c7) / (c5 * fr.clamp_force_ref**c6 + c7)
    return mu


def clutch_friction_exact(slip_speed: Any, clamp_force: Any = None,
                          friction: ClutchFriction | None = None) -> np.ndarray:
    """Eq 3.44-3.46 exactly as printed (no floors), numpy; for comparisons [1]."""
    fr = friction if friction is not None else ClutchFriction()
    w = np.abs(np.asarray(slip_speed, dtype=float))
    if fr.model == "constant":
        return np.full_like(w, fr.mu_p)
    c1, c2, c3, c4, c5, c6, c7 = fr.c
    n = w / RPM
    mu = c1 * np.tanh(c2 * n) + c3 * n**0.1 + c4
    if fr.model == "speed_load":
        f = np.asarray(clamp_force, dtype=float)
        mu = mu * (c5 * f**c6 + c7) / (c5 * fr.clamp_force_ref**c6 + c7)
    return mu


# --------------------------------------------------------------------------------------------
# Gradients and preloads, Eq 3.14-3.51
# --------------------------------------------------------------------------------------------
def ramp_force_ratio(ramp_angle: Any, mu_r: Any) -> Any:
    """Clamp force per unit tangential ramp force, Eq 3.37 [1].

    ``(cos th - mu_r sin th) / (sin th + mu_r cos th)``; it falls as the ramp angle rises and
    reaches zero at ``th = atan(1 / mu_r)`` (82.6 deg for mu_r = 0.13), where the ramps self-lock.

    Parameters
    ----------
    ramp_angle : SX, MX or float
        Ramp angle theta_r [rad].
    mu_r : SX, MX or float
        Ramp-crosspin friction coefficient [1].
    """
    return (ca.cos(ramp_angle) - mu_r * ca.sin(ramp_angle)) / (
        ca.sin(ramp_angle) + mu_r * ca.cos(ramp_angle)
    )


def clutch_radius_factor(r_c1: Any, r_c2: Any) -> Any:
    """Uniform-pressure radius factor ``(r2**3 - r1**3) / (r2**2 - r1**2)`` of Eq 3.41 [m].

    (2/3 of it is the effective friction radius of an annular face.)

    Parameters
    ----------
    r_c1, r_c2 : SX, MX or float
        Inner and outer friction-face radii [m], ``r_c1 < r_c2``.
    """
    return (r_c1 * r_c1 + r_c1 * r_c2 + r_c2 * r_c2) / (r_c1 + r_c2)


def ramp_gradient(ramp_angle: Any, mu_r: Any, R_rr: Any, mu_p: Any, z_f: Any,
                  r_c1: Any, r_c2: Any) -> Any:
    """Ramp locking gradient nabla_r = dT_lock/dT_in in the ramp regime, Eq 3.43 [1].

    ``nabla_r = 2 / (3 R_rr) * ramp_force_ratio * mu_p * z_f * (r2^3 - r1^3)/(r2^2 - r1^2)``.

    Parameters
    ----------
    ramp_angle : SX, MX or float
        Ramp angle theta_r [rad] (drive or coast).
    mu_r : SX, MX or float
        Ramp-crosspin friction coefficient [1].
    R_rr : SX, MX or float
        Effective ramp-crosspin contact radius [m].
    mu_p : SX, MX or float
        Clutch-disc friction coefficient [1].
    z_f : SX, MX or float
        Number of friction faces [1].
    r_c1, r_c2 : SX, MX or float
        Inner and outer clutch radii [m].
    """
    return (2.0 / (3.0 * R_rr) * ramp_force_ratio(ramp_angle, mu_r) * mu_p * z_f
            * clutch_radius_factor(r_c1, r_c2))


def contact_angles(r_s: Any, r_p1: Any, r_p2: Any) -> tuple[Any, Any]:
    """Contact angles of the spherical pinion-mate back face from its radii, Eq 3.19 [rad].

    With ``r = r_s cos(alpha)`` the outer contact radius has the smaller angle; the angles are
    returned ordered ``(alpha_p1, alpha_p2) = (acos(r_p2/r_s), acos(r_p1/r_s))`` so that
    ``alpha_p2 > alpha_p1`` and xi of Eq 3.25 is positive (Eq 3.23 assumes that order).

    Parameters
    ----------
    r_s : SX, MX or float
        Radius of the spherical back face [m].
    r_p1, r_p2 : SX, MX or float
        Inner and outer contact radii about the pinion axis [m], ``r_p1 < r_p2 < r_s``.
    """
    return ca.acos(r_p2 / r_s), ca.acos(r_p1 / r_s)


def preload_gradient_from_geometry(mu_pm: Any, r_s: Any, alpha_p1: Any, alpha_p2: Any,
                                   r_p1: Any, r_p2: Any, d_m1: Any, pressure_angle: Any,
                                   pitch_cone_angle: Any) -> Any:
    """Positive-preload gradient nabla_pp from the pinion-mate back-face friction, Eq 3.31 [1].

    ``nabla_pp = 2 mu_pm r_s^3 xi / (d_m1 (r_p2^2 - r_p1^2)) tan(alpha) sin(delta_p)`` with
    ``xi = (alpha_p2 - alpha_p1) + (sin 2 alpha_p2 - sin 2 alpha_p1) / 2`` (Eq 3.25).

    Parameters
    ----------
    mu_pm : SX, MX or float
        Pinion-mate back-face friction coefficient [1].
    r_s : SX, MX or float
        Radius of the spherical back face [m].
    alpha_p1, alpha_p2 : SX, MX or float
        Contact angles on the back face [rad], ``alpha_p2 > alpha_p1`` (see
        :func:`contact_angles`).
    r_p1, r_p2 : SX, MX or float
        Inner and outer contact radii [m].
    d_m1 : SX, MX or float
        Mean pitch-cone diameter of the pinion mate [m].
    pressure_angle : SX, MX or float
        Gear-mesh pressure angle alpha_p [rad].
    pitch_cone_angle : SX, MX or float
        Pinion-mate pitch-cone angle delta_p [rad].
    """
    xi = (alpha_p2 - alpha_p1) + 0.5 * (ca.sin(2.0 * alpha_p2) - ca.sin(2.0 * alpha_p1))
    return (2.0 * mu_pm * r_s**3 * xi / (d_m1 * (r_p2 * r_p2 - r_p1 * r_p1))
            * ca.tan(pressure_angle) * ca.sin(pitch_cone_angle))


def preload_from_clicks(n_c: Any, n_ct: Any, t_hp: Any, k_b: Any, z_f: Any, mu_p: Any,
                        r_c1: Any, r_c2: Any, n_c0: Any = 0.0) -> Any:
    """Static positive preload torque T_pp from adjuster clicks, Eq 3.48-3.49 [Nm].

    ``T_pp = 2/3 * (n_c - n_c0)/n_ct * t_hp * k_b * z_f * mu_p * (r2^3 - r1^3)/(r2^2 - r1^2)``.
    ``n_c0`` (lsd-ocp extension, 0 gives Eq 3.49) is the number of clicks of free travel before
    the spring bears on the pack: Table 3.5 is linear in clicks with zero torque at 2 clicks.

    Parameters
    ----------
    n_c : SX, MX or float
        Adjuster clicks [1].
    n_ct : SX, MX or float
        Clicks per turn of the adjuster [1].
    t_hp : SX, MX or float
        Adjuster thread pitch [m].
    k_b : SX, MX or float
        Belleville spring stiffness [N/m].
    z_f : SX, MX or float
        Number of friction faces [1].
    mu_p : SX, MX or float
        Clutch friction coefficient [1].
    r_c1, r_c2 : SX, MX or float
        Inner and outer clutch radii [m].
    n_c0 : SX, MX or float
        Clicks of free travel [1].
    """
    f_pp = (n_c - n_c0) / n_ct * t_hp * k_b  # Eq 3.48, N
    return 2.0 / 3.0 * f_pp * z_f * mu_p * clutch_radius_factor(r_c1, r_c2)


def negative_preload_from_clicks(n_c: Any, n_ct: Any, t_hp: Any, k_b: Any, R_rr: Any,
                                 ramp_angle: Any, mu_r: Any) -> Any:
    """Negative preload as a threshold input torque T_np, Eq 3.50-3.51 [Nm].

    ``T_np = n_c/n_ct * t_hp * k_b * R_rr / ramp_force_ratio(theta_r, mu_r)``, as printed.
    (Inverting Eq 3.38 would give a factor 2; Table 3.7 is reproduced by the printed form with
    R_rr = 44.5 mm, and lsd-ocp keeps that form and that R_rr throughout.)

    Parameters
    ----------
    n_c, n_ct : SX, MX or float
        Adjuster clicks and clicks per turn [1].
    t_hp : SX, MX or float
        Adjuster thread pitch [m].
    k_b : SX, MX or float
        Negative-preload spring stiffness [N/m].
    R_rr : SX, MX or float
        Effective ramp-crosspin contact radius [m].
    ramp_angle : SX, MX or float
        Angle of the preloaded ramp [rad].
    mu_r : SX, MX or float
        Ramp-crosspin friction coefficient [1].
    """
    f_np = n_c / n_ct * t_hp * k_b  # Eq 3.50, N
    return f_np * R_rr / ramp_force_ratio(ramp_angle, mu_r)


# --------------------------------------------------------------------------------------------
# Three-regime locking curve, Eq 3.5-3.13
# --------------------------------------------------------------------------------------------
def transition_geometry(grad_pp: Any, T_pp: Any, grad_r: Any, T_np: Any, T_pg: Any,
                        q_r_floor: Any = 0.0) -> dict[str, Any]:
    """Centre, radius and tangent points of the circular transition, Eq 3.7-3.11.

    The circle of radius ``q_r = T_pg (T_pp + T_np)`` (Eq 3.7) is tangent to the preload line
    ``T_p = nabla_pp T_d + T_pp`` (Eq 3.5) and to the ramp line ``T_r = nabla_r (T_d - T_np)``
    (Eq 3.12).  Its centre solves Eq 3.8 = Eq 3.9; lsd-ocp writes Eq 3.9-3.10 with the sign of
    T_np of Eq 3.12 (``-nabla_r T_np``: negative preload shifts the ramp line to larger input
    torque), where the thesis prints ``+nabla_r T_np``.  The tangent points are the regime
    boundaries ``t_p1 = q_x + q_r g_pp / sqrt(1 + g_pp^2)`` and
    ``t_p2 = q_x + q_r g_r / sqrt(1 + g_r^2)``.

    Parameters
    ----------
    grad_pp, T_pp, grad_r, T_np, T_pg : SX, MX or float
        nabla_pp [1], T_pp [Nm], nabla_r [1] (> nabla_pp), T_np [Nm], T_pg [1].
    q_r_floor : SX, MX or float
        Smooth floor on the radius, ``q_r = sqrt(q_r^2 + floor^2)`` [Nm] (0: exact).

    Returns
    -------
    dict
        ``q_x``, ``q_y``, ``q_r``, ``t_p1``, ``t_p2`` [Nm].
    """
    q_r = T_pg * (T_pp + T_np)
    q_r = ca.sqrt(q_r * q_r + q_r_floor * q_r_floor)
    s_pp = ca.sqrt(grad_pp * grad_pp + 1.0)
    s_r = ca.sqrt(grad_r * grad_r + 1.0)
    q_x = (T_pp + grad_r * T_np + q_r * (s_pp - s_r)) / (grad_r - grad_pp)  # Eq 3.10
    q_y = grad_pp * q_x + T_pp + q_r * s_pp  # Eq 3.11
    return {
        "q_x": q_x,
        "q_y": q_y,
        "q_r": q_r,
        "t_p1": q_x + q_r * grad_pp / s_pp,
        "t_p2": q_x + q_r * grad_r / s_r,
    }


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
# Parameters and the drive/coast capacity
# --------------------------------------------------------------------------------------------
#: Order of the fittable plate parameters in the vector ``p`` of :func:`plate_capacity_function`.
PLATE_PARAM_NAMES = (
    "ramp_angle_drive",
    "ramp_angle_coast",
    "friction_faces",
    "preload_torque",
    "negative_preload_drive",
    "negative_preload_coast",
    "preload_gradient",
    "transition_gain",
    "ramp_friction",
    "ramp_contact_radius",
    "clutch_inner_radius",
    "clutch_outer_radius",
)


@dataclass(frozen=True)
class PlateParams:
    """Resolved SI parameters of a plate LSD.  Numeric fields may hold CasADi symbols.

    Attributes
    ----------
    ramp_angle_drive, ramp_angle_coast : float
        Drive and coast ramp angles theta_rd, theta_rc [rad].
    friction_faces : float
        Number of friction faces z_f [1].
    preload_torque : float
        Static positive preload T_pp at the reference friction ``friction.mu_ref`` [Nm].
    negative_preload_drive, negative_preload_coast : float
        Negative preload (threshold input torque) of each ramp T_np [Nm].
    preload_gradient : float
        nabla_pp [1].
    transition_gain : float
        T_pg [1].
    ramp_friction : float
        mu_r [1].
    ramp_contact_radius : float
        R_rr [m].
    clutch_inner_radius, clutch_outer_radius : float
        r_c1, r_c2 [m].
    friction : ClutchFriction
        Clutch friction law.
    lag_time_constant : float
        tau of the first-order locking lag, Eq 3.52 [s].
    """

    ramp_angle_drive: Any
    ramp_angle_coast: Any
    friction_faces: Any
    preload_torque: Any = 0.0
    negative_preload_drive: Any = 0.0
    negative_preload_coast: Any = 0.0
    preload_gradient: Any = 0.05
    transition_gain: Any = 1.5
    ramp_friction: Any = 0.13
    ramp_contact_radius: Any = 0.04449
    clutch_inner_radius: Any = 0.070
    clutch_outer_radius: Any = 0.0894
    friction: ClutchFriction = ClutchFriction()
    lag_time_constant: float = 0.05

    def vector(self) -> np.ndarray:
        """The fittable parameters in the order of :data:`PLATE_PARAM_NAMES`."""
        return np.array([float(getattr(self, n)) for n in PLATE_PARAM_NAMES])

    def with_vector(self, p: Any) -> PlateParams:
        """A copy whose fittable parameters are the entries of ``p`` (numbers or symbols)."""
        return replace(self, **{n: p[i] for i, n in enumerate(PLATE_PARAM_NAMES)})

    def gradients(self, mu_p: Any = None) -> tuple[Any, Any]:
        """(nabla_r drive, nabla_r coast) at friction ``mu_p`` (default ``friction.mu_ref``)."""
        mu = self.friction.mu_ref if mu_p is None else mu_p
        args = (self.ramp_friction, self.ramp_contact_radius, mu, self.friction_faces,
                self.clutch_inner_radius, self.clutch_outer_radius)
        return (ramp_gradient(self.ramp_angle_drive, *args),
                ramp_gradient(self.ramp_angle_coast, *args))

    def sides(self, mu_p: Any = None) -> dict[str, tuple[Any, ...]]:
        """Eq 3.5-3.13 arguments ``(grad_pp, T_pp, grad_r, T_np, T_pg)`` per side at ``mu_p``.

        T_pp and nabla_r are proportional to the clutch friction (Eq 3.43, 3.49): they are
        scaled from the reference friction to ``mu_p``; nabla_pp and T_np are not.
        """
        mu_ref = self.friction.mu_ref
        mu = mu_ref if mu_p is None else mu_p
        g_d, g_c = self.gradients(mu)
        T_pp = self.preload_torque * mu / mu_ref
        return {
            "drive": (self.preload_gradient, T_pp, g_d, self.negative_preload_drive,
                      self.transition_gain),
            "coast": (self.preload_gradient, T_pp, g_c, self.negative_preload_coast,
                      self.transition_gain),
        }

    def boundaries(self, mu_p: Any = None) -> dict[str, float]:
        """Regime boundaries t_p1, t_p2 of both sides (as |T_in|) at friction ``mu_p`` [Nm]."""
        out = {}
        for side, args in self.sides(mu_p).items():
            g = transition_geometry(*args)
            out[f"t_p1_{side}"] = float(g["t_p1"])
            out[f"t_p2_{side}"] = float(g["t_p2"])
        return out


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
