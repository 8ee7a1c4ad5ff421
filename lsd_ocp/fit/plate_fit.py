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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from lsd_ocp.models.plate import (
    PLATE_PARAM_NAMES,
    PlateParams,
    plate_capacity_function,
    ramp_force_ratio,
    ramp_gradient,
)

__all__ = [
    "ALLOWED_FACES",
    "BOUNDS",
    "FACE_TIE_RTOL",
    "FIT_PARAMETERS",
    "PlateFit",
    "SpeedTrend",
    "fit_plate",
    "metrics",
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
#: mu_r = 0.13; the thesis fits 29-47 deg); T_pp 0-1000 Nm; T_np -1000..2000 Nm (Tables 5.6
#: and 7.4 fit -275..270 Nm); nabla_pp 0-0.5 (must stay < 1, Eq 3.5); T_pg 0.1-5 (Table 3.1:
#: 1.5).
BOUNDS: dict[str, tuple[float, float]] = {
    "ramp_angle_drive": (math.radians(20.0), math.radians(80.0)),
    "ramp_angle_coast": (math.radians(20.0), math.radians(80.0)),
    "preload_torque": (0.0, 1000.0),
    "negative_preload_drive": (-1000.0, 2000.0),
    "negative_preload_coast": (-1000.0, 2000.0),
    "preload_gradient": (0.0, 0.5),
    "transition_gain": (0.1, 5.0),
}
#: Relative cost difference below which two face counts are taken as indistinguishable.
FACE_TIE_RTOL = 1e-4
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
    var = float(np.var(y_ref))
    sse = float(r @ r)
    return {
        "rmse": math.sqrt(sse / n) if n else math.nan,
        "nmse": 100.0 * sse / (n * var) if n and var > 0 else math.nan,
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
        ``friction_faces`` the RMSE rise [Nm] when the count moves by one step (2 faces).
    std_error : dict
        name -> one-sigma standard error [display unit] from ``s^2 (J^T J)^-1``.
    rmse, nmse : float
        Eq 3.47 metrics over all points [Nm], [%].
    cost_by_faces : dict
        face count -> RMSE of the best fit with that count [Nm].
    faces_identifiable : bool
        False when several counts fit equally well (see the module docstring).
    n_points : int
    success : bool
    message : str
    wall_time : float
        [s]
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
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def friction_faces(self) -> int:
        """Fitted friction-face count."""
        return round(float(self.params.friction_faces))

    def value(self, name: str) -> float:
        """A fitted value in display units (deg, Nm, 1)."""
        return self.values[name][0]


class _Model:
    """T_cap(T_in, dw; p) and its Jacobian over the points, built once per friction law."""

    def __init__(self, base: PlateParams) -> None:
        f = plate_capacity_function(base)
        T_in, dw = ca.SX.sym("T_in"), ca.SX.sym("dw")
        p = ca.SX.sym("p", len(PLATE_PARAM_NAMES))
        T_cap = f(T_in, dw, p)
        self.f = ca.Function("plate_capacity_jac", [T_in, dw, p],
                             [T_cap, ca.jacobian(T_cap, p)], ["T_in", "dw", "p"],
                             ["T_cap", "dT_cap_dp"])
        self._maps: dict[int, ca.Function] = {}

    def __call__(self, T_in: np.ndarray, dw: np.ndarray, p: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        n = T_in.size
        fm = self._maps.get(n)
        if fm is None:
            fm = self._maps[n] = self.f.map(n)
        v, J = fm(T_in[None, :], dw[None, :], p)
        return np.asarray(v, float).ravel(), np.asarray(J, float).reshape(n, -1)


_MODEL_CACHE: dict[Any, _Model] = {}


def _model(base: PlateParams) -> _Model:
    key = base.friction
    hit = _MODEL_CACHE.get(key)
    if hit is None:
        hit = _MODEL_CACHE[key] = _Model(base)
    return hit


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
    b, a = np.polyfit(t[sel], y[sel], 1)
    if b <= 1e-3:
        return None
    return float(b), float(-a / b)


def _starts(T_in: np.ndarray, y: np.ndarray, faces: int, base: PlateParams) -> list[dict]:
    starts = []
    guess: dict[str, float] = {}
    for side, sgn in (("drive", 1.0), ("coast", -1.0)):
        m = sgn * T_in > 0
        g = _side_guess(sgn * T_in[m], y[m])
        if g is not None:
            guess[f"ramp_angle_{side}"] = _angle_for_gradient(g[0], faces, base)
            guess[f"negative_preload_{side}"] = g[1]
    small = np.abs(T_in) < 0.1 * max(float(np.abs(T_in).max()), 1.0)
    guess["preload_torque"] = float(np.median(y[small])) if small.any() else 0.0
    starts.append(guess)
    starts.append({"ramp_angle_drive": math.radians(40.0), "ramp_angle_coast": math.radians(40.0),
                   "preload_torque": 0.0, "negative_preload_drive": 0.0,
                   "negative_preload_coast": 0.0})
    return starts


def _clip(name: str, v: float, bounds: dict[str, tuple[float, float]]) -> float:
    lo, hi = bounds[name]
    span = hi - lo
    return float(min(max(v, lo + 1e-3 * span), hi - 1e-3 * span))


def fit_plate(
    T_in: Any,
    T_lock: Any,
    dw: Any = None,
    *,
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
    base : PlateParams, optional
        Geometry, clutch friction and the values of the parameters that are not fitted
        (default: Table 3.1 with the lsd-ocp geometry).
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
    base = base if base is not None else PlateParams(math.radians(45.0), math.radians(45.0), 12)
    dw = (np.full_like(T_in, base.friction.reference_slip_speed) if dw is None
          else np.broadcast_to(np.asarray(dw, float), T_in.shape).ravel().copy())
    if not (T_in.size == y.size == dw.size):
        raise ValueError("T_in, T_lock and dw must have the same number of points")
    if any(f <= 0 or f % 2 for f in friction_faces) or not friction_faces:
        raise ValueError(f"friction_faces must be positive even integers, got {friction_faces}")
    bnd = {**BOUNDS, **(bounds or {})}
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

    def full(x: np.ndarray, faces: float) -> np.ndarray:
        p = p_full0.copy()
        p[idx] = x
        p[_IDX["friction_faces"]] = faces
        return p

    # scale the unknowns to order one: angles in rad, torques per 100 Nm
    xs = np.array([1.0 if "angle" in n or n in ("preload_gradient", "transition_gain")
                   else 100.0 for n in names])

    def solve(faces: int, x0: np.ndarray) -> Any:
        def res(u: np.ndarray) -> np.ndarray:
            v, _ = model(T_in, dw, full(u * xs, faces))
            return v - y

        def jac(u: np.ndarray) -> np.ndarray:
            _, J = model(T_in, dw, full(u * xs, faces))
            return J[:, idx] * xs

        return least_squares(res, x0 / xs, jac=jac, bounds=(lb / xs, ub / xs), method="trf",
                             x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)

    best_by_faces: dict[int, Any] = {}
    prev: tuple[int, np.ndarray] | None = None
    for faces in sorted(friction_faces, reverse=True):
        cands = []
        if prev is None:  # multi-start at the first count; the others start from its solution
            for st in _starts(T_in, y, faces, base):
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
    faces = max(ties)
    sol = best_by_faces[faces]
    x = sol.x * xs
    p_best = full(x, faces)
    params = replace(base, **{n: float(p_best[i]) for i, n in enumerate(PLATE_PARAM_NAMES)})
    v, J = model(T_in, dw, p_best)
    m = metrics(y, v)
    n_pts = y.size
    rmse_by_faces = {f: math.sqrt(2.0 * c / n_pts) for f, c in sorted(costs.items())}

    sens: dict[str, float] = {}
    err: dict[str, float] = {}
    Jf = J[:, idx]
    dof = max(n_pts - len(names), 1)
    s2 = 2.0 * sol.cost / dof
    try:
        cov = s2 * np.linalg.pinv(Jf.T @ Jf)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(len(names), math.nan)
    for k, n in enumerate(names):
        f_disp = _DISPLAY[n][1]
        sens[n] = float(np.sqrt(np.mean(Jf[:, k] ** 2))) / f_disp
        err[n] = float(se[k]) * f_disp
    order = sorted(rmse_by_faces)
    pos = order.index(faces)
    nb = [order[i] for i in (pos - 1, pos + 1) if 0 <= i < len(order)]
    sens["friction_faces"] = (min(rmse_by_faces[f] for f in nb) - rmse_by_faces[faces]
                              if nb else math.nan)
    err["friction_faces"] = math.nan
    values = {n: (float(p_best[_IDX[n]]) * _DISPLAY[n][1], _DISPLAY[n][0])
              for n in (*FIT_PARAMETERS, "friction_faces")}
    return PlateFit(
        params=params,
        fitted=tuple(names),
        values=values,
        sensitivity=sens,
        std_error=err,
        rmse=m["rmse"],
        nmse=m["nmse"],
        cost_by_faces=rmse_by_faces,
        faces_identifiable=len(ties) == 1,
        n_points=n_pts,
        success=bool(sol.success),
        message=str(sol.message),
        wall_time=time.perf_counter() - t0,
    )


def predict(fit_or_params: PlateFit | PlateParams, T_in: Any, dw: Any = None) -> np.ndarray:
    """Static capacity of a fitted (or given) plate LSD at input torques ``T_in`` [Nm]."""
    params = fit_or_params.params if isinstance(fit_or_params, PlateFit) else fit_or_params
    T_in = np.asarray(T_in, float).ravel()
    dw = (np.full_like(T_in, params.friction.reference_slip_speed) if dw is None
          else np.broadcast_to(np.asarray(dw, float), T_in.shape).ravel().copy())
    v, _ = _model(params)(T_in, dw, params.vector())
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
