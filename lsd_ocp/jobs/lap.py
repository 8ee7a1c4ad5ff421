"""``lsd-ocp lap``: lap times on a track file (QSS method of thesis Sec 5.3).

The track file is loaded and its geometry built by :mod:`lsd_ocp.config.track_file`.

Where the QSS lap's speed leaves the GG-V map's speed range (slow hairpins below the lowest
map speed, typically), the nearest envelope is used and the job warns (``LapJob.warnings``);
the map is not extended, so a lap's result depends only on the speeds the file asks for.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import plots, results
from lsd_ocp.config.track_file import build_lap_track, load_lap_config
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import LoadedCar, check_outputs, default_output
from lsd_ocp.jobs.gg import to_result_file
from lsd_ocp.qss.gg import GGResult
from lsd_ocp.qss.lap import QSSLap
from lsd_ocp.qss.pipeline import ggv_map, lap_on_track, map_speeds


@dataclass
class LapJob:
    """What one ``lap`` run produced."""

    name: str
    lap: QSSLap
    ggv: GGResult
    track: Any
    files: list[Path] = field(default_factory=list)
    map_time: float = 0.0
    lap_time_wall: float = 0.0
    warnings: list[str] = field(default_factory=list)


def run_qss(
    path: str | Path, *, diff=None, friction=None, output: Path | None = None, progress_factory=None
) -> LapJob:
    """GG-V map of the track file's car, then the QSS lap along the track's line."""
    if diff is not None and str(diff) == "optimal":
        raise InputError(
            "--diff optimal needs --method transient; the QSS optimum is the "
            "active differential (--diff configs/diffs/active.yaml)"
        )
    cfg, text = load_lap_config(path, diff=diff, friction=friction, method="qss")
    out = Path(output) if output is not None else default_output(cfg.name, "_qss.h5", "track")
    check_outputs(out, [out.with_name(out.stem + "_speed.png"),
                        out.with_name(out.stem + "_map.png")], inputs=[path, diff])
    track = build_lap_track(path, cfg)
    car = cfg.vehicle
    speeds = cfg.qss.speeds if cfg.qss.speeds is not None else map_speeds(car)
    bar = progress_factory(len(speeds) * cfg.qss.points, cfg.name) if progress_factory else None
    t0 = time.perf_counter()
    ggv = ggv_map(car, friction=cfg.friction, speeds=speeds, points=cfg.qss.points,
                  progress=bar.update if bar is not None else None)
    if bar is not None:
        bar.close()
    map_time = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        lap = lap_on_track(ggv, track.s, track.kappa, closed=track.closed,
                           start_speed=cfg.qss.start_speed)
    except ValueError as exc:
        raise InputError(f"{path}: {exc}") from None
    lap_wall = time.perf_counter() - t1
    job = LapJob(
        name=cfg.name, lap=lap, ggv=ggv, track=track, map_time=map_time, lap_time_wall=lap_wall
    )
    if lap.outside_map:
        job.warnings.append(outside_map_warning(lap, ggv.speeds))
    job.files.append(results.write(out, _result_file(job, cfg, text, path)))
    job.files.extend(
        plots.qss_lap(
            lap,
            track,
            out.with_name(out.stem + "_speed.png"),
            out.with_name(out.stem + "_map.png"),
            title=cfg.name,
        )
    )
    return job


def outside_map_warning(lap: QSSLap, map_speeds: Any) -> str:
    """One line: how many points of the lap lie outside the map's speed range, and where."""
    lo, hi = float(np.min(map_speeds)), float(np.max(map_speeds))
    below = int(np.sum(lap.U < lo - 1e-9))
    above = int(np.sum(lap.U > hi + 1e-9))
    parts = ([f"{below} below {lo:g} m/s (down to {float(lap.U.min()):.1f})"] if below else [])
    parts += [f"{above} above {hi:g} m/s (up to {float(lap.U.max()):.1f})"] if above else []
    return (f"{lap.outside_map} of {lap.U.size} points of the lap lie outside the GG-V map's "
            f"speed range {lo:g}-{hi:g} m/s ({', '.join(parts)}); the nearest envelope is used "
            "there: widen qss.speeds to cover them")


def _result_file(job: LapJob, cfg, text: str, path) -> results.ResultFile:
    lap = job.lap
    V = results.Var
    gg_part = to_result_file(job.ggv, LoadedCar(cfg.vehicle, Path(path), text))
    groups = {
        "lap": {
            "s": V(lap.s, "m", ("s",)),
            "t": V(lap.t, "s", ("s",)),
            "U": V(lap.U, "m/s", ("s",)),
            "ax": V(lap.ax, "m/s^2", ("s",)),
            "ay": V(lap.ay, "m/s^2", ("s",)),
            "kappa": V(lap.kappa, "1/m", ("s",)),
            "U_limit": V(lap.U_limit, "m/s", ("s",), "cornering speed limit"),
        },
        "envelope": gg_part.groups["envelope"],
    }
    return results.ResultFile(
        kind="lap",
        groups=groups,
        group_attrs={
            "lap": {
                "lap_time": lap.lap_time,
                "method": "qss",
                "closed": lap.closed,
                "converged": job.ggv.n_failed == 0,
                "points_outside_map": lap.outside_map,
                "map_wall_time": job.map_time,
                "lap_wall_time": job.lap_time_wall,
                "friction": cfg.friction,
            },
            "envelope": gg_part.group_attrs["envelope"],
        },
        attrs={
            "config_yaml": text,
            "config_file": str(path),
            "name": cfg.name,
            "differential": cfg.vehicle.differential.type,
        },
    )
