"""The (input torque, locking torque) cloud of a ``gg`` or ``lap`` result (Sec 5.7.1, 7.3).

* **gg** (active-LSD envelope, ``kind = gg``): ``points/T_in`` is already the input torque of the
  models (engine torque x overall ratio on drive, minus the driven-axle brake torque on coast,
  Eq 3.1-3.4); ``T_lock = |points/T_bias|``; ``dw`` from ``points/omega`` of the driven axle;
  one speed bin per envelope speed; unconverged envelope points are left out.
* **lap** (transient run, ``kind = lap`` with a ``lap/T_bias`` history): the input torque is the
  driven axle's share of gamma_t, ``k_p(gamma_t) gamma_t`` for a rear-driven car (the same
  input the passive OCP mode feeds the differential; k_p from the car's torque split), and
  ``T_lock = |lap/T_bias|`` (the file's ``lap/T_lock`` is the half-size Chapter 7 value, not
  used).  One bin.  On an open track (``lap`` attribute ``closed = False``) the first mesh
  node is left out: the initial state there is a decision variable (Eq 7.31; even the
  ``initial: given`` start leaves the wheel speeds free), so its wheel-speed difference and
  bias are chosen by the optimiser, not produced by the dynamics (on the 90-degree bend: a
  slipping bias of 0.8-2.2 kNm at s = 0 on the braking straight, the only slipping coast
  point, docs/fit.md).

``T_lock`` is the full difference |T_left - T_right| throughout (docs/differential.md).

A source that cannot be fitted is an :class:`~lsd_ocp.errors.InputError` naming the file and
the dataset or attribute: a missing or misshapen dataset, a missing or corrupt ``config_yaml``
(the driven axle is read from it, never assumed), or no locking torque at all (an open
differential's result).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from lsd_ocp import results
from lsd_ocp.errors import InputError
from lsd_ocp.models.differential import LOCK_THRESHOLD

__all__ = ["MIN_POINTS", "MIN_POINTS_PER_SIDE", "Cloud", "cloud_from_result_file",
           "extract_cloud"]

#: Fewest converged points a fit accepts (a few per fitted parameter).
MIN_POINTS = 12
#: Fewest points on each of the drive and coast sides.
MIN_POINTS_PER_SIDE = 3
#: Largest share of unconverged GG points accepted before the run counts as unconverged.
MAX_FAILED_FRACTION = 0.5
#: A cloud whose locking torques all lie below this has nothing to fit [Nm].
MIN_LOCKING_TORQUE = 1.0

T_LOCK_CONVENTION = ("T_lock = |T_left - T_right| (full difference, thesis Ch. 3 and "
                     "docs/differential.md); Sec 5.7.1 and Ch. 7 plot half of it")


@dataclass
class Cloud:
    """Points of (input torque, locking torque) from one result file.

    Attributes
    ----------
    T_in : numpy.ndarray
        Signed input torque [Nm], > 0 drive, < 0 coast.
    T_lock : numpy.ndarray
        |T_left - T_right| [Nm].
    dw : numpy.ndarray
        omega_left - omega_right of the driven axle [rad/s].
    speed : numpy.ndarray
        Vehicle speed of each point [m/s].
    bin : numpy.ndarray
        Speed-bin index of each point (GG: the envelope speed; lap: 0).
    bin_speeds : numpy.ndarray
        Speed of each bin [m/s] (lap: the mean speed).
    kind : str
        ``gg`` or ``lap``.
    attrs : dict
        Root attributes of the source file (config_yaml, config_file, name, ...).
    n_dropped : int
        Unconverged points left out.
    n_start : int
        Lap input: boundary samples of a free start left out (the first node of an open
        track; module docstring).
    """

    T_in: np.ndarray
    T_lock: np.ndarray
    dw: np.ndarray
    speed: np.ndarray
    bin: np.ndarray
    bin_speeds: np.ndarray
    kind: str
    attrs: dict[str, Any] = field(default_factory=dict)
    n_dropped: int = 0
    source: Path | None = None
    group_attrs: dict[str, Any] = field(default_factory=dict)
    n_start: int = 0

    @property
    def locked(self) -> np.ndarray:
        """Points with |dw| below the thesis lock threshold (0.1 rad/s)."""
        return np.abs(self.dw) < LOCK_THRESHOLD

    @property
    def n(self) -> int:
        return int(self.T_in.size)

    def subset(self, mask: np.ndarray) -> Cloud:
        """The points selected by ``mask``."""
        return Cloud(self.T_in[mask], self.T_lock[mask], self.dw[mask], self.speed[mask],
                     self.bin[mask], self.bin_speeds, self.kind, self.attrs, self.n_dropped,
                     self.source, self.group_attrs, self.n_start)


def _config(attrs: dict[str, Any], path: Path) -> dict[str, Any]:
    """The source's config (root attribute ``config_yaml``), which must be a YAML mapping."""
    text = attrs.get("config_yaml")
    if text is None:
        raise InputError(
            f"{path}: root attribute config_yaml is missing: the source's config (and so its "
            "driven axle) is unknown; re-run the source job to get a complete result file")
    if not isinstance(text, str) or not text.strip():
        got = "an empty value" if isinstance(text, str) else f"{type(text).__name__} {text!r:.40}"
        raise InputError(f"{path}: root attribute config_yaml: expected the source's config as "
                         f"YAML text, got {got}")
    from lsd_ocp.config.loader import parse_yaml  # the loader's limits (aliases, depth, keys)
    from lsd_ocp.errors import ConfigError

    try:
        data, _ = parse_yaml(text, "config_yaml")
    except ConfigError as exc:
        what = exc.messages[0].removeprefix("config_yaml").lstrip(":")
        line, _, why = what.partition(": ")
        at = f" (line {line})" if line.isdigit() else ""
        raise InputError(f"{path}: root attribute config_yaml: not valid YAML{at}: "
                         f"{why if line.isdigit() else what.strip()}; the file is damaged, "
                         "re-run the source job") from None
    except Exception:
        raise InputError(f"{path}: root attribute config_yaml: not valid YAML; the file is "
                         "damaged, re-run the source job") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: root attribute config_yaml: expected a YAML mapping (the "
                         f"source's config), got {type(data).__name__}")
    return data


