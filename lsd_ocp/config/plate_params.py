"""Plate (Salisbury) LSD parameters and their static algebra, thesis Sec 3.1-3.3.

:class:`PlateParams` (the resolved SI parameters a plate config gives) and what follows from
them before any speed or torque is known: the ramp locking gradient (Eq 3.32-3.43), the
pinion-mate preload gradient (Eq 3.14-3.31), the adjuster clicks (Eq 3.48-3.51) and the
geometry of the circular transition between the preload and the ramp regimes (Eq 3.7-3.11).
The functions take floats or CasADi symbols (the fitters vary the parameters as symbols); the
locking curve and the capacity built on them are :mod:`lsd_ocp.models.plate`.

Locking-torque convention (see ``docs/differential.md``): every torque here is the *full*
left/right torque difference ``T_lock = |T_left - T_right|`` of thesis Chapter 3.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp.config.clutch import ClutchFriction, clutch_radius_factor

__all__ = [
    "PLATE_PARAM_NAMES",
    "PlateParams",
    "contact_angles",
    "negative_preload_from_clicks",
    "preload_from_clicks",
    "preload_gradient_from_geometry",
    "ramp_force_ratio",
    "ramp_gradient",
    "transition_geometry",
]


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
# Transition geometry, Eq 3.7-3.11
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


# --------------------------------------------------------------------------------------------
# Parameters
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
    friction: ClutchFriction = field(default_factory=ClutchFriction)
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
