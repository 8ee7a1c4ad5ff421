"""Clutch parameters: the disc friction law (thesis Sec 3.1.3) and the clutches built on it.

The friction law mu_p(slip speed, clamp load) of Eq 3.44-3.46 with the coefficients of
Table 3.2 (smooth, and exactly as printed for comparisons), the uniform-pressure radius factor
of an annular face (Eq 3.41), the hydraulic clutch of the active differential (Sec 5.7) and the
stiff clutch of the locked axle.  The records hold SI numbers (the fitters put CasADi symbols
in some fields); the functions take floats or CasADi symbols, so the configs resolve derived
values (the reference friction ``mu_ref``, preloads given in clicks) with the very law the
models put in the NLP (:mod:`lsd_ocp.models.plate`, :mod:`lsd_ocp.models.differential`).

Smoothing widths (named, in the units of their argument): :data:`SLIP_SPEED_FLOOR_RPM` [rpm]:
the friction fit is evaluated at ``sqrt(n**2 + floor**2)`` because its ``n**0.1`` term has an
infinite slope at ``n = 0``; :data:`EPS_CLAMP_FORCE` [N]: the width of the smooth floor
:data:`CLAMP_FORCE_FLOOR` on the clamp load of Eq 3.45 (:func:`lsd_ocp.smooth.smooth_max`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from lsd_ocp.smooth import smooth_max

__all__ = [
    "CLAMP_FORCE_FLOOR",
    "EPS_CLAMP_FORCE",
    "LOCKED_CAPACITY",
    "RPM",
    "SLIP_SPEED_FLOOR_RPM",
    "TABLE_3_2",
    "VEHICLE_CLUTCH_RADII_MM",
    "VEHICLE_CLUTCH_SCALE",
    "ActiveParams",
    "ClutchFriction",
    "clutch_friction",
    "clutch_friction_exact",
    "clutch_radius_factor",
]

#: One revolution per minute in rad/s.
RPM = 2.0 * math.pi / 60.0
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
#: Capacity of the stiff "locked" clutch law, Nm: 30x the largest bias a touring car's tyres
#: can demand (a few kNm), so |dw| = EPS_DW atanh(T_bias / 1e5) stays below 2e-3 rad/s.
LOCKED_CAPACITY = 1.0e5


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


def clutch_radius_factor(r_c1: Any, r_c2: Any) -> Any:
    """Uniform-pressure radius factor ``(r2**3 - r1**3) / (r2**2 - r1**2)`` of Eq 3.41 [m].

    (2/3 of it is the effective friction radius of an annular face.)

    Parameters
    ----------
    r_c1, r_c2 : SX, MX or float
        Inner and outer friction-face radii [m], ``r_c1 < r_c2``.
    """
    return (r_c1 * r_c1 + r_c1 * r_c2 + r_c2 * r_c2) / (r_c1 + r_c2)


# --------------------------------------------------------------------------------------------
# The active clutch (Sec 5.7) and the locked axle
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ActiveParams:
    """Resolved SI parameters of a hydraulically actuated clutch (thesis Sec 5.7).

    Attributes
    ----------
    piston_area : float
        Hydraulic piston area H_a [m^2].
    friction_faces : float
        Number of friction faces z_f [1].
    clutch_inner_radius, clutch_outer_radius : float
        r_c1, r_c2 [m].
    friction : ClutchFriction
        Clutch friction law (the clamp load is ``p H_a``).
    pressure_min, pressure_max : float
        Bounds of the clutch pressure [Pa] (0 and 200 bar, Eq 5.20).
    """

    piston_area: float = 1.5e-3
    friction_faces: float = 12.0
    clutch_inner_radius: float = 0.070
    clutch_outer_radius: float = 0.0894
    friction: ClutchFriction = field(default_factory=ClutchFriction)
    pressure_min: float = 0.0
    pressure_max: float = 200.0e5