def _car_section(kind: str, cfg: dict[str, Any], path: Path) -> dict[str, Any]:
    if kind == "lap":
        car = cfg.get("vehicle")
        if not isinstance(car, dict):
            raise InputError(f"{path}: root attribute config_yaml: key 'vehicle' is missing or "
                             "not a mapping (a lap result stores its track file with the car)")
        return car
    return cfg


def _layout(car: dict[str, Any], path: Path) -> str:
    """The driven axle of a stored car config (the schema's default 'rwd' if not stated)."""
    dt = car.get("drivetrain")
    if not isinstance(dt, dict):
        raise InputError(f"{path}: root attribute config_yaml: key 'drivetrain' is missing or "
                         "not a mapping, so the driven axle is unknown")
    layout = dt.get("layout", "rwd")
    if layout not in ("rwd", "fwd"):
        raise InputError(f"{path}: root attribute config_yaml: drivetrain.layout: expected "
                         f"'rwd' or 'fwd', got {layout!r}")
    return str(layout)


def _array(group: dict[str, results.Var], name: str, where: str, path: Path,
           shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Dataset ``where/name`` as a float array of ``shape`` (None: any length there)."""
    data = np.asarray(group[name].data)
    if data.dtype.kind not in "biuf":
        raise InputError(f"{path}: dataset {where}/{name}: expected numbers, got "
                         f"{data.dtype} data")
    if shape is not None and (data.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(data.shape, shape,
                                                                  strict=True))):
        want = "(" + ", ".join("n" if w is None else str(w) for w in shape) + ")"
        raise InputError(f"{path}: dataset {where}/{name}: shape {data.shape}, expected "
                         f"{want}")
    return data.astype(float)


def first_error(exc: ValidationError) -> str:
    """``key.path: message`` of the first error of a pydantic validation."""
    errs = exc.errors()
    if not errs:
        return str(exc).strip().splitlines()[0] if str(exc).strip() else "invalid"
    key = ".".join(str(k) for k in errs[0].get("loc", ()))
    return f"{key + ': ' if key else ''}{errs[0].get('msg', '')}"


def check_points(cloud: Cloud, where: str, min_points: int = MIN_POINTS) -> None:
    """Raise InputError when ``cloud`` has too few points in total or on either side."""
    n_drive = int((cloud.T_in > 0).sum())
    n_coast = int((cloud.T_in < 0).sum())
    if cloud.n < min_points or min(n_drive, n_coast) < MIN_POINTS_PER_SIDE:
        raise InputError(
            f"{where}: too few points to fit a plate LSD: {cloud.n} converged "
            f"({n_drive} drive, {n_coast} coast); need at least {min_points}, and "
            f"{MIN_POINTS_PER_SIDE} on each side")


def extract_cloud(path: str | Path, *, min_points: int = MIN_POINTS) -> Cloud:
    """Read a ``gg`` or ``lap`` result file and return its (T_in, T_lock) cloud.

    Raises
    ------
    InputError
        Not a readable result file, the wrong kind of result, an unconverged source run or too
        few points.
    """
    path = Path(path)
    return cloud_from_result_file(results.read_checked(path), path, min_points=min_points)


def cloud_from_result_file(rf: results.ResultFile, source: str | Path, *,
                           min_points: int = MIN_POINTS) -> Cloud:
    """The (T_in, T_lock) cloud of an in-memory ``gg`` or ``lap`` result file ``rf``.

    ``source`` names the result in error messages and becomes :attr:`Cloud.source` (the file
    it was read from, or a label for a result held in memory, e.g. the study API's
    ``GGResult.to_result_file()``).  Raises the same InputError as :func:`extract_cloud`.
    """
    path = Path(source)
    if rf.kind == "gg":
        cloud = _from_gg(rf, path)
    elif rf.kind == "lap":
        cloud = _from_lap(rf, path)
    else:
        raise InputError(
            f"{path}: a {rf.kind or 'unknown'!r} result cannot be fitted; give the result of "
            "'lsd-ocp gg' (an active-LSD envelope) or 'lsd-ocp lap --method transient'")
    if cloud.n and float(np.max(cloud.T_lock)) < MIN_LOCKING_TORQUE:
        diff = rf.attrs.get("differential", "")
        raise InputError(
            f"{path}: the source has no locking torque to fit: |T_bias| < "
            f"{MIN_LOCKING_TORQUE:g} Nm at all {cloud.n} points"
            f"{f' (its differential is {diff!r})' if diff else ''}; fit the result of an "
            "active or optimal differential (gg --diff configs/diffs/active.yaml, or lap "
            "--method transient --diff optimal)")
    check_points(cloud, str(path), min_points)
    return cloud


def _need(group: dict[str, results.Var], names: tuple[str, ...], path: Path, what: str) -> None:
    missing = [n for n in names if n not in group]
    if missing:
        raise InputError(f"{path}: {what} lacks {', '.join(missing)}")


def _from_gg(rf: results.ResultFile, path: Path) -> Cloud:
    pts = rf.groups.get("points", {})
    env = rf.groups.get("envelope", {})
    _need(pts, ("T_in", "T_bias", "omega"), path, "the gg file's group 'points'")
    _need(env, ("converged",), path, "the gg file's group 'envelope'")
    root = rf.groups.get("/", {})
    if "speeds" in root:
        speeds = _array(root, "speeds", "", path, (None,))
    elif "speeds" in pts:
        speeds = _array(pts, "speeds", "points", path, (None,))
    else:
        raise InputError(f"{path}: the gg file lacks the dataset speeds (at the root or in "
                         "group 'points')")
    T_in = _array(pts, "T_in", "points", path, (speeds.size, None))
    shape = T_in.shape
    T_lock = np.abs(_array(pts, "T_bias", "points", path, shape))
    omega = _array(pts, "omega", "points", path, (*shape, 4))
    conv = _array(env, "converged", "envelope", path, shape).astype(bool)
    if conv.size == 0 or (~conv).mean() > MAX_FAILED_FRACTION:
        raise InputError(
            f"{path}: the source run did not converge ({int((~conv).sum())} of {conv.size} "
            "envelope points failed); re-run 'lsd-ocp gg' before fitting")
    car = _car_section("gg", _config(rf.attrs, path), path)
    i, j = (2, 3) if _layout(car, path) == "rwd" else (0, 1)
    with np.errstate(invalid="ignore"):  # inf - inf: dropped below
        dw = omega[..., i] - omega[..., j]
    sp = np.broadcast_to(speeds[:, None], T_in.shape)
    b = np.broadcast_to(np.arange(speeds.size)[:, None], T_in.shape)
    # every array a point's fit uses must be finite there (a NaN slip speed broke the fit)
    ok = conv & np.isfinite(T_in) & np.isfinite(T_lock) & np.isfinite(dw) & np.isfinite(sp)
    return Cloud(T_in[ok], T_lock[ok], dw[ok], sp[ok].astype(float), b[ok].astype(int), speeds,
                 "gg", dict(rf.attrs), int((~ok).sum()), path,
                 dict(rf.group_attrs.get("envelope", {})))


def _torque_split(car: dict[str, Any], path: Path) -> tuple[float, float]:
    """(k_drive, k_brake), the rear shares of gamma_t on drive and braking (Sec 7.1.1).

    The same values as the transient model (``models/transient.py``); a stored vehicle that
    does not load is an error (a guessed split would give wrong input torques).
    """
    from lsd_ocp.config.car import CarConfig

    try:
        cfg = CarConfig.model_validate(car)
    except ValidationError as exc:
        raise InputError(
            f"{path}: the stored vehicle config (root attribute config_yaml, key 'vehicle') "
            f"does not load, so the driven-axle input torque is unknown: "
            f"{first_error(exc)}") from None
    lim = cfg.limits
    k_brake = (lim.brake_split_rear if lim.brake_split_rear is not None
               else 1.0 - cfg.brakes.front_bias)
    return float(lim.drive_split_rear), float(k_brake)


def _from_lap(rf: results.ResultFile, path: Path) -> Cloud:
    from lsd_ocp.models.transient import driven_axle_torque

    lap = rf.groups.get("lap", {})
    attrs = rf.group_attrs.get("lap", {})
    if "T_bias" not in lap:
        raise InputError(
            f"{path}: this lap result has no differential history (a QSS lap?); fit the result "
            "of 'lsd-ocp lap --method transient --diff optimal'")
    _need(lap, ("gamma_t", "dw", "speed"), path, "the lap file's group 'lap'")
    if not bool(attrs.get("converged", False)):
        raise InputError(
            f"{path}: the source run did not converge (IPOPT: "
            f"{attrs.get('ipopt_status', 'unknown')}); re-run the lap before fitting")
    car = _car_section("lap", _config(rf.attrs, path), path)
    k_drive, k_brake = _torque_split(car, path)
    gamma = _array(lap, "gamma_t", "lap", path, (None,))
    n = gamma.size
    # the driven axle's share, exactly as the passive OCP mode feeds the diff (ocp/problem.py)
    T_in = np.asarray(driven_axle_torque(gamma, k_drive, k_brake, _layout(car, path)),
                      float).ravel()
    T_lock = np.abs(_array(lap, "T_bias", "lap", path, (n,)))
    dw = _array(lap, "dw", "lap", path, (n,))
    speed = _array(lap, "speed", "lap", path, (n,))
    if not T_in.size == T_lock.size == dw.size == speed.size:
        raise InputError(f"{path}: the lap group's gamma_t, T_bias, dw and speed differ in "
                         "length")
    ok = np.isfinite(T_in) & np.isfinite(T_lock) & np.isfinite(dw) & np.isfinite(speed)
    n_bad = int((~ok).sum())
    start = np.zeros(T_in.shape, bool)
    if not bool(attrs.get("closed", True)) and start.size:
        start[0] = True  # free initial state (Eq 7.31): not produced by the dynamics
    keep = ok & ~start
    mean_speed = float(speed[keep].mean()) if keep.any() else math.nan
    return Cloud(T_in[keep], T_lock[keep], dw[keep], speed[keep], np.zeros(int(keep.sum()), int),
                 np.array([mean_speed]), "lap", dict(rf.attrs), n_bad, path,
                 dict(attrs), int((start & ok).sum()))
