"""Bounded least-squares fit of a passive plate LSD to a (T_in, T_lock) cloud (Sec 5.7.1, 7.3).

The model is the static plate capacity of :func:`lsd_ocp.models.plate.plate_capacity` (Eq
3.5-3.13, 3.43-3.46, 3.54-3.55), evaluated through the CasADi Function of
:func:`~lsd_ocp.models.plate.plate_capacity_function` with its exact Jacobian.  The continuous
parameters (ramp angles, positive preload, the two negative preloads and optionally nabla_pp
and T_pg) are fitted with :func:`scipy.optimize.least_squares` (trust-region reflective,
bounds); the friction-face count, an even integer, is searched over the allowed values.

Torques follow the model convention: ``T_lock = |T_left - T_right|``, the full difference
(Sec 5.7.1 and Chapter 7 plot half of it).  Fit metrics: RMSE and the NMSE of Eq 3.47,
``NMSE = 100 / (N sigma^2) sum (T_ref - T_model)^2`` [%] with sigma the standard deviation of
the data.

Identifiability.  With the ``speed`` or ``constant`` clutch friction the ramp gradient is
``nabla_r = c z_f rho(theta)`` (Eq 3.43) and nothing else depends on z_f, so every allowed face
count fits equally well with its own ramp angles.  The search then reports the counts as
indistinguishable and keeps the largest (:data:`FACE_TIE_RTOL`): for a given gradient it has
the steepest ramps, i.e. the lowest clamp load per Nm of capacity (Tables 5.6, 7.4 and 7.5 all
report 16 faces).  With the ``speed_load`` friction (Eq 3.46) the clamp load per face, hence
mu_p, depends on z_f and the count is identified by the data.

Locked points (censored least squares).  Where the optimal clutch held the axle locked
(|dw| < 0.1 rad/s) its bias is only the torque the car needed: any passive capacity at or
above it gives the same car, so the need is a lower bound on T_cap, not a value.  Slipping
points enter with the residual ``T_cap - T_lock``; locked points with the one-sided residual
``min(0, d) + w max(0, d)``, ``d = T_cap - T_lock``: a shortfall counts in full, an excess only
with the small weight ``w`` (:data:`LOCKED_EXCESS_WEIGHT`), which selects the smallest capacity
that meets the needs where a side has only locked points (an asymmetric least squares).  The
kink at d = 0 is smoothed with :data:`EPS_CENSOR` (:func:`censored_residual`); the exact form
is :func:`censored_residual_exact`.  RMSE and NMSE are then reported over the slipping points,
with the share of locked needs the fitted capacity meets.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from lsd_ocp.cache import CACHE
from lsd_ocp.config.clutch import VEHICLE_CLUTCH_RADII_MM
from lsd_ocp.config.plate_params import (
    PLATE_PARAM_NAMES,
    PlateParams,
    ramp_force_ratio,
    ramp_gradient,
)
from lsd_ocp.models.differential import LOCK_THRESHOLD
from lsd_ocp.models.plate import plate_capacity_function
from lsd_ocp.smooth import smooth_max, smooth_min

__all__ = [
    "ALLOWED_FACES",
    "BOUNDS",
    "EPS_CENSOR",
    "FACE_TIE_RTOL",
    "FIT_PARAMETERS",
    "LOCKED_EXCESS_WEIGHT",
    "NEED_TOL",
    "PlateFit",
    "SpeedTrend",
    "censored_residual",
    "censored_residual_exact",
    "fit_plate",
    "metrics",
    "need_envelope",
    "predict",
    "speed_trend",
]

#: Even friction-face counts searched (Table 3.3 tests 4-16 faces; Tables 5.6, 7.4, 7.5 fit 16).
ALLOWED_FACES = (4, 6, 8, 10, 12, 14, 16)
#: Continuous fit parameters, in the order of the fit vector (SI: rad, Nm, 1).
FIT_PARAMETERS = (
    "ramp_angle_drive",
    "ramp_angle_coast",
    "preload_torque",
    "negative_preload_drive",
    "negative_preload_coast",
    "preload_gradient",
    "transition_gain",
)
#: Default bounds (SI).  Ramp angles 20-80 deg (below the 82.6 deg self-locking angle of
#: mu_r = 0.13; the thesis fits 29-47 deg); T_pp 0-1000 Nm; T_np +-2000 Nm (Tables 5.6 and 7.4
#: fit -275..270 Nm; the coast side of active-GG clouds asks for about -1300 Nm, docs/fit.md);
#: nabla_pp 0-0.5 (must stay < 1, Eq 3.5); T_pg 0.1-5 (Table 3.1: 1.5).
BOUNDS: dict[str, tuple[float, float]] = {
    "ramp_angle_drive": (math.radians(20.0), math.radians(80.0)),
    "ramp_angle_coast": (math.radians(20.0), math.radians(80.0)),
    "preload_torque": (0.0, 1000.0),
    "negative_preload_drive": (-2000.0, 2000.0),
    "negative_preload_coast": (-2000.0, 2000.0),
    "preload_gradient": (0.0, 0.5),
    "transition_gain": (0.1, 5.0),
}
#: The fitted ramp gradients stay at least this factor above the preload gradient (the plate
#: schema requires nabla_r > nabla_pp on both sides, Eq 3.5); the ramp-angle bound of each face
#: count follows from it.
GRADIENT_MARGIN = 1.01
#: Where each fit parameter lives in the differential schema: (model, field, SI -> schema unit).
_SCHEMA_FIELDS = {
    "ramp_angle_drive": ("PlateConfig", "ramp_angle_drive_deg", 180.0 / math.pi),
    "ramp_angle_coast": ("PlateConfig", "ramp_angle_coast_deg", 180.0 / math.pi),
    "preload_torque": ("PositivePreload", "torque", 1.0),
    "negative_preload_drive": ("NegativePreload", "torque", 1.0),
    "negative_preload_coast": ("NegativePreload", "torque", 1.0),
    "preload_gradient": ("PlateConfig", "preload_gradient", 1.0),
    "transition_gain": ("PlateConfig", "transition_gain", 1.0),
}
#: Relative cost difference below which two face counts are taken as indistinguishable.
FACE_TIE_RTOL = 1e-4
#: Smoothing width of the one-sided residual of locked points at d = T_cap - T_need = 0 [Nm]
#: (error <= EPS_CENSOR / 2; far below the 10-100 Nm residuals of real clouds).
EPS_CENSOR = 1.0
#: Weight w of an excess capacity over a locked point's need, relative to a shortfall (1) and
#: to a slipping residual (1): an excess of 100 Nm costs as much as a 10 Nm miss elsewhere, so
#: it only decides what the needs and the slipping points leave free (docs/fit.md).
LOCKED_EXCESS_WEIGHT = 0.03
#: Ramp gradient nabla_r of the generic start points [1] (the slope of typical clouds).
START_GRADIENT = 0.5
#: A locked need counts as met when the fitted capacity is at least ``need - NEED_TOL`` [Nm].
NEED_TOL = 5.0
#: Display units of the fit parameters (value in SI times the factor).
_DISPLAY = {
    "ramp_angle_drive": ("deg", 180.0 / math.pi),
    "ramp_angle_coast": ("deg", 180.0 / math.pi),
    "preload_torque": ("Nm", 1.0),
    "negative_preload_drive": ("Nm", 1.0),
    "negative_preload_coast": ("Nm", 1.0),
    "preload_gradient": ("1", 1.0),
    "transition_gain": ("1", 1.0),
    "friction_faces": ("1", 1.0),
}
_IDX = {n: PLATE_PARAM_NAMES.index(n) for n in (*FIT_PARAMETERS, "friction_faces")}


def metrics(y_ref: np.ndarray, y_model: np.ndarray) -> dict[str, float]:
    """RMSE [Nm] and NMSE of Eq 3.47 [%] of a model against reference data.

    ``NMSE = 100 / (N sigma^2) sum (y_ref - y_model)^2`` with sigma the (population) standard
    deviation of ``y_ref``; NaN when the data have no spread.
    """
    y_ref = np.asarray(y_ref, float)
    r = y_ref - np.asarray(y_model, float)
    n = r.size
    var = float(np.var(y_ref)) if n else 0.0
    sse = float(r @ r)
    return {
        "rmse": math.sqrt(sse / n) if n else math.nan,
        "nmse": 100.0 * sse / (n * var) if n and var > 0 else math.nan,
    }


def censored_residual(d_need: Any, d_env: Any, w: Any, eps: float = EPS_CENSOR) -> Any:
    """One-sided residual of a locked point, smooth: ``min(0, d_need) + w max(0, d_env)`` [Nm].

    Parameters
    ----------
    d_need : SX, MX or float
        Capacity minus the point's need, ``T_cap - T_lock`` [Nm]: a shortfall counts in full.
    d_env : SX, MX or float
        Capacity minus the need envelope at the point, ``T_cap - T_env`` [Nm] (``T_env >=
        T_lock``, the largest need at this or a smaller input torque on the same side): an
        excess over it counts with weight ``w``.
    w : SX, MX or float
        Weight of an excess relative to a shortfall [1], 0 <= w <= 1.
    eps : float
        Smoothing width of the kinks [Nm]; the error is at most ``(1 + w) eps / 2``.

    Returns
    -------
    SX, MX or float
        The residual [Nm]: ``d_need`` below the need, 0 between the need and the envelope,
        ``w d_env`` above the envelope.
    """
    return smooth_min(d_need, 0.0, eps) + w * smooth_max(d_env, 0.0, eps)


def censored_residual_exact(d_need: Any, d_env: Any, w: float) -> np.ndarray:
    """Piecewise form of :func:`censored_residual`: ``min(0, d_need) + w max(0, d_env)``."""
    return (np.minimum(np.asarray(d_need, float), 0.0)
            + w * np.maximum(np.asarray(d_env, float), 0.0))


def need_envelope(T_in: Any, need: Any, locked: Any) -> np.ndarray:
    """Monotone envelope of the locked needs on each side [Nm].

    For a locked point, the largest need of a locked point on the same side (drive T_in >= 0,
    coast T_in < 0) at the same or a smaller |T_in|: a plate capacity rises with |T_in|
    (Eq 3.5-3.12), so no passive curve meeting the needs lies below it.  NaN at slipping
    points.
    """
    T_in = np.asarray(T_in, float)
    y = np.asarray(need, float)
    lk = np.asarray(locked, bool)
    env = np.full(T_in.shape, math.nan)
    for m in (lk & (T_in >= 0.0), lk & (T_in < 0.0)):
        i = np.flatnonzero(m)
        if i.size:
            o = i[np.argsort(np.abs(T_in[i]), kind="stable")]
            env[o] = np.maximum.accumulate(y[o])
    return env


def censored_metrics(y: Any, y_model: Any, locked: Any) -> dict[str, float]:
    """Fit quality of a censored fit: Eq 3.47 over the slipping points, needs met when locked.

    Returns
    -------
    dict
        ``rmse`` [Nm] and ``nmse`` [%] over the slipping points; ``rmse_all``, ``nmse_all``
        with every point taken as a value; ``locked_met`` the share of locked points whose
        need the capacity meets (within :data:`NEED_TOL`) [1]; ``locked_shortfall`` the RMS of
        ``min(0, T_cap - need)`` over them [Nm]; ``n_slipping``, ``n_locked``.
    """
    y = np.asarray(y, float)
    v = np.asarray(y_model, float)
    lk = np.asarray(locked, bool)
    m = metrics(y[~lk], v[~lk])
    m_all = metrics(y, v)
    short = np.minimum(v[lk] - y[lk], 0.0)
    return {
        "rmse": m["rmse"],
        "nmse": m["nmse"],
        "rmse_all": m_all["rmse"],
        "nmse_all": m_all["nmse"],
        "locked_met": float(np.mean(v[lk] >= y[lk] - NEED_TOL)) if lk.any() else math.nan,
        "locked_shortfall": float(np.sqrt(np.mean(short**2))) if lk.any() else math.nan,
        "n_slipping": float((~lk).sum()),
        "n_locked": float(lk.sum()),
    }


@dataclass
class PlateFit:
    """The fitted plate LSD and how well it fits.

    Attributes
    ----------
    params : PlateParams
        Fitted parameters (SI), geometry and friction from the base parameters.
    fitted : tuple of str
        Names of the fitted continuous parameters (:data:`FIT_PARAMETERS` subset).
    values : dict
        name -> (value, unit) in display units (deg, Nm, 1), ``friction_faces`` included.
    sensitivity : dict
        name -> RMS over the cloud of dT_lock/dp [Nm per display unit]; for
        ``friction_faces`` the rise of the residual RMS [Nm] when the count moves by one step
        (2 faces).
    std_error : dict
        name -> one-sigma standard error [display unit] from ``s^2 (J^T J)^-1``.
    rmse, nmse : float
        Eq 3.47 metrics [Nm], [%] over the points fitted as values: the slipping points of a
        censored fit, else all points.
    cost_by_faces : dict
        face count -> RMS of the fit residuals of the best fit with that count [Nm].
    faces_identifiable : bool
        False when several counts fit equally well (see the module docstring).
    n_points : int
    success : bool
    message : str
    wall_time : float
        [s]
    censored : bool
        Whether locked points were fitted as lower bounds (module docstring).
    n_locked : int
        Points with |dw| below the lock threshold (or flagged by the caller).
    locked_met : float
        Share of the locked points whose need the fitted capacity meets within
        :data:`NEED_TOL` [1] (NaN without locked points).
    locked_shortfall : float
        RMS of ``min(0, T_cap - need)`` over the locked points [Nm].
    rmse_all, nmse_all : float
        Eq 3.47 with every point taken as a value (the uncensored reading) [Nm], [%].
    """

    params: PlateParams
    fitted: tuple[str, ...]
    values: dict[str, tuple[float, str]]
    sensitivity: dict[str, float]
    std_error: dict[str, float]
    rmse: float
    nmse: float
    cost_by_faces: dict[int, float]
    faces_identifiable: bool
    n_points: int
    success: bool
    message: str
    wall_time: float = 0.0
    censored: bool = False
    n_locked: int = 0
    locked_met: float = math.nan
    locked_shortfall: float = math.nan
    rmse_all: float = math.nan
    nmse_all: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def friction_faces(self) -> int:
        """Fitted friction-face count."""
        return round(float(self.params.friction_faces))

    @property
    def n_slipping(self) -> int:
        """Points fitted as values (all points of an uncensored fit)."""
        return self.n_points - self.n_locked if self.censored else self.n_points

    def value(self, name: str) -> float:
        """A fitted value in display units (deg, Nm, 1)."""
        return self.values[name][0]


class _Model:
    """Capacity, fit residuals and their exact Jacobians over the points, one per friction law.

    ``plate_fit_residual(T_in, dw, T_lock, T_env, locked, w, p) -> (T_cap, r, dT_cap_dp,
    dr_dp)``: ``r = T_cap - T_lock`` where ``locked = 0``, :func:`censored_residual` of
    ``T_cap - T_lock`` and ``T_cap - T_env`` where ``locked = 1`` (torques in Nm, dw in rad/s,
    p in the SI order of ``PLATE_PARAM_NAMES``).
    """

    def __init__(self, base: PlateParams) -> None:
        f = plate_capacity_function(base)
        T_in, dw = ca.SX.sym("T_in"), ca.SX.sym("dw")
        y, env = ca.SX.sym("T_lock"), ca.SX.sym("T_env")
        lk, w = ca.SX.sym("locked"), ca.SX.sym("w")
        p = ca.SX.sym("p", len(PLATE_PARAM_NAMES))
        T_cap = f(T_in, dw, p)
        d = T_cap - y
        r = (1.0 - lk) * d + lk * censored_residual(d, T_cap - env, w)
        self.f = ca.Function("plate_fit_residual", [T_in, dw, y, env, lk, w, p],
                             [T_cap, r, ca.jacobian(T_cap, p), ca.jacobian(r, p)],
                             ["T_in", "dw", "T_lock", "T_env", "locked", "w", "p"],
                             ["T_cap", "r", "dT_cap_dp", "dr_dp"])
        if self.f.has_free():
            raise RuntimeError("plate_fit_residual Function has free symbols")
        self._maps: dict[int, ca.Function] = {}

    def __call__(self, T_in: np.ndarray, dw: np.ndarray, p: np.ndarray,
                 y: np.ndarray | None = None, env: np.ndarray | None = None,
                 locked: np.ndarray | None = None, w: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = T_in.size
        fm = self._maps.get(n)
        if fm is None:
            fm = self._maps[n] = self.f.map(n)
        zero = np.zeros(n)
        out = fm(*((zero if a is None else a)[None, :] for a in (T_in, dw, y, env, locked, w)),
                 p)
        v, r, Jc, Jr = (np.asarray(o, float) for o in out)
        return v.ravel(), r.ravel(), Jc.reshape(n, -1), Jr.reshape(n, -1)


def _model(base: PlateParams) -> _Model:
    """The residual model of ``base``'s clutch friction law, built once per law
    (:data:`lsd_ocp.cache.CACHE`, namespace ``fit_model``)."""
    return CACHE.get_or_build("fit_model", base.friction, lambda: _Model(base))


def _gradient_per_face(base: PlateParams) -> float:
    """c of ``nabla_r = c z_f rho(theta)`` at the reference friction [1]."""
    th = math.radians(45.0)
    g = ramp_gradient(th, base.ramp_friction, base.ramp_contact_radius, base.friction.mu_ref,
                      1.0, base.clutch_inner_radius, base.clutch_outer_radius)
    return float(g) / float(ramp_force_ratio(th, base.ramp_friction))


def _angle_for_gradient(grad: float, faces: float, base: PlateParams) -> float:
    """Ramp angle giving ``grad`` with ``faces`` faces: rho = cot(theta + atan mu_r)."""
    rho = grad / (_gradient_per_face(base) * faces)
    if rho <= 0.0:
        return BOUNDS["ramp_angle_drive"][1]
    return math.atan(1.0 / rho) - math.atan(float(base.ramp_friction))


def _side_guess(t: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    """(gradient, threshold input torque) of a line through the upper half of one side."""
    if t.size < 3:
        return None
    sel = t >= np.median(t)
    if sel.sum() < 2 or np.ptp(t[sel]) <= 0:
        sel = np.ones_like(t, bool)
    if np.ptp(t[sel]) <= 0:
        return None
    b, a = np.polyfit(t[sel], y[sel], 1)
    if b <= 1e-3:
        return None
    return float(b), float(-a / b)


def _starts(T_in: np.ndarray, y: np.ndarray, locked: np.ndarray, faces: int,
            base: PlateParams) -> list[dict]:
    """Start points of the multi-start.

    1. Lines through the upper half of each side's slipping points (its needs if it has fewer
       than 3 slipping points); T_pp from the points at small input torque.
    2. Ramp gradient :data:`START_GRADIENT` on both sides, no preloads.
    3. The same gradients with the ramp lines shifted: T_np = +10 % of the largest drive input
       and -10 % of the largest coast input (the signs of Tables 5.6 and 7.4).
    """
    starts = []
    guess: dict[str, float] = {}
    for side, sgn in (("drive", 1.0), ("coast", -1.0)):
        m = sgn * T_in > 0
        if (m & ~locked).sum() >= 3:
            m = m & ~locked
        g = _side_guess(sgn * T_in[m], y[m])
        if g is not None:
            guess[f"ramp_angle_{side}"] = _angle_for_gradient(g[0], faces, base)
            guess[f"negative_preload_{side}"] = g[1]
    small = np.abs(T_in) < 0.1 * max(float(np.abs(T_in).max()), 1.0)
    guess["preload_torque"] = float(np.median(y[small])) if small.any() else 0.0
    starts.append(guess)
    th = _angle_for_gradient(START_GRADIENT, faces, base)
    generic = {"ramp_angle_drive": th, "ramp_angle_coast": th, "preload_torque": 0.0,
               "negative_preload_drive": 0.0, "negative_preload_coast": 0.0}
    starts.append(generic)
    t_d = float(np.max(T_in, initial=0.0))
    t_c = float(np.max(-T_in, initial=0.0))
    starts.append({**generic, "negative_preload_drive": 0.1 * t_d,
                   "negative_preload_coast": -0.1 * t_c})
    return starts


def _angle_sensitivity(theta: float, mu_r: float) -> float:
    """|d ln(nabla_r) / d theta| = 2 / sin(2 (theta + atan mu_r)) [1/rad] (from Eq 3.43).

    The relative change of the ramp gradient per radian of ramp angle: least (2) at
    ``theta = 45 deg - atan(mu_r)`` (37.6 deg for mu_r = 0.13), unbounded as theta + atan(mu_r)
    approaches 90 deg.
    """
    a = 2.0 * (theta + math.atan(mu_r))
    return 2.0 / max(abs(math.sin(a)), 1e-12)


def _limits_of(obj: Any) -> tuple[float, bool, float, bool]:
    """(lower, open, upper, open) limits stated by a schema field's or annotated type's
    metadata (pydantic ``ge``/``gt``/``le``/``lt`` or the schema's ``Bounds``)."""
    import typing

    lo, lo_open, hi, hi_open = -math.inf, False, math.inf, False
    meta = list(getattr(obj, "metadata", None) or getattr(obj, "__metadata__", ()))
    limits: list[tuple[float, bool, float, bool]] = []
    for m in meta:
        for attr, is_open in (("ge", False), ("gt", True)):
            if getattr(m, attr, None) is not None:
                limits.append((float(getattr(m, attr)), is_open, math.inf, False))
        for attr, is_open in (("le", False), ("lt", True)):
            if getattr(m, attr, None) is not None:
                limits.append((-math.inf, False, float(getattr(m, attr)), is_open))
        if getattr(m, "lo", None) is not None and getattr(m, "hi", None) is not None:
            limits.append((float(m.lo), bool(getattr(m, "lo_open", False)), float(m.hi),
                           bool(getattr(m, "hi_open", False))))
    for arg in typing.get_args(getattr(obj, "annotation", obj)):
        if arg is not type(None) and typing.get_args(arg):
            limits.append(_limits_of(arg))
    for a_lo, a_lo_open, a_hi, a_hi_open in limits:
        if a_lo > lo or (a_lo == lo and a_lo_open):
            lo, lo_open = a_lo, a_lo_open
        if a_hi < hi or (a_hi == hi and a_hi_open):
            hi, hi_open = a_hi, a_hi_open
    return lo, lo_open, hi, hi_open


def schema_bounds(base: PlateParams | None = None) -> dict[str, tuple[float, float]]:
    """The plate schema's ranges of the fit parameters (SI), strictly inside open limits.

    The ramp angles also stay below the self-locking angle atan(1/mu_r) of ``base``'s ramp
    friction (a bound of the schema that depends on another field).
    """
    from lsd_ocp.config import differential as schema

    out = {}
    for name, (model, fld, scale) in _SCHEMA_FIELDS.items():
        lo, lo_open, hi, hi_open = _limits_of(getattr(schema, model).model_fields[fld])
        lo, hi = lo / scale, hi / scale
        pad = 1e-6 * (hi - lo) if math.isfinite(hi - lo) else 1e-9
        out[name] = (lo + pad if lo_open else lo, hi - pad if hi_open else hi)
    if base is not None:
        lock = math.atan(1.0 / float(base.ramp_friction)) - math.radians(0.01)
        for name in ("ramp_angle_drive", "ramp_angle_coast"):
            out[name] = (out[name][0], min(out[name][1], lock))
    return out


def _within_schema(bnd: dict[str, tuple[float, float]],
                   base: PlateParams) -> dict[str, tuple[float, float]]:
    """``bnd`` intersected with :func:`schema_bounds` (a bound outside the schema is clipped)."""
    sch = schema_bounds(base)
    out = {}
    for name, (lo, hi) in bnd.items():
        s_lo, s_hi = sch.get(name, (-math.inf, math.inf))
        lo, hi = max(lo, s_lo), min(hi, s_hi)
        if not lo < hi:
            raise ValueError(f"fit bounds of {name} lie outside the plate schema's range")
        out[name] = (lo, hi)
    return out


def _clip(name: str, v: float, bounds: dict[str, tuple[float, float]]) -> float:
    lo, hi = bounds[name]
    span = hi - lo
    return float(min(max(v, lo + 1e-3 * span), hi - 1e-3 * span))


def fit_plate(
    T_in: Any,
    T_lock: Any,
    dw: Any = None,
    *,
    locked: Any = None,
    censor_locked: bool = True,
    locked_weight: float = LOCKED_EXCESS_WEIGHT,
    base: PlateParams | None = None,
    friction_faces: tuple[int, ...] = ALLOWED_FACES,
    fit_preload_gradient: bool = False,
    fit_transition_gain: bool = False,
    bounds: dict[str, tuple[float, float]] | None = None,
) -> PlateFit:
    """Fit a plate LSD to locking torques against input torque (thesis Sec 5.7.1, 7.3).

    Parameters
    ----------
    T_in : array_like
        Signed differential input torque [Nm], > 0 on drive, < 0 on coast.
    T_lock : array_like
        Locking torque |T_left - T_right| [Nm] (full difference).
    dw : array_like, optional
        Differential speed [rad/s] of each point (clutch slip speed for mu_p); default 40 rpm
        (the reference speed, where the friction factor is 1).
    locked : array_like of bool, optional
        Points whose T_lock is a need (a lower bound on the capacity), not a value; default
        ``|dw| < 0.1 rad/s`` (the thesis' lock threshold) when ``dw`` is given, else none.
    censor_locked : bool
        Fit locked points one-sided (module docstring); False fits every point as a value.
    locked_weight : float
        Weight w of an excess capacity at a locked point [1], 0 <= w <= 1.
    base : PlateParams, optional
        Geometry, clutch friction and the values of the parameters that are not fitted
        (default: Table 3.1 with the vehicle clutch radii ``VEHICLE_CLUTCH_RADII_MM``).
    friction_faces : tuple of int
        Allowed even face counts, searched exhaustively.
    fit_preload_gradient, fit_transition_gain : bool
        Also fit nabla_pp and T_pg (otherwise held at the base values).
    bounds : dict, optional
        Overrides of :data:`BOUNDS` (SI).

    Returns
    -------
    PlateFit
    """
    t0 = time.perf_counter()
    T_in = np.asarray(T_in, float).ravel()
    y = np.asarray(T_lock, float).ravel()
    if base is None:
        r_c1, r_c2 = (1e-3 * r for r in VEHICLE_CLUTCH_RADII_MM)
        base = PlateParams(math.radians(45.0), math.radians(45.0), 12,
                           clutch_inner_radius=r_c1, clutch_outer_radius=r_c2)
    if locked is None:
        lk = (np.abs(np.asarray(dw, float)).ravel() < LOCK_THRESHOLD if dw is not None
              else np.zeros(T_in.shape, bool))
    else:
        lk = np.asarray(locked, bool).ravel()
    dw = (np.full_like(T_in, base.friction.reference_slip_speed) if dw is None
          else np.broadcast_to(np.asarray(dw, float), T_in.shape).ravel().copy())
    if not (T_in.size == y.size == dw.size == lk.size):
        raise ValueError("T_in, T_lock, dw and locked must have the same number of points")
    if any(f <= 0 or f % 2 for f in friction_faces) or not friction_faces:
        raise ValueError(f"friction_faces must be positive even integers, got {friction_faces}")
    if not 0.0 <= locked_weight <= 1.0:
        raise ValueError(f"locked_weight must be in [0, 1], got {locked_weight}")
    bnd = _within_schema({**BOUNDS, **(bounds or {})}, base)
    names = list(FIT_PARAMETERS[:5])
    if fit_preload_gradient:
        names.append("preload_gradient")
    if fit_transition_gain:
        names.append("transition_gain")
    idx = [_IDX[n] for n in names]
    lb = np.array([bnd[n][0] for n in names])
    ub = np.array([bnd[n][1] for n in names])
    model = _model(base)
    p_full0 = base.vector()
    L = (lk if censor_locked else np.zeros_like(lk)).astype(float)
    wv = np.full(T_in.size, float(locked_weight))
    env = np.nan_to_num(need_envelope(T_in, y, L > 0), nan=0.0)

    def full(x: np.ndarray, faces: float) -> np.ndarray:
        p = p_full0.copy()
        p[idx] = x
        p[_IDX["friction_faces"]] = faces
        return p

    # scale the unknowns to order one: angles in rad, torques per 100 Nm
    xs = np.array([1.0 if "angle" in n or n in ("preload_gradient", "transition_gain")
                   else 100.0 for n in names])

    def face_bounds(faces: int) -> tuple[np.ndarray, np.ndarray]:
        # the ramp gradient must exceed the preload gradient (schema): an angle bound per count
        ubf = ub.copy()
        if "preload_gradient" not in names:
            a_max = _angle_for_gradient(GRADIENT_MARGIN * float(base.preload_gradient), faces,
                                        base)
            for k, n in enumerate(names):
                if "angle" in n:
                    ubf[k] = max(min(ubf[k], a_max), lb[k] + 1e-6)
        return lb, ubf

    def solve(faces: int, x0: np.ndarray) -> Any:
        last: dict[str, Any] = {}
        lbf, ubf = face_bounds(faces)
        span = ubf - lbf
        x0 = np.minimum(np.maximum(x0, lbf + 1e-3 * span), ubf - 1e-3 * span)

        def ev(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            if last.get("u") is None or not np.array_equal(last["u"], u):
                _, r, _, Jr = model(T_in, dw, full(u * xs, faces), y, env, L, wv)
                last.update(u=u.copy(), r=r, J=Jr[:, idx] * xs)
            return last["r"], last["J"]

        return least_squares(lambda u: ev(u)[0], x0 / xs, jac=lambda u: ev(u)[1],
                             bounds=(lbf / xs, ubf / xs), method="trf", x_scale=1.0,
                             xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)

    best_by_faces: dict[int, Any] = {}
    prev: tuple[int, np.ndarray] | None = None
    for faces in sorted(friction_faces, reverse=True):
        cands = []
        if prev is None:  # multi-start at the first count; the others start from its solution
            for st in _starts(T_in, y, L > 0, faces, base):
                x0 = np.array([_clip(n, st.get(n, float(p_full0[_IDX[n]])), bnd)
                               for n in names])
                cands.append(x0)
        else:  # the previous count's solution with the same ramp gradients
            pf, px = prev
            x0 = px.copy()
            for k, n in enumerate(names):
                if "angle" in n:
                    g = float(ramp_force_ratio(px[k], base.ramp_friction)) * _gradient_per_face(
                        base) * pf
                    x0[k] = _clip(n, _angle_for_gradient(g, faces, base), bnd)
            cands.append(x0)
        sols = [solve(faces, x0) for x0 in cands]
        best = min(sols, key=lambda s: s.cost)
        best_by_faces[faces] = best
        prev = (faces, best.x * xs)

    costs = {f: s.cost for f, s in best_by_faces.items()}
    c_min = min(costs.values())
    ties = [f for f, c in costs.items() if c <= c_min * (1.0 + FACE_TIE_RTOL) + 1e-12]
    # among counts that fit alike, the one whose ramp angles make the gradient least sensitive
    # to the angle (a machining tolerance), then the largest count
    ang = [k for k, n in enumerate(names) if "angle" in n]

    def tie_key(f: int) -> tuple[float, int]:
        xa = best_by_faces[f].x * xs
        worst = max(_angle_sensitivity(float(xa[k]), float(base.ramp_friction)) for k in ang)
        return (round(worst, 6), -f)

    faces = min(ties, key=tie_key)
    sol = best_by_faces[faces]
    x = sol.x * xs
    p_best = full(x, faces)
    params = replace(base, **{n: float(p_best[i]) for i, n in enumerate(PLATE_PARAM_NAMES)})
    v, _, Jc, Jr = model(T_in, dw, p_best, y, env, L, wv)
    cm = censored_metrics(y, v, L > 0)
    n_pts = y.size
    rmse_by_faces = {f: math.sqrt(2.0 * c / n_pts) for f, c in sorted(costs.items())}

    sens: dict[str, float] = {}
    err: dict[str, float] = {}
    Jf = Jr[:, idx]
    dof = max(n_pts - len(names), 1)
    s2 = 2.0 * sol.cost / dof
    try:
        cov = s2 * np.linalg.pinv(Jf.T @ Jf)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(len(names), math.nan)
    for k, n in enumerate(names):
        f_disp = _DISPLAY[n][1]
        sens[n] = float(np.sqrt(np.mean(Jc[:, idx[k]] ** 2))) / f_disp
        err[n] = float(se[k]) * f_disp
    order = sorted(rmse_by_faces)
    pos = order.index(faces)
    nb = [order[i] for i in (pos - 1, pos + 1) if 0 <= i < len(order)]
    sens["friction_faces"] = (min(rmse_by_faces[f] for f in nb) - rmse_by_faces[faces]
                              if nb else math.nan)
    err["friction_faces"] = math.nan
    values = {n: (float(p_best[_IDX[n]]) * _DISPLAY[n][1], _DISPLAY[n][0])
              for n in (*FIT_PARAMETERS, "friction_faces")}
    censored = bool(censor_locked and lk.any())
    return PlateFit(
        params=params,
        fitted=tuple(names),
        values=values,
        sensitivity=sens,
        std_error=err,
        rmse=cm["rmse"] if censored else cm["rmse_all"],
        nmse=cm["nmse"] if censored else cm["nmse_all"],
        cost_by_faces=rmse_by_faces,
        faces_identifiable=len(ties) == 1,
        n_points=n_pts,
        success=bool(sol.success),
        message=str(sol.message),
        wall_time=time.perf_counter() - t0,
        censored=censored,
        n_locked=int(lk.sum()),
        locked_met=cm["locked_met"],
        locked_shortfall=cm["locked_shortfall"],
        rmse_all=cm["rmse_all"],
        nmse_all=cm["nmse_all"],
    )


def predict(fit_or_params: PlateFit | PlateParams, T_in: Any, dw: Any = None) -> np.ndarray:
    """Static capacity of a fitted (or given) plate LSD at input torques ``T_in`` [Nm]."""
    params = fit_or_params.params if isinstance(fit_or_params, PlateFit) else fit_or_params
    T_in = np.asarray(T_in, float).ravel()
    dw = (np.full_like(T_in, params.friction.reference_slip_speed) if dw is None
          else np.broadcast_to(np.asarray(dw, float), T_in.shape).ravel().copy())
    v = _model(params)(T_in, dw, params.vector())[0]
    return v


@dataclass(frozen=True)
class SpeedTrend:
    """Least-squares line of a fitted value against the bin speed.

    Attributes
    ----------
    name : str
    slope : float
        [display unit per m/s]
    intercept : float
        [display unit] (value at 0 m/s)
    speeds, values : tuple of float
        The bins [m/s] and their fitted values.
    """

    name: str
    slope: float
    intercept: float
    speeds: tuple[float, ...]
    values: tuple[float, ...]


def speed_trend(speeds: Any, fits: list[PlateFit],
                names: tuple[str, ...] = ("preload_torque", "negative_preload_drive",
                                          "negative_preload_coast")) -> dict[str, SpeedTrend]:
    """Speed trend of the preloads over per-speed fits (the speed-dependent device, Sec 5.7.1)."""
    sp = np.asarray(speeds, float)
    out = {}
    for n in names:
        vals = np.array([f.value(n) for f in fits])
        if sp.size >= 2:
            slope, icpt = np.polyfit(sp, vals, 1)
        else:
            slope, icpt = math.nan, float(vals[0]) if vals.size else math.nan
        out[n] = SpeedTrend(n, float(slope), float(icpt), tuple(map(float, sp)),
                            tuple(map(float, vals)))
    return out
