"""A passive plate LSD fitted to an optimal torque-bias history (thesis Sec 5.7.1, 7.3).

:func:`fit_passive` takes the result of an active-LSD GG-V map (``gg --diff active``) or of an
optimal-LSD transient lap (``lap --method transient --diff optimal``), as a result object of
this API or as the path of its result file, and fits the plate LSD of
:mod:`lsd_ocp.fit.plate_fit` to its (input torque, locking torque) cloud
(:mod:`lsd_ocp.fit.extract`): once to all points and, for a GG map of several speeds, once per
speed bin with the speed trend of the preloads.  The :class:`Fit` holds the fitted
differential (``fit.diff``, usable as ``car.with_diff(fit.diff)``), the cloud and the fitted
curves, the metrics (RMSE and the NMSE of Eq 3.47) and, with ``verify=True``, the comparison
of the source study re-run in memory with the fitted, the open and the locked differential.
Nothing is written: :meth:`Fit.to_hdf5`, :meth:`Fit.save_yaml` and :meth:`Fit.save_plots`
write the files ``lsd-ocp fit-passive`` writes.
"""

from __future__ import annotations

import ast
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import yaml
from pydantic import ValidationError

from lsd_ocp import results
from lsd_ocp.api.result import Result, register
from lsd_ocp.config.clutch import VEHICLE_CLUTCH_RADII_MM
from lsd_ocp.errors import InputError
from lsd_ocp.fit.extract import (
    T_LOCK_CONVENTION,
    Cloud,
    check_points,
    cloud_from_result_file,
    first_error,
)
from lsd_ocp.fit.plate_fit import (
    BOUNDS,
    FIT_PARAMETERS,
    LOCKED_EXCESS_WEIGHT,
    PlateFit,
    SpeedTrend,
    fit_plate,
    predict,
    speed_trend,
)
from lsd_ocp.plots import SAVEFIG

__all__ = ["Fit", "fit_passive", "verify_failures"]

#: Rows of the parameter table (the fitted continuous parameters with the face count).
PARAM_ROWS = (*FIT_PARAMETERS[:2], "friction_faces", *FIT_PARAMETERS[2:])
#: Points of the fitted curves over T_in (symmetric, 5 % beyond the largest |T_in|).
CURVE_POINTS = 401


