"""``lsd-ocp fit-passive``: fit a passive plate LSD to an optimal torque-bias history (issue 6).

Steps: extract the (T_in, T_lock) cloud of a ``gg`` or ``lap`` result
(:mod:`lsd_ocp.fit.extract`), fit the plate LSD to all points (and, for GG input, to each speed
bin, with the speed trend of the preloads; :mod:`lsd_ocp.fit.plate_fit`), then write the
differential YAML (accepted as is by ``check``, ``gg --diff`` and ``lap --diff``), an HDF5 file
(``kind = fit``) with the cloud, the fitted curves and the metrics, and a PNG.  ``verify=True``
re-runs the source job with the fitted diff, the open diff and the locked axle.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from lsd_ocp import results
from lsd_ocp.config.clutch import VEHICLE_CLUTCH_RADII_MM
from lsd_ocp.errors import InputError
from lsd_ocp.fit.extract import (
    T_LOCK_CONVENTION,
    Cloud,
    check_points,
    extract_cloud,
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
from lsd_ocp.fit.plots import plot_fit
from lsd_ocp.jobs.common import check_outputs

__all__ = ["FitJob", "run_fit"]

_PARAM_ROWS = (*FIT_PARAMETERS[:2], "friction_faces", *FIT_PARAMETERS[2:])


@dataclass
class FitJob:
    """What one ``fit-passive`` run produced.

    Attributes
    ----------
    table : str
        The printed report.
    files : list of Path
        YAML, HDF5 and PNG written.
    params : dict
        Fitted values of the pooled fit, name -> value in display units (deg, Nm, 1).
    metrics : dict
        Of the pooled fit: ``rmse`` [Nm] and ``nmse`` [%] over the slipping points,
        ``n_points``, ``n_locked``, ``locked_met`` (share of locked needs met) [1],
        ``locked_shortfall`` [Nm], ``rmse_all`` (every point as a value) [Nm], ``wall_time``
        [s].
    verify : dict or None
        See :func:`run_fit`.
    fit : PlateFit
        The pooled fit.
    bin_fits : list of PlateFit
        Per speed bin (GG input with more than one speed), else empty.
    trend : dict
        Speed trends of the preloads (name -> SpeedTrend), GG input only.
    """

    table: str
    files: list[Path]
    params: dict[str, float]
    metrics: dict[str, float]
    verify: dict[str, Any] | None
    fit: PlateFit
    bin_fits: list[PlateFit] = field(default_factory=list)
    bin_speeds: list[float] = field(default_factory=list)
    trend: dict[str, SpeedTrend] = field(default_factory=dict)
    yaml_text: str = ""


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


def _fmt_table(cloud: Cloud, fit: PlateFit, bin_fits: list[PlateFit], bin_speeds: list[float],
               trend: dict[str, SpeedTrend], source: Path) -> str:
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
    for n in _PARAM_ROWS:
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


def run_fit(results_path: str | Path, *, output_yaml: str | Path | None = None,
            verify: bool = False) -> FitJob:
    """Fit a passive plate LSD to the optimal bias of a ``gg`` or ``lap`` result.

    Parameters
    ----------
    results_path : str or Path
        HDF5 result of ``lsd-ocp gg`` (active diff) or ``lsd-ocp lap --method transient``.
    output_yaml : str or Path, optional
        Differential YAML to write (default ``<results stem>_fit.yaml`` beside the input); the
        HDF5 (``*_fit.h5``) and PNG (``*_fit.png``) go beside it.
    verify : bool
        Re-run the source job with the fitted, open and locked differentials.  ``verify`` is
        then a dict with ``metric`` (``gg_area`` [m^2/s^4] or ``lap_time`` [s]), ``optimal``,
        ``passive``, ``open``, ``locked`` (per speed for GG), ``lost_vs_optimal`` and
        ``vs_best_open_locked`` (passive minus the reference, in % of area for GG -- negative
        is a loss -- and in s for laps -- positive is a loss), and ``runs`` (name ->
        ``converged``, ``status``, ``wall_time``, ... of each re-run, for both sources).

    Raises
    ------
    InputError
        Wrong kind of result, unconverged source run, too few points.
    """
    from lsd_ocp.config.differential import PlateConfig

    t0 = time.perf_counter()
    src = Path(results_path)
    yaml_path = (Path(output_yaml) if output_yaml is not None
                 else src.with_name(f"{src.stem}_fit.yaml"))
    stem = yaml_path.with_suffix("")
    h5_path = (stem.with_name(f"{stem.name}.h5") if yaml_path.suffix != ".h5"
               else stem.with_name(f"{stem.name}_fit.h5"))
    check_outputs(yaml_path, [h5_path, stem.with_name(f"{stem.name}.png")], inputs=[src],
                  suffixes=(".yaml", ".yml"))
    cloud = extract_cloud(src)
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
                check_points(sub, f"{src} at {sp:g} m/s")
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
        raise InputError(f"{src}: the plate fitted to this source is not a valid differential "
                         f"({first_error(exc)}); nothing written") from None
    quality = (f"RMSE {fit.rmse:.1f} Nm, NMSE {fit.nmse:.2f} % (Eq 3.47) over "
               f"{fit.n_slipping} slipping points; {100.0 * fit.locked_met:.0f} % of the "
               f"{fit.n_locked} locked needs met" if fit.censored else
               f"RMSE {fit.rmse:.1f} Nm, NMSE {fit.nmse:.2f} % (Eq 3.47) over {cloud.n} points")
    header = (f"# Passive plate LSD fitted by 'lsd-ocp fit-passive' to {src.name} "
              f"({cloud.kind}).\n# {quality}.\n# Torques are full left/right differences "
              "(the thesis' Sec 5.7.1 / Ch. 7 locking torques are half);\n# a negative "
              "negative preload means the ramp already locks at zero input torque "
              "(docs/fit.md).\n")
    text = header + yaml.safe_dump(plate, sort_keys=False)
    written = results.write_text(yaml_path, text)  # the temporary file until the run ends

    t_max = max(float(np.abs(cloud.T_in).max()) * 1.05, 100.0)
    grid = np.linspace(-t_max, t_max, 401)
    curves = {f"fit, all points (z_f = {fit.friction_faces})": (grid, predict(fit, grid))}
    for sp, bf in zip(bin_speeds, bin_fits, strict=True):
        curves[f"fit at {sp:g} m/s"] = (grid, predict(bf, grid))

    check = None
    if verify:
        with results.direct():  # the verify runs write scratch files of their own
            check = _verify(cloud, written)

    V = results.Var
    rows = list(_PARAM_ROWS)
    par = {
        "name": V(np.array(rows, dtype=object), "1", ("param",)),
        "unit": V(np.array([fit.values[n][1] for n in rows], dtype=object), "1", ("param",)),
        "value": V(np.array([fit.values[n][0] for n in rows]), "1", ("param",),
                   "fitted value in the unit of 'unit' (deg, Nm, 1)"),
        "sensitivity": V(np.array([fit.sensitivity.get(n, math.nan) for n in rows]), "1",
                         ("param",), "RMS dT_lock/dp [Nm per unit]; faces: RMSE rise [Nm]"),
        "std_error": V(np.array([fit.std_error.get(n, math.nan) for n in rows]), "1",
                       ("param",), "one-sigma standard error [unit]"),
        "fitted": V(np.array([n in fit.fitted or n == "friction_faces" for n in rows]), "1",
                    ("param",)),
        "at_bound": V(np.array([n in _at_bound(fit) for n in rows]), "1", ("param",),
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
                   "faces_identifiable": fit.faces_identifiable, "wall_time": fit.wall_time,
                   "rmse_by_faces": str(fit.cost_by_faces)},
        "cloud": {"T_lock_convention": T_LOCK_CONVENTION, "kind": cloud.kind,
                  "n_unconverged": cloud.n_dropped, "n_free_start": cloud.n_start},
    }
    if bin_fits:
        groups["bins"] = {
            "speed": V(np.array(bin_speeds), "m/s", ("speed",)),
            "value": V(np.array([[bf.values[n][0] for n in rows] for bf in bin_fits]), "1",
                       ("speed", "param"), "per-bin fitted values [unit of params/unit]"),
            "rmse": V(np.array([bf.rmse for bf in bin_fits]), "N m", ("speed",)),
            "nmse": V(np.array([bf.nmse for bf in bin_fits]), "%", ("speed",)),
            "locked_met": V(np.array([bf.locked_met for bf in bin_fits]), "1", ("speed",),
                            "share of locked needs met"),
            "T_lock": V(np.array([predict(bf, grid) for bf in bin_fits]), "N m",
                        ("speed", "T_in"), "per-bin fitted curves on curve/T_in"),
        }
        gattrs["bins"] = {f"trend_{n}": tr.slope for n, tr in trend.items()}
        gattrs["bins"]["trend_units"] = "Nm per m/s"
    attrs: dict[str, Any] = {"source": str(src), "source_kind": cloud.kind,
                             "diff_yaml": text, "T_lock_convention": T_LOCK_CONVENTION,
                             "config_yaml": cloud.attrs.get("config_yaml", ""),
                             "name": cloud.attrs.get("name", "")}
    if check is not None:
        attrs["verify"] = yaml.safe_dump(check, sort_keys=False)
    h5 = results.write(h5_path,
                       results.ResultFile(kind="fit", groups=groups, group_attrs=gattrs,
                                          attrs=attrs))
    png = plot_fit(cloud, curves, stem.with_name(f"{stem.name}.png"),
                   f"{cloud.attrs.get('name', src.stem)}: passive fit, RMSE {fit.rmse:.0f} Nm, "
                   f"NMSE {fit.nmse:.1f} %" + (f" (slipping); locked needs met "
                                               f"{100 * fit.locked_met:.0f} %"
                                               if fit.censored else ""))
    table = _fmt_table(cloud, fit, bin_fits, bin_speeds, trend, src)
    if check is not None:
        table += "\n" + _fmt_verify(check)
    metrics = {"rmse": fit.rmse, "nmse": fit.nmse, "n_points": float(fit.n_points),
               "n_locked": float(fit.n_locked), "locked_met": fit.locked_met,
               "locked_shortfall": fit.locked_shortfall, "rmse_all": fit.rmse_all,
               "wall_time": time.perf_counter() - t0}
    return FitJob(table=table, files=[yaml_path, h5, png],
                  params={n: fit.values[n][0] for n in rows}, metrics=metrics, verify=check,
                  fit=fit, bin_fits=bin_fits, bin_speeds=bin_speeds, trend=trend,
                  yaml_text=text)


# --------------------------------------------------------------------------------------------
# --verify
# --------------------------------------------------------------------------------------------
def _verify(cloud: Cloud, fitted_yaml: Path) -> dict[str, Any]:
    text = cloud.attrs.get("config_yaml")
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{cloud.source}: the file stores no config; cannot re-run it")
    with tempfile.TemporaryDirectory(prefix="lsd_ocp_verify_") as tmp:
        d = Path(tmp)
        cfg = d / "source.yaml"
        cfg.write_text(text)
        diffs = {"passive": fitted_yaml}
        for kind in ("open", "locked"):
            p = d / f"{kind}.yaml"
            p.write_text(yaml.safe_dump({"type": kind}))
            diffs[kind] = p
        if cloud.kind == "gg":
            return _verify_gg(cloud, cfg, diffs)
        return _verify_lap(cloud, cfg, diffs, d)


def _verify_gg(cloud: Cloud, cfg: Path, diffs: dict[str, Path]) -> dict[str, Any]:
    """GG re-runs at the source's speeds; the values are areas per speed (lists).

    ``runs`` carries one entry per re-run, as :func:`_verify_lap` does: ``converged`` (every
    envelope point converged and every area finite; unconverged points are left out of an
    area, so it is then not comparable), ``status`` and ``n_failed`` (points), ``wall_time``.
    """
    from lsd_ocp.jobs import gg as gg_job
    from lsd_ocp.jobs.common import load_car

    rf = results.read(cloud.source)
    speeds = [float(s) for s in cloud.bin_speeds]
    out: dict[str, Any] = {"metric": "gg_area", "units": "m^2/s^4", "speeds": speeds,
                           "optimal": [float(a) for a in rf.groups["envelope"]["area"].data],
                           "runs": {}}
    for name, path in diffs.items():
        t0 = time.perf_counter()
        res = gg_job.compute(load_car(cfg, path), speeds)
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


def _verify_lap(cloud: Cloud, cfg: Path, diffs: dict[str, Path], d: Path) -> dict[str, Any]:
    """Transient re-runs on the source's mesh and settings (its ``transient_settings``).

    The NLPs are the source's (mesh, collocation, limits, ``eps_dw``, IPOPT options, the
    source's road friction); only ``warm_start`` is set to ``locked``, a start point: the
    passive problem then starts from the locked-axle solution (cold starts from the QSS guess
    failed on the bend, docs/fit.md), while open and locked ignore it.
    """
    from pydantic import ValidationError

    from lsd_ocp.config.ocp import TransientSettings
    from lsd_ocp.errors import SolverError
    from lsd_ocp.jobs.lap_transient import run_transient

    st_json = cloud.attrs.get("transient_settings")
    if not isinstance(st_json, str) or not st_json.strip():
        raise InputError(f"{cloud.source}: the lap file stores no transient settings (root "
                         "attribute transient_settings); cannot re-run it on the same mesh")
    try:
        source_settings = TransientSettings.model_validate_json(st_json)
    except ValidationError as exc:
        raise InputError(f"{cloud.source}: root attribute transient_settings: "
                         f"{first_error(exc)}") from None
    settings = source_settings.model_copy(update={"warm_start": "locked"})
    friction = cloud.group_attrs.get("friction")
    friction = float(friction) if friction is not None else None
    out: dict[str, Any] = {"metric": "lap_time", "units": "s",
                           "optimal": float(cloud.group_attrs.get("lap_time", math.nan)),
                           "mesh_step": float(cloud.group_attrs.get("mesh_step", math.nan)),
                           "runs": {}}
    for name in ("locked", "passive", "open"):
        arg: Any = diffs["passive"] if name == "passive" else name
        t0 = time.perf_counter()
        try:
            job = run_transient(cfg, diff=arg, friction=friction, output=d / f"{name}.h5",
                                settings=settings)
            out[name] = float(job.lap_time)
            run = {"converged": True, "status": job.ipopt_status,
                   "iterations": int(job.iterations), "solve_time": float(job.solve_time)}
        except SolverError as exc:
            out[name] = math.nan
            out[f"{name}_error"] = str(exc)
            run = {"converged": False, "status": str(exc)}
        run["wall_time"] = time.perf_counter() - t0
        out["runs"][name] = run
    refs = [v for v in (out["open"], out["locked"]) if math.isfinite(v)]
    best = min(refs) if len(refs) == 2 else math.nan
    out["lost_vs_optimal"] = out["passive"] - out["optimal"]
    out["vs_best_open_locked"] = out["passive"] - best
    out["difference_units"] = "s (positive: slower)"
    return out


def _fmt_verify(v: dict[str, Any]) -> str:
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
