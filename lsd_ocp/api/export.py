"""Lap results out to other tools: the channels as CSV (a data tool, pandas) and the racing
line in the TUMFTM raceline layout.

* :func:`lap_channels`: the channels of a QSS lap (:class:`~lsd_ocp.api.lap.QSSLap`, thesis
  Sec 5.3) or a transient lap (:class:`~lsd_ocp.api.lap.Lap`, Ch. 7) by their export names,
  with units, at the result's own samples (``lsd-ocp compare`` aligns the same channels);
* :func:`export_csv`: those channels as plain comma-separated text, a header row of names and
  a second row of units, one row per sample (or per ``step`` metres of distance);
* :func:`export_raceline`: ``s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2`` as the
  TUMFTM global race-trajectory optimisation writes its ``traj_race_cl.csv``.

Both return the text, or write it atomically (:func:`lsd_ocp.results.write_text`) when given a
path.  The layouts are in docs/compare.md.  pandas is not needed to write.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.api.lap import Lap, QSSLap
from lsd_ocp.api.result import Result, load
from lsd_ocp.errors import InputError

__all__ = ["CSV_CHANNELS", "RACELINE_COLUMNS", "Channel", "as_lap", "export_csv",
           "export_raceline", "lap_channels", "raceline"]

#: Wheel order of the per-wheel channels (the ``wheel`` dimension of a lap file: 1..4).
WHEELS = ("FL", "FR", "RL", "RR")

#: The CSV columns in order: export name -> (array of a transient lap file, description).
#: ``T_wheel_<w>`` and ``omega_<w>`` are row ``w`` of ``T_wheel`` and ``omega1..4``.  A QSS
#: lap has ``time`` .. ``a_y`` only (its x, y are the centreline it is driven along).
CSV_CHANNELS: dict[str, tuple[str, str]] = {
    "time": ("t", "time"),
    "distance": ("s", "distance along the centreline"),
    "x": ("x", "racing line, global x"),
    "y": ("y", "racing line, global y"),
    "speed": ("speed", "speed sqrt(U^2 + V^2) (QSS: U)"),
    "a_x": ("ax", "longitudinal acceleration"),
    "a_y": ("ay", "lateral acceleration, + in right-hand turns (SAE)"),
    "steer": ("delta", "road-wheel steer angle"),
    **{f"T_wheel_{w}": ("T_wheel", f"wheel torque, wheel {i + 1} ({w})")
       for i, w in enumerate(WHEELS)},
    **{f"omega_{w}": (f"omega{i + 1}", f"wheel speed, wheel {i + 1} ({w})")
       for i, w in enumerate(WHEELS)},
    "T_lock": ("T_lock", "locking torque (T3 - T4) / 2, Eq 7.3"),
    "N_diff": ("N_diff", "yaw moment of the differential"),
    "lock_state": ("lock_state", "1 where the driven axle is locked"),
    "power": ("power", "engine power"),
}

#: The TUMFTM raceline columns (header of ``traj_race_cl.csv``).
RACELINE_COLUMNS = ("s_m", "x_m", "y_m", "psi_rad", "kappa_radpm", "vx_mps", "ax_mps2")


@dataclass(frozen=True)
class Channel:
    """One exported channel: its samples, units and description."""

    data: np.ndarray
    units: str
    description: str = ""


def as_lap(result: QSSLap | Lap | str | Path, what: str = "export") -> QSSLap | Lap:
    """``result``, or the lap result file it names (:func:`lsd_ocp.load`); InputError (one
    line naming the file and its kind) for a result that is not a lap."""
    if isinstance(result, QSSLap | Lap):
        return result
    if isinstance(result, str | Path):
        res = load(result)
        if isinstance(res, QSSLap | Lap):
            return res
        raise InputError(f"{result}: kind: expected a lap result file (lsd-ocp lap), got kind "
                         f"{res.kind!r}; {what} takes QSS and transient laps")
    kind = result.kind if isinstance(result, Result) else type(result).__name__
    raise InputError(f"{what}: expected a QSSLap, a Lap or a lap result file, got {kind!r}")


def lap_channels(result: QSSLap | Lap | str | Path) -> dict[str, Channel]:
    """The channels of a lap by export name (:data:`CSV_CHANNELS`, in that order) at the
    result's own samples (rows in time order; a closed QSS lap gets its closing point, the
    first one again at ``s = length``, ``t = lap_time``).  A QSS lap has no steer, wheel,
    differential or power channels: they are left out (not filled)."""
    lap = as_lap(result)
    out: dict[str, Channel] = {}
    if isinstance(lap, QSSLap):
        s = np.asarray(lap.s, dtype=float)
        own = {"t": lap.t, "s": s, "speed": lap.U, "ax": lap.ax, "ay": lap.ay}
        L = float(lap.track.geometry.length)
        if lap.closed and s[-1] < L - 1e-9 * max(1.0, L):
            # a closed QSS lap stores one point per sample and times the closing segment in
            # its lap time: close the lap (s = L, t = lap time, the first point's values)
            s = np.r_[s, L]
            own = {"t": np.r_[lap.t, lap.lap_time], "s": s,
                   **{k: np.r_[v, v[0]] for k, v in own.items() if k not in ("t", "s")}}
        units = {"t": "s", "s": "m", "speed": "m/s", "ax": "m/s^2", "ay": "m/s^2",
                 "x": "m", "y": "m"}
        if hasattr(lap, "x") and hasattr(lap, "y"):  # a lap that keeps its own line
            x, y = np.asarray(lap.x, dtype=float), np.asarray(lap.y, dtype=float)
            own["x"], own["y"] = (np.r_[x, x[0]], np.r_[y, y[0]]) if x.size < s.size else (x, y)
        else:
            own["x"], own["y"] = lap.track.geometry.to_xy(s)
        for name, (key, desc) in CSV_CHANNELS.items():
            if key in own:
                out[name] = Channel(np.asarray(own[key], dtype=float), units[key],
                                    "centreline, global " + name if name in ("x", "y") else desc)
        return out
    arr = lap.arrays()
    for name, (key, desc) in CSV_CHANNELS.items():
        var = arr.get(key)
        if var is None:
            continue
        data = np.asarray(var.data)
        if key == "T_wheel":
            data = data[WHEELS.index(name.rsplit("_", 1)[1])]
        out[name] = Channel(data if key == "lock_state" else data.astype(float),
                            str(var.units), desc)
    return out


def _resample(ch: dict[str, Channel], step: float) -> dict[str, Channel]:
    """The channels at every ``step`` metres of distance from the first sample, and at the
    last one: linear in distance, the lock state from the nearest sample."""
    s = ch["distance"].data
    grid = np.arange(s[0], s[-1], step)
    if s[-1] - grid[-1] > 1e-9 * max(1.0, abs(s[-1])):
        grid = np.r_[grid, s[-1]]
    out = {}
    for name, c in ch.items():
        if name == "lock_state":
            idx = np.clip(np.searchsorted(s, grid), 1, s.size - 1)
            nearer = np.where(grid - s[idx - 1] <= s[idx] - grid, idx - 1, idx)
            out[name] = Channel(c.data[nearer], c.units, c.description)
        else:
            out[name] = Channel(np.interp(grid, s, c.data), c.units, c.description)
    return out


def _check_step(step: Any, length: float) -> float:
    try:
        h = float(step)
    except (TypeError, ValueError):
        raise InputError(f"step: expected a distance step in metres, got {step!r}") from None
    if not np.isfinite(h) or not 0.0 < h <= length:
        raise InputError(f"step: expected a distance step in metres > 0 and at most the lap's "
                         f"{length:.6g} m, got {step!r}")
    return h


def _cell(v: Any) -> str:
    if isinstance(v, np.integer | int):
        return str(int(v))
    return format(float(v), ".10g")


def _write_or_text(text: str, path: str | Path | None) -> str | Path:
    if path is None:
        return text
    results.write_text(path, text)
    return Path(path)


def export_csv(result: QSSLap | Lap | str | Path, path: str | Path | None = None, *,
               step: float | None = None) -> str | Path:
    """A lap's channels as CSV: names in the first row, units in the second, then one row per
    sample of the result (default) or per ``step`` metres of distance (interpolated linearly;
    the last row is the end of the lap; the lock state is the nearest sample's).

    Plain comma-separated values, no index column, ``.`` decimals, numbers with 10
    significant digits: ``pandas.read_csv(f, header=[0, 1])`` gives (name, units) columns,
    and a data tool's CSV import reads the first row as channel names (give it the units row
    as units, or skip it).  Columns: :data:`CSV_CHANNELS` (docs/compare.md); a QSS lap has
    ``time, distance, x, y, speed, a_x, a_y`` only.

    Returns the text when ``path`` is None, else writes it atomically and returns the path.
    """
    ch = lap_channels(result)
    if step is not None:
        s = ch["distance"].data
        ch = _resample(ch, _check_step(step, float(s[-1] - s[0])))
    names = list(ch)
    lines = [",".join(names), ",".join(ch[n].units for n in names)]
    cols = [ch[n].data for n in names]
    lines += [",".join(_cell(c[i]) for c in cols) for i in range(cols[0].size)]
    return _write_or_text("\n".join(lines) + "\n", path)


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi) (TUMFTM's normalize_psi interval)."""
    w = (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi
    return np.where(w >= np.pi, w - 2.0 * np.pi, w)  # the modulo may round up to +pi


def _heading_curvature(x: np.ndarray, y: np.ndarray, closed: bool
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arclength, heading (0 north, + anticlockwise) and curvature (+ left) of the polyline
    ``x, y`` by central differences (periodic when ``closed``: the last point repeats the
    first); returns ``(s, psi, kappa)``."""
    seg = np.hypot(np.diff(x), np.diff(y))
    s = np.r_[0.0, np.cumsum(seg)]
    if closed:
        px, py, ps = x[:-1], y[:-1], s[:-1]
        L = s[-1]
        xp, yp = np.roll(px, -1), np.roll(py, -1)
        xm, ym = np.roll(px, 1), np.roll(py, 1)
        psi = _wrap(np.arctan2(yp - ym, xp - xm) - np.pi / 2)
        sp = np.r_[ps[1:], L]
        sm = np.r_[ps[-1] - L, ps[:-1]]
        kappa = _wrap(np.roll(psi, -1) - np.roll(psi, 1)) / (sp - sm)
        return s, np.r_[psi, psi[0]], np.r_[kappa, kappa[0]]
    tx = np.r_[x[1] - x[0], x[2:] - x[:-2], x[-1] - x[-2]]
    ty = np.r_[y[1] - y[0], y[2:] - y[:-2], y[-1] - y[-2]]
    psi = _wrap(np.arctan2(ty, tx) - np.pi / 2)
    dpsi = _wrap(np.r_[psi[1] - psi[0], psi[2:] - psi[:-2], psi[-1] - psi[-2]])
    ds = np.r_[s[1] - s[0], s[2:] - s[:-2], s[-1] - s[-2]]
    return s, psi, dpsi / ds


def raceline(result: QSSLap | Lap | str | Path) -> dict[str, np.ndarray]:
    """The racing line of a lap in the TUMFTM raceline convention, by column
    (:data:`RACELINE_COLUMNS`), one point per sample of the result.

    * ``s_m``: arclength along the line itself [m] (the centreline's for a QSS lap on it);
    * ``x_m``, ``y_m``: the line in the track's global frame [m];
    * ``psi_rad``: heading, 0 = north (+y), positive anticlockwise, in [-pi, pi) (TUMFTM
      trajectory_planning_helpers ``calc_head_curv_num``: ``atan2(dy, dx) - pi/2``);
    * ``kappa_radpm``: curvature d psi / d s [rad/m], positive in left-hand turns (the
      opposite sign of lsd-ocp's SAE kappa);
    * ``vx_mps``: speed [m/s];
    * ``ax_mps2``: ``(vx[i+1]^2 - vx[i]^2) / (2 (s[i+1] - s[i]))``, constant from a point to
      the next (TUMFTM ``calc_ax_profile``); 0 at the end of an open line.

    A QSS lap on the centreline has the track's heading and curvature; one on its racing line
    (``qss.line: min_curvature``) and a transient lap take them from the line ``x, y`` by
    central differences.  On a closed track the
    last point repeats the first at ``s_m`` = the line's length (TUMFTM's ``traj_race_cl``).
    """
    lap = as_lap(result)
    ch = lap_channels(lap)
    x, y, v = ch["x"].data, ch["y"].data, ch["speed"].data
    if isinstance(lap, QSSLap):
        closed = bool(lap.closed)
        geo = lap.track.geometry
        sc = ch["distance"].data
        s = sc - sc[0]
        psi = _wrap(-geo.heading_at(sc) - np.pi / 2)
        kappa = -geo.kappa_at(sc)
        if getattr(lap, "line", "centreline") != "centreline":  # on its own racing line
            s, psi, kappa = _heading_curvature(x, y, closed)
    else:
        closed = bool(lap.result.attrs.get("closed", False))
        s, psi, kappa = _heading_curvature(x, y, closed)
    ax = np.zeros_like(v)
    ax[:-1] = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * np.diff(s))
    if closed:
        ax[-1] = ax[0]
    return dict(zip(RACELINE_COLUMNS, (s, x, y, psi, kappa, v, ax), strict=True))


def export_raceline(result: QSSLap | Lap | str | Path,
                    path: str | Path | None = None) -> str | Path:
    """The racing line of a lap (:func:`raceline`) as the TUMFTM raceline CSV.

    Layout (TUMFTM global_racetrajectory_optimization, ``helper_funcs_glob/src/
    export_traj_race.py``): two ``#`` comment lines (TUMFTM: a UUID and the SHA-1 of the ggv
    file; here the source and the SHA-1 of the track config the lap ran), the header line
    ``# s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2`` and one row per point, values
    separated by ``"; "`` with 7 decimals (``numpy.loadtxt(f, delimiter=";")`` reads it; the
    ``#`` lines are comments).

    Returns the text when ``path`` is None, else writes it atomically and returns the path.
    """
    lap = as_lap(result)
    line = raceline(lap)
    method = "QSS" if isinstance(lap, QSSLap) else f"transient ({lap.mode})"
    digest = hashlib.sha1(lap.config_yaml.encode()).hexdigest()
    head = [f"# lsd-ocp raceline: {lap.name}, {method} lap, {lap.lap_time:.3f} s",
            f"# {digest}",
            "# " + "; ".join(RACELINE_COLUMNS)]
    rows = np.column_stack([line[c] for c in RACELINE_COLUMNS])
    body = ["; ".join(f"{v:.7f}" for v in row) for row in rows]
    return _write_or_text("\n".join(head + body) + "\n", path)