# --------------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------------
@register
@dataclass(eq=False)
class Fit(Result):
    """A fitted passive plate LSD (``kind = fit``).

    Attributes
    ----------
    source : str
        The source result file (or the label of the in-memory source result).
    cloud : Cloud
        The (T_in, T_lock) cloud the plate was fitted to (T_lock = |T_left - T_right|, full).
    fit : PlateFit
        The fit to all points.
    plate : dict
        The fitted ``type: plate`` differential section, exactly as :meth:`to_yaml` writes it.
    yaml_text : str
        The differential YAML (comment header and ``plate``).
    grid : numpy.ndarray
        T_in grid of the fitted curves [Nm].
    bin_fits, bin_speeds : list
        Per speed bin (GG source of several speeds): the fits and their speeds [m/s].
    trend : dict
        Speed trends of the preloads (name -> SpeedTrend), GG source only.
    verification : dict or None
        The ``verify=True`` comparison (see :func:`fit_passive`), else None.
    wall_time : float
        [s], fit and verify.
    """

    kind: ClassVar[str] = "fit"
    #: The PNG is saved as every lsd-ocp figure (120 dpi, tight box).
    savefig: ClassVar[dict[str, Any]] = SAVEFIG

    source: str
    cloud: Cloud
    fit: PlateFit
    plate: dict[str, Any]
    yaml_text: str
    grid: np.ndarray
    bin_fits: list[PlateFit] = field(default_factory=list)
    bin_speeds: list[float] = field(default_factory=list)
    trend: dict[str, SpeedTrend] = field(default_factory=dict)
    verification: dict[str, Any] | None = None
    wall_time: float = 0.0

    # -- what was fitted --------------------------------------------------------------------
    @property
    def diff(self) -> Any:
        """The fitted differential (:class:`~lsd_ocp.config.differential.PlateConfig`):
        ``car.with_diff(fit.diff)`` puts it in a car."""
        from lsd_ocp.config.differential import PlateConfig

        return PlateConfig.model_validate(self.plate)

    @property
    def params(self) -> dict[str, float]:
        """Fitted values of the pooled fit, name -> value in display units (deg, Nm, 1)."""
        return {n: self.fit.values[n][0] for n in PARAM_ROWS}

    @property
    def metrics(self) -> dict[str, float]:
        """Of the pooled fit: ``rmse`` [Nm] and ``nmse`` [%] (Eq 3.47) over the slipping
        points, ``n_points``, ``n_locked``, ``locked_met`` [1], ``locked_shortfall`` [Nm],
        ``rmse_all`` (every point as a value) [Nm]."""
        f = self.fit
        return {"rmse": f.rmse, "nmse": f.nmse, "n_points": float(f.n_points),
                "n_locked": float(f.n_locked), "locked_met": f.locked_met,
                "locked_shortfall": f.locked_shortfall, "rmse_all": f.rmse_all}

    @property
    def curves(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """label -> (T_in grid [Nm], fitted T_lock [Nm]) at the reference slip speed: the
        pooled fit first, then one per speed bin."""
        out = {f"fit, all points (z_f = {self.fit.friction_faces})":
               (self.grid, predict(self.fit, self.grid))}
        for sp, bf in zip(self.bin_speeds, self.bin_fits, strict=True):
            out[f"fit at {sp:g} m/s"] = (self.grid, predict(bf, self.grid))
        return out

    @property
    def converged(self) -> bool:
        """The least squares of every fit succeeded and, with verify, every re-run
        converged."""
        ok = self.fit.success and all(bf.success for bf in self.bin_fits)
        return bool(ok and not verify_failures(self.verification))

    @property
    def stats(self) -> dict[str, Any]:
        """``success`` and ``message`` of the pooled least squares, its ``fit_wall_time``, the
        total ``wall_time`` [s] and the verify ``runs`` (name -> converged, status, ...)."""
        out: dict[str, Any] = {"success": self.fit.success, "message": self.fit.message,
                               "fit_wall_time": self.fit.wall_time, "wall_time": self.wall_time,
                               "n_points": self.fit.n_points}
        if self.verification is not None:
            out["verify_runs"] = self.verification.get("runs", {})
        return out

    # -- files ------------------------------------------------------------------------------
    def to_yaml(self) -> str:
        """The differential YAML ``fit-passive`` writes (``lsd-ocp check`` accepts it)."""
        return self.yaml_text

    def save_yaml(self, path: str | Path) -> Path:
        """Write :meth:`to_yaml` to ``path`` (atomically); returns the path."""
        return results.write_text(path, self.yaml_text)

    def _groups(self) -> tuple[dict[str, dict[str, results.Var]], dict[str, dict[str, Any]]]:
        V = results.Var
        fit, cloud, grid = self.fit, self.cloud, self.grid
        rows = list(PARAM_ROWS)
        bound = _at_bound(fit)
        par = {
            "name": V(np.array(rows, dtype=object), "1", ("param",)),
            "unit": V(np.array([fit.values[n][1] for n in rows], dtype=object), "1",
                      ("param",)),
            "value": V(np.array([fit.values[n][0] for n in rows]), "1", ("param",),
                       "fitted value in the unit of 'unit' (deg, Nm, 1)"),
            "sensitivity": V(np.array([fit.sensitivity.get(n, math.nan) for n in rows]), "1",
                             ("param",), "RMS dT_lock/dp [Nm per unit]; faces: RMSE rise [Nm]"),
            "std_error": V(np.array([fit.std_error.get(n, math.nan) for n in rows]), "1",
                           ("param",), "one-sigma standard error [unit]"),
            "fitted": V(np.array([n in fit.fitted or n == "friction_faces" for n in rows]), "1",
                        ("param",)),
            "at_bound": V(np.array([n in bound for n in rows]), "1", ("param",),
                          "fitted value within 0.1 % of the span of a fit bound"),
        }
        groups: dict[str, dict[str, results.Var]] = {
            "cloud": {
                "T_in": V(cloud.T_in, "N m", ("point",), "differential input torque, + drive"),
                "T_lock": V(cloud.T_lock, "N m", ("point",), "|T_left - T_right| (full)"),
                "dw": V(cloud.dw, "rad/s", ("point",), "omega_left - omega_right, driven axle"),
                "speed": V(cloud.speed, "m/s", ("point",)),
                "bin": V(cloud.bin, "1", ("point",), "speed bin index"),
                "locked": V(cloud.locked, "1", ("point",),
                            "|dw| < 0.1 rad/s: T_lock is a need (lower bound), not a value"),
                "T_lock_fit": V(predict(fit, cloud.T_in, cloud.dw), "N m", ("point",),
                                "fitted capacity at each point"),
            },
            "curve": {
                "T_in": V(grid, "N m", ("T_in",)),
                "T_lock": V(predict(fit, grid), "N m", ("T_in",),
                            "fitted curve at the reference slip speed"),
            },
            "params": par,
        }
        gattrs: dict[str, dict[str, Any]] = {
            "params": {"rmse": fit.rmse, "nmse": fit.nmse, "n_points": fit.n_points,
                       "censored": fit.censored, "n_locked": fit.n_locked,
                       "locked_met": fit.locked_met, "locked_shortfall": fit.locked_shortfall,
                       "rmse_all": fit.rmse_all, "nmse_all": fit.nmse_all,
                       "locked_weight": LOCKED_EXCESS_WEIGHT,
                       "faces_identifiable": fit.faces_identifiable,
                       "wall_time": fit.wall_time, "rmse_by_faces": str(fit.cost_by_faces),
                       "success": fit.success, "message": fit.message},
            "cloud": {"T_lock_convention": T_LOCK_CONVENTION, "kind": cloud.kind,
                      "n_unconverged": cloud.n_dropped, "n_free_start": cloud.n_start},
        }
        if self.bin_fits:
            bfs = self.bin_fits
            groups["bins"] = {
                "speed": V(np.array(self.bin_speeds), "m/s", ("speed",)),
                "value": V(np.array([[bf.values[n][0] for n in rows] for bf in bfs]), "1",
                           ("speed", "param"), "per-bin fitted values [unit of params/unit]"),
                "rmse": V(np.array([bf.rmse for bf in bfs]), "N m", ("speed",)),
                "nmse": V(np.array([bf.nmse for bf in bfs]), "%", ("speed",)),
                "locked_met": V(np.array([bf.locked_met for bf in bfs]), "1", ("speed",),
                                "share of locked needs met"),
                "T_lock": V(np.array([predict(bf, grid) for bf in bfs]), "N m",
                            ("speed", "T_in"), "per-bin fitted curves on curve/T_in"),
            }
            gattrs["bins"] = {f"trend_{n}": tr.slope for n, tr in self.trend.items()}
            gattrs["bins"]["trend_units"] = "Nm per m/s"
        return groups, gattrs

    def arrays(self) -> dict[str, results.Var]:
        """The cloud, the curves, the parameter table and the per-bin fits, named
        ``<group>/<name>`` as in the result file."""
        groups, _ = self._groups()
        return {f"{g}/{n}": v for g, grp in groups.items() for n, v in grp.items()}

    def to_result_file(self) -> results.ResultFile:
        """The ``kind = fit`` file of ``lsd-ocp fit-passive`` (docs/fit.md, "Outputs")."""
        groups, gattrs = self._groups()
        attrs: dict[str, Any] = {"source": str(self.source), "source_kind": self.cloud.kind,
                                 "diff_yaml": self.yaml_text,
                                 "T_lock_convention": T_LOCK_CONVENTION,
                                 "config_yaml": self.cloud.attrs.get("config_yaml", ""),
                                 "name": self.cloud.attrs.get("name", "")}
        if self.verification is not None:
            attrs["verify"] = yaml.safe_dump(self.verification, sort_keys=False)
        return results.ResultFile(kind="fit", groups=groups, group_attrs=gattrs, attrs=attrs)

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> Fit:
        """The fit a ``kind = fit`` file holds.

        The fitted parameters come from its ``diff_yaml`` and ``params`` table, the cloud
        from ``cloud/``.  The file does not keep what only the report uses: the source lap's
        mode, lap time and mesh step, the per-bin locked shortfall and all-points RMSE, and
        the speed of a GG bin without points (all NaN after a load).
        """
        try:
            return _fit_from_file(rf, Path(path))
        except (KeyError, ValueError, TypeError, SyntaxError, yaml.YAMLError,
                ValidationError) as exc:
            raise InputError(f"{path}: not a complete fit result file ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''}); re-run "
                             "'lsd-ocp fit-passive'") from None

    # -- plots and report -------------------------------------------------------------------
    def title(self) -> str:
        """The figure title (car name, RMSE, NMSE and, censored, the locked needs met)."""
        f = self.fit
        name = self.cloud.attrs.get("name", Path(self.source).stem)
        return (f"{name}: passive fit, RMSE {f.rmse:.0f} Nm, NMSE {f.nmse:.1f} %"
                + (f" (slipping); locked needs met {100 * f.locked_met:.0f} %"
                   if f.censored else ""))

    def plot(self, **options: Any) -> dict[str, Any]:
        """``{"": figure}``: the cloud (hollow: locked) and the fitted curves (Figs 5.24,
        7.13); ``title=`` replaces the title.  Nothing is written (:meth:`save_plots` writes
        ``<stem>.png``)."""
        from lsd_ocp.fit.plots import make_fit_figure

        return {"": make_fit_figure(self.cloud, self.curves, options.get("title")
                                    or self.title())}

    def report(self) -> str:
        """The report ``fit-passive`` prints: the cloud, the parameter table with the per-bin
        fits, the metrics and notes and, after a verify, its table."""
        table = _fmt_table(self.cloud, self.fit, self.bin_fits, self.bin_speeds, self.trend,
                           self.source)
        if self.verification is not None:
            table += "\n" + format_verification(self.verification)
        return table

    def __repr__(self) -> str:
        v = "" if self.verification is None else ", verified"
        return (f"Fit({self.cloud.kind} source {self.source!s}, {self.cloud.n} points, RMSE "
                f"{self.fit.rmse:.1f} Nm, NMSE {self.fit.nmse:.2f} %{v})")


def _fit_from_file(rf: results.ResultFile, path: Path) -> Fit:
    from lsd_ocp.config.differential import PlateConfig
    from lsd_ocp.config.loader import parse_yaml

    attrs, ga = rf.attrs, rf.group_attrs
    text = str(attrs["diff_yaml"])
    plate = parse_yaml(text, "diff_yaml")[0]
    base = PlateConfig.model_validate(plate).params()  # geometry and friction law
    par = rf.groups["params"]
    pa = ga.get("params", {})
    names = [str(n) for n in par["name"].data]
    units = [str(u) for u in par["unit"].data]
    value = np.asarray(par["value"].data, float)
    fitted_flag = np.asarray(par["fitted"].data, bool)

    def table(var: str) -> dict[str, float]:
        data = np.asarray(par[var].data, float)
        return {n: float(x) for n, x in zip(names, data, strict=True) if math.isfinite(x)}

    def plate_fit(values: np.ndarray, p: Any, **metrics: Any) -> PlateFit:
        return PlateFit(
            params=p,
            fitted=tuple(n for n, f in zip(names, fitted_flag, strict=True)
                         if f and n != "friction_faces"),
            values={n: (float(v), u) for n, v, u in zip(names, values, units, strict=True)},
            sensitivity=metrics.pop("sensitivity", {}), std_error=metrics.pop("std_error", {}),
            **metrics)

    fit = plate_fit(
        value, _params_from_values(base, dict(zip(names, value, strict=True))),
        sensitivity=table("sensitivity"), std_error=table("std_error"),
        rmse=float(pa["rmse"]), nmse=float(pa["nmse"]),
        cost_by_faces={int(k): float(v) for k, v in
                       ast.literal_eval(str(pa.get("rmse_by_faces", "{}"))).items()},
        faces_identifiable=bool(pa.get("faces_identifiable", True)),
        n_points=int(pa["n_points"]), success=bool(pa.get("success", True)),
        message=str(pa.get("message", "")), wall_time=float(pa.get("wall_time", 0.0)),
        censored=bool(pa.get("censored", False)), n_locked=int(pa.get("n_locked", 0)),
        locked_met=float(pa.get("locked_met", math.nan)),
        locked_shortfall=float(pa.get("locked_shortfall", math.nan)),
        rmse_all=float(pa.get("rmse_all", math.nan)),
        nmse_all=float(pa.get("nmse_all", math.nan)))
    cg = rf.groups["cloud"]
    ca_ = ga.get("cloud", {})
    kind = str(ca_.get("kind", attrs.get("source_kind", "gg")))
    bins = np.asarray(cg["bin"].data, int)
    speed = np.asarray(cg["speed"].data, float)
    n_bins = int(bins.max()) + 1 if bins.size else 0
    if kind == "lap":
        bin_speeds = np.array([float(speed.mean()) if speed.size else math.nan])
    else:
        bin_speeds = np.array([float(speed[bins == b][0]) if (bins == b).any() else math.nan
                               for b in range(n_bins)])
    cloud = Cloud(np.asarray(cg["T_in"].data, float), np.asarray(cg["T_lock"].data, float),
                  np.asarray(cg["dw"].data, float), speed, bins, bin_speeds, kind,
                  {"config_yaml": attrs.get("config_yaml", ""), "name": attrs.get("name", "")},
                  int(ca_.get("n_unconverged", 0)), Path(str(attrs.get("source", path))), {},
                  int(ca_.get("n_free_start", 0)))
    bin_fits: list[PlateFit] = []
    bin_speed_list: list[float] = []
    trend: dict[str, SpeedTrend] = {}
    if "bins" in rf.groups:
        bg = rf.groups["bins"]
        bin_speed_list = [float(s) for s in np.asarray(bg["speed"].data, float)]
        values = np.asarray(bg["value"].data, float)
        for k in range(len(bin_speed_list)):
            vals = dict(zip(names, values[k], strict=True))
            p = _params_from_values(base, vals)
            bin_fits.append(plate_fit(
                values[k], p, rmse=float(bg["rmse"].data[k]), nmse=float(bg["nmse"].data[k]),
                cost_by_faces={}, faces_identifiable=True, n_points=0, success=True,
                message="", censored=fit.censored,
                locked_met=float(bg["locked_met"].data[k])))
        if len(bin_fits) >= 2:
            trend = speed_trend(bin_speed_list, bin_fits)
    verification = yaml.safe_load(attrs["verify"]) if "verify" in attrs else None
    return Fit(source=str(attrs.get("source", path)), cloud=cloud, fit=fit,
               plate=dict(plate), yaml_text=text,
               grid=np.asarray(rf.groups["curve"]["T_in"].data, float), bin_fits=bin_fits,
               bin_speeds=bin_speed_list, trend=trend, verification=verification)


def _params_from_values(base: Any, values: dict[str, float]) -> Any:
    """The plate parameters (SI) of a row of display values (deg, Nm, 1) on ``base``."""
    from dataclasses import replace

    si = {n: (math.radians(v) if n.startswith("ramp_angle") else float(v))
          for n, v in values.items() if n in (*FIT_PARAMETERS, "friction_faces")}
    return replace(base, **si)


# --------------------------------------------------------------------------------------------
# Fitting
# --------------------------------------------------------------------------------------------
def _source_car(cloud: Cloud) -> dict[str, Any]:
    from lsd_ocp.config.loader import parse_yaml  # the loader's limits; checked by extract too

    data = parse_yaml(cloud.attrs.get("config_yaml") or "", "config_yaml")[0] or {}
    if cloud.kind == "lap" and isinstance(data, dict):
        data = data.get("vehicle", {})
    return data if isinstance(data, dict) else {}


def _generic_base() -> dict[str, Any]:
    """Start of every base: 45 deg ramps, 12 faces and the vehicle clutch's radii."""
    r_c1, r_c2 = VEHICLE_CLUTCH_RADII_MM
    return {"type": "plate", "ramp_angle_drive_deg": 45.0, "ramp_angle_coast_deg": 45.0,
            "friction_faces": 12, "clutch_inner_radius_mm": r_c1, "clutch_outer_radius_mm": r_c2}


def _base_config(cloud: Cloud) -> dict[str, Any]:
    """Plate section supplying geometry and friction (docs/fit.md, "Geometry").

    A source whose bias came from a plate LSD (a ``gg`` map of a plate or VCP car, a passive
    lap) gives its own plate's geometry and friction: the fitted plate is the same unit.  Any
    other source (an active clutch, the optimal, open or locked lap of a car whatever its
    differential file) gets the vehicle differential's clutch radii
    (:data:`~lsd_ocp.config.clutch.VEHICLE_CLUTCH_RADII_MM`, issue 20) and the lsd-ocp defaults
    for the rest; an active clutch still gives its friction law.
    """
    base = _generic_base()
    diff = _source_car(cloud).get("differential")
    if cloud.kind == "lap" and cloud.group_attrs.get("mode", "passive") != "passive":
        diff = None  # the car file's differential was not what produced the bias
    if isinstance(diff, dict):
        if diff.get("type") == "vcp" and isinstance(diff.get("plate"), dict):
            diff = diff["plate"]
        if diff.get("type") == "plate":
            base = {k: v for k, v in base.items() if not k.startswith("clutch_")}
            base.update({k: v for k, v in diff.items() if k not in (
                "negative_preload_drive", "negative_preload_coast", "positive_preload")})
        elif diff.get("type") == "active" and "clutch_friction" in diff:
            base["clutch_friction"] = diff["clutch_friction"]
    return base


def _plate_yaml(fit: PlateFit, base: dict[str, Any]) -> dict[str, Any]:
    v = fit.value
    out = {k: val for k, val in base.items() if k not in (
        "ramp_angle_drive_deg", "ramp_angle_coast_deg", "friction_faces", "preload_gradient",
        "pinion_mate_geometry", "transition_gain")}
    out.update({
        "type": "plate",
        "ramp_angle_drive_deg": round(v("ramp_angle_drive"), 2),
        "ramp_angle_coast_deg": round(v("ramp_angle_coast"), 2),
        "friction_faces": fit.friction_faces,
        "positive_preload": round(v("preload_torque"), 1),
        "preload_gradient": round(v("preload_gradient"), 4),
        "negative_preload_drive": round(v("negative_preload_drive"), 1),
        "negative_preload_coast": round(v("negative_preload_coast"), 1),
        "transition_gain": round(v("transition_gain"), 4),
    })
    return out


def _fit(cloud: Cloud, base_cfg: Any, **kw: Any) -> PlateFit:
    """Censored fit: locked points (|dw| < 0.1 rad/s) are lower bounds (docs/fit.md)."""
    return fit_plate(cloud.T_in, cloud.T_lock, cloud.dw, locked=cloud.locked,
                     base=base_cfg.params(), **kw)


def _at_bound(fit: PlateFit) -> list[str]:
    """Fitted continuous parameters that ended within 0.1 % of the span of a bound."""
    out = []
    for n in fit.fitted:
        lo, hi = BOUNDS[n]
        v = float(getattr(fit.params, n))
        if min(v - lo, hi - v) <= 1e-3 * (hi - lo):
            out.append(n)
    return out


def _source_of(result: Any) -> tuple[results.ResultFile, str]:
    """The result file of ``result`` (a path, a Result or a ResultFile) and its label."""
    if isinstance(result, str | Path):
        path = Path(result)
        return results.read_checked(path), str(path)
    if isinstance(result, results.ResultFile):
        return result, f"<{result.kind} result>"
    if isinstance(result, Result):
        where = getattr(result, "path", None)
        name = getattr(result, "name", "") or ""
        label = str(where) if where else f"<{result.kind} result{f' {name}' if name else ''}>"
        return result.to_result_file(), label
    raise InputError(f"fit_passive: expected a gg or lap result (a result object or the path "
                     f"of its file), got {type(result).__name__}")


def fit_passive(result: Result | results.ResultFile | str | Path, *, verify: bool = False,
                progress: Callable[[str], None] | None = None) -> Fit:
    """Fit a passive plate LSD to the optimal bias of a GG-V map or a transient lap.

    Parameters
    ----------
    result : GGResult, Lap, ResultFile, str or Path
        The result of an active-LSD GG-V map (:func:`lsd_ocp.api.gg.ggv` with an active
        differential) or of an optimal-LSD transient lap (:func:`lsd_ocp.api.lap.min_time_lap`
        with ``diff="optimal"``), or the path of its result file.
    verify : bool
        Re-run the source study in memory with the fitted, the open and the locked
        differential (thesis Sec 7.3): a GG source at its speeds (areas [m^2/s^4]; the map
        settings and road friction of its stored car), a lap source on its stored transient
        settings and friction with ``warm_start: locked`` (lap times [s]).  ``verification``
        is then a dict with ``metric`` (``gg_area`` or ``lap_time``), ``optimal``,
        ``passive``, ``open``, ``locked`` (per speed for GG), ``lost_vs_optimal`` and
        ``vs_best_open_locked`` (passive minus the reference: % of area for GG, negative is a
        loss; s for laps, positive is a loss) and ``runs`` (name -> ``converged``,
        ``status``, ``wall_time``, ...).
    progress : callable, optional
        Receives one-line messages (``progress(message: str)``) as the verify runs go.

    Returns
    -------
    Fit
        ``fit.converged`` is False when a least squares or a verify run failed (no
        exception: the comparison is then incomplete, see :func:`verify_failures`).

    Raises
    ------
    InputError
        Not a gg or lap result, an unconverged source run, no locking torque, too few points,
        or (verify) a source that stores no config or settings to re-run -- the one-line
        messages ``lsd-ocp fit-passive`` prints.
    """
    from lsd_ocp.config.differential import PlateConfig

    t0 = time.perf_counter()
    rf, label = _source_of(result)
    cloud = cloud_from_result_file(rf, label)
    base = _base_config(cloud)
    try:
        base_cfg = PlateConfig.model_validate(base)
    except Exception:
        base = _generic_base()
        base_cfg = PlateConfig.model_validate(base)
    fit = _fit(cloud, base_cfg)
    bin_fits: list[PlateFit] = []
    bin_speeds: list[float] = []
    trend: dict[str, SpeedTrend] = {}
    if cloud.kind == "gg" and cloud.bin_speeds.size > 1:
        for b, sp in enumerate(cloud.bin_speeds):
            sub = cloud.subset(cloud.bin == b)
            try:
                check_points(sub, f"{label} at {sp:g} m/s")
            except InputError:
                continue
            bin_fits.append(_fit(sub, base_cfg))
            bin_speeds.append(float(sp))
        if len(bin_fits) >= 2:
            trend = speed_trend(bin_speeds, bin_fits)

    plate = _plate_yaml(fit, base)
    try:
        PlateConfig.model_validate(plate)  # what we write must load as it is
    except ValidationError as exc:  # the fit keeps to the schema's bounds; a safety net
        raise InputError(f"{label}: the plate fitted to this source is not a valid differential "
                         f"({first_error(exc)}); nothing written") from None
    quality = (f"RMSE {fit.rmse:.1f} Nm, NMSE {fit.nmse:.2f} % (Eq 3.47) over "
               f"{fit.n_slipping} slipping points; {100.0 * fit.locked_met:.0f} % of the "
               f"{fit.n_locked} locked needs met" if fit.censored else
               f"RMSE {fit.rmse:.1f} Nm, NMSE {fit.nmse:.2f} % (Eq 3.47) over {cloud.n} points")
    header = (f"# Passive plate LSD fitted by 'lsd-ocp fit-passive' to {Path(label).name} "
              f"({cloud.kind}).\n# {quality}.\n# Torques are full left/right differences "
              "(the thesis' Sec 5.7.1 / Ch. 7 locking torques are half);\n# a negative "
              "negative preload means the ramp already locks at zero input torque "
              "(docs/fit.md).\n")
    text = header + yaml.safe_dump(plate, sort_keys=False)
    t_max = max(float(np.abs(cloud.T_in).max()) * 1.05, 100.0)
    grid = np.linspace(-t_max, t_max, CURVE_POINTS)
    out = Fit(source=label, cloud=cloud, fit=fit, plate=plate, yaml_text=text, grid=grid,
              bin_fits=bin_fits, bin_speeds=bin_speeds, trend=trend)
    if verify:
        out.verification = _verify(cloud, rf, plate, progress)
    out.wall_time = time.perf_counter() - t0
    return out


# --------------------------------------------------------------------------------------------
# verify: the source study re-run in memory
# --------------------------------------------------------------------------------------------
def _stored_text(cloud: Cloud) -> str:
    text = cloud.attrs.get("config_yaml")
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{cloud.source}: the file stores no config; cannot re-run it")
    return text


def _verify(cloud: Cloud, rf: results.ResultFile, plate: dict[str, Any],
            progress: Callable[[str], None] | None) -> dict[str, Any]:
    say = progress or (lambda _msg: None)
    text = _stored_text(cloud)
    if cloud.kind == "gg":
        return _verify_gg(cloud, rf, text, plate, say)
    return _verify_lap(cloud, text, plate, say)


def _stored_car(text: str, where: str) -> Any:
    """The source's car (:class:`~lsd_ocp.api.car.Car`) from its stored ``config_yaml``."""
    from lsd_ocp.api.car import Car
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.loader import Source, parse_yaml, validate

    data, lines = parse_yaml(text, "config_yaml")
    src = Source(files={(): Path(where)}, lines=dict(lines))
    return Car(validate(data, CarConfig, src), data, src, None)


def _verify_gg(cloud: Cloud, rf: results.ResultFile, text: str, plate: dict[str, Any],
               say: Callable[[str], None]) -> dict[str, Any]:
    """GG re-runs at the source's speeds; the values are areas per speed (lists).

    ``runs`` carries one entry per re-run, as :func:`_verify_lap` does: ``converged`` (every
    envelope point converged and every area finite; unconverged points are left out of an
    area, so it is then not comparable), ``status`` and ``n_failed`` (points), ``wall_time``.
    """
    from lsd_ocp.api.gg import ggv

    car = _stored_car(text, str(cloud.source))
    speeds = [float(s) for s in cloud.bin_speeds]
    friction = float(rf.group_attrs.get("envelope", {}).get("lambda_mu", 1.0))
    out: dict[str, Any] = {"metric": "gg_area", "units": "m^2/s^4", "speeds": speeds,
                           "optimal": [float(a) for a in rf.groups["envelope"]["area"].data],
                           "runs": {}}
    for name, diff in (("passive", plate), ("open", "open"), ("locked", "locked")):
        say(f"verify: GG-V map with the {name} differential")
        t0 = time.perf_counter()
        res = ggv(car.with_diff(diff), speeds, friction=friction, check=False).envelopes
        out[name] = [float(e.area) for e in res.envelopes]
        n_points = sum(int(e.converged.size) for e in res.envelopes)
        n_failed = int(res.n_failed)
        out["runs"][name] = {
            "converged": n_failed == 0 and all(math.isfinite(a) for a in out[name]),
            "status": f"{n_points - n_failed}/{n_points} points converged",
            "n_failed": n_failed, "wall_time": time.perf_counter() - t0}
    opt = np.array(out["optimal"])
    pas = np.array(out["passive"])
    best = np.maximum(out["open"], out["locked"])
    out["lost_vs_optimal"] = [float(v) for v in 100.0 * (pas - opt) / opt]
    out["vs_best_open_locked"] = [float(v) for v in 100.0 * (pas - best) / best]
    out["difference_units"] = "% of area (negative: smaller envelope)"
    return out


def _source_settings(cloud: Cloud) -> Any:
    from lsd_ocp.config.ocp import TransientSettings

    st_json = cloud.attrs.get("transient_settings")
    if not isinstance(st_json, str) or not st_json.strip():
        raise InputError(f"{cloud.source}: the lap file stores no transient settings (root "
                         "attribute transient_settings); cannot re-run it on the same mesh")
    try:
        return TransientSettings.model_validate_json(st_json)
    except ValidationError as exc:
        raise InputError(f"{cloud.source}: root attribute transient_settings: "
                         f"{first_error(exc)}") from None


def _stored_track(text: str, where: str) -> tuple[Any, Any]:
    """The source's track (:class:`~lsd_ocp.api.track.Track`) and car
    (:class:`~lsd_ocp.api.car.Car`) from its stored ``config_yaml`` (a track file with its
    vehicle, embedded files read)."""
    from lsd_ocp.api.car import Car
    from lsd_ocp.api.track import Track
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.lap import LapConfig
    from lsd_ocp.config.loader import Source, parse_yaml, validate
    from lsd_ocp.config.track_file import build_lap_track

    data, lines = parse_yaml(text, "config_yaml")
    src = Source(files={(): Path(where)}, lines=dict(lines))
    cfg = validate(data, LapConfig, src)
    vehicle = data["vehicle"]
    vsrc = Source(files={(): Path(where)},
                  lines={k[1:]: n for k, n in src.lines.items() if k[:1] == ("vehicle",)})
    car = Car(validate(vehicle, CarConfig, vsrc), vehicle, vsrc, None)
    return Track(cfg, build_lap_track(where, cfg, src), text, Path(where)), car


def _verify_lap(cloud: Cloud, text: str, plate: dict[str, Any],
                say: Callable[[str], None]) -> dict[str, Any]:
    """Transient re-runs on the source's mesh and settings (its ``transient_settings``).

    The NLPs are the source's (mesh, collocation, limits, ``eps_dw``, IPOPT options, the
    source's road friction); only ``warm_start`` is set to ``locked``, a start point: the
    passive problem then starts from the locked-axle solution (cold starts from the QSS guess
    failed on the bend, docs/fit.md), while open and locked ignore it.
    """
    from lsd_ocp.api.lap import min_time_lap

    settings = _source_settings(cloud).model_copy(update={"warm_start": "locked"})
    friction = cloud.group_attrs.get("friction")
    friction = float(friction) if friction is not None else None
    track, car = _stored_track(text, str(cloud.source))
    out: dict[str, Any] = {"metric": "lap_time", "units": "s",
                           "optimal": float(cloud.group_attrs.get("lap_time", math.nan)),
                           "mesh_step": float(cloud.group_attrs.get("mesh_step", math.nan)),
                           "runs": {}}
    for name in ("locked", "passive", "open"):
        say(f"verify: transient lap with the {name} differential")
        t0 = time.perf_counter()
        lap = min_time_lap(track, car=car, diff=plate if name == "passive" else name,
                           settings=settings, friction=friction, progress=say, check=False)
        if lap.converged:
            out[name] = float(lap.lap_time)
            run = {"converged": True, "status": lap.ipopt_status,
                   "iterations": int(lap.iterations), "solve_time": float(lap.solve_time)}
        else:
            msg = (f"{lap.name}: IPOPT did not converge ({lap.ipopt_status}, "
                   f"{lap.iterations} iterations)")
            out[name] = math.nan
            out[f"{name}_error"] = msg
            run = {"converged": False, "status": msg}
        run["wall_time"] = time.perf_counter() - t0
        out["runs"][name] = run
    refs = [v for v in (out["open"], out["locked"]) if math.isfinite(v)]
    best = min(refs) if len(refs) == 2 else math.nan
    out["lost_vs_optimal"] = out["passive"] - out["optimal"]
    out["vs_best_open_locked"] = out["passive"] - best
    out["difference_units"] = "s (positive: slower)"
    return out


def verify_failures(v: dict[str, Any] | None) -> list[str]:
    """Names of the verify runs that did not converge (or gave no value).

    ``v`` is :attr:`Fit.verification`: ``runs`` (name -> ``{"converged": ...}``) and each
    run's value, one lap time for a lap source or one area per speed (a list) for a GG source;
    a run fails when its entry says so or when any of its values is not finite.
    """
    if not v:
        return []
    runs = v.get("runs", {})
    bad = [n for n, r in runs.items() if not r.get("converged", True)]
    for n in ("passive", "open", "locked"):
        if n in v and n not in bad:
            values = np.asarray(v[n], dtype=float)
            if values.size == 0 or not np.isfinite(values).all():
                bad.append(n)
    return bad


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
def _fmt_table(cloud: Cloud, fit: PlateFit, bin_fits: list[PlateFit], bin_speeds: list[float],
               trend: dict[str, SpeedTrend], source: str | Path) -> str:
    left_out = (f"{cloud.n_dropped} unconverged left out" if cloud.kind == "gg" else
                f"{cloud.n_dropped} non-finite and {cloud.n_start} free-start sample(s) "
                "(s = 0, Eq 7.31) left out")
    lines = [
        f"passive plate LSD fitted to {source} ({cloud.kind}, {cloud.n} points: "
        f"{int((cloud.T_in > 0).sum())} drive, {int((cloud.T_in < 0).sum())} coast, "
        f"{int(cloud.locked.sum())} locked; {left_out})",
        f"locking torque: {T_LOCK_CONVENTION}",
    ]
    if cloud.kind == "lap":
        ga = cloud.group_attrs
        lines.append(f"source lap: {ga.get('mode', '?')} differential, "
                     f"{float(ga.get('lap_time', math.nan)):.4f} s, mesh step "
                     f"{float(ga.get('mesh_step', math.nan)):.2f} m; input torque = driven-axle "
                     "share of gamma_t (coast: the driven-axle brake torque)")
    lines.append("")
    bound = _at_bound(fit)
    head = f"{'parameter':<24}{'all points':>12}{'sens.':>10}{'std err':>10}  unit"
    for sp in bin_speeds:
        head += f"{f'{sp:g} m/s':>10}"
    lines.append(head)
    for n in PARAM_ROWS:
        val, unit = fit.values[n]
        fitted = n in fit.fitted or n == "friction_faces"
        sens = fit.sensitivity.get(n, math.nan)
        err = fit.std_error.get(n, math.nan)
        row = (f"{n:<24}{val:>12.2f}{sens:>10.3g}{err:>10.3g}  {unit}"
               if fitted else f"{n:<24}{val:>12.3g}{'fixed':>10}{'':>10}  {unit}")
        for bf in bin_fits:
            row += f"{bf.values[n][0]:>10.1f}"
        if n in bound:
            row += "  (at a bound)"
        lines.append(row)
    what = "slipping" if fit.censored else "all"
    rows = [
        (f"RMSE ({what})", "rmse", "Nm", ".1f"),
        (f"NMSE ({what}, Eq 3.47)", "nmse", "%", ".2f"),
        ("locked needs met", "locked_met", "%", ".1f"),
        ("locked shortfall RMS", "locked_shortfall", "Nm", ".1f"),
        ("RMSE (all as values)", "rmse_all", "Nm", ".1f"),
    ]
    for label, attr, unit, fmt in rows:
        scale = 100.0 if attr == "locked_met" else 1.0
        row = f"{label:<24}{getattr(fit, attr) * scale:>12{fmt}}{'':>20}  {unit:<4}"
        for bf in bin_fits:
            row += f"{getattr(bf, attr) * scale:>10{fmt}}"
        lines.append(row)
    lines.append("")
    if fit.censored:
        lines.append(f"locked points ({fit.n_locked} of {fit.n_points}, |dw| < 0.1 rad/s) are "
                     "lower bounds on the capacity: only a shortfall is fitted, with a weight "
                     f"{LOCKED_EXCESS_WEIGHT:g} on capacity above their need envelope")
    lines.append("sensitivity: RMS of dT_lock/dp over the cloud [Nm per unit]; friction_faces: "
                 "RMSE rise [Nm] at the nearest other count")
    if bound:
        lines.append(f"at a bound of the fit ({', '.join(bound)}): the data do not fix it; a "
                     "side with only locked points is set by the excess weight (docs/fit.md)")
    if not fit.faces_identifiable:
        lines.append("friction faces: several counts fit equally well (the clutch friction "
                     "does not depend on the clamp load); kept: the count whose ramp angles make "
                     "the gradient least sensitive to the angle")
    lines.append(f"thesis convention (half locking torque): T_pp = "
                 f"{fit.value('preload_torque') / 2:.1f} Nm; negative preloads are input "
                 "torques and need no conversion")
    for n, tr in trend.items():
        lines.append(f"speed trend of {n}: {tr.slope:+.2f} Nm per m/s "
                     f"({', '.join(f'{v:.0f}' for v in tr.values)} Nm at "
                     f"{', '.join(f'{s:g}' for s in tr.speeds)} m/s)")
    return "\n".join(lines)


def format_verification(v: dict[str, Any]) -> str:
    """The verify table ``fit-passive --verify`` prints."""
    lines = ["", "verify (source job re-run with the fitted passive diff):"]
    if v["metric"] == "gg_area":
        lines.append(f"{'speed':>8}{'optimal':>10}{'passive':>10}{'open':>10}{'locked':>10}"
                     f"{'vs opt %':>10}{'vs best %':>10}")
        for k, sp in enumerate(v["speeds"]):
            lines.append(f"{sp:>8g}" + "".join(f"{v[n][k]:>10.2f}" for n in (
                "optimal", "passive", "open", "locked")) +
                f"{v['lost_vs_optimal'][k]:>10.3f}{v['vs_best_open_locked'][k]:>10.3f}")
        for n, run in v.get("runs", {}).items():
            lines.append(f"  {n}: {run['status']}, {run['wall_time']:.1f} s"
                         + ("" if run["converged"] else " (FAILED: areas not comparable)"))
    else:
        lines.append("lap time [s]: " + ", ".join(
            f"{n} {v[n]:.4f}" for n in ("optimal", "passive", "open", "locked")))
        lines.append(f"passive - optimal: {v['lost_vs_optimal'] * 1e3:+.2f} ms; passive - best "
                     f"of open/locked: {v['vs_best_open_locked'] * 1e3:+.2f} ms")
        for n, run in v.get("runs", {}).items():
            lines.append(f"  {n}: " + (f"{run['status']}, {run['iterations']} iterations, "
                                       f"{run['wall_time']:.1f} s" if run["converged"] else
                                       f"FAILED ({run['status']})"))
    return "\n".join(lines)
