"""Wall time of a QSS lap of Brands Hatch at 1 m, with and without building the GG-V map.

Run: ``python benchmarks/qss_lap.py`` (prints figures; no assertions).
"""

from __future__ import annotations

import time

from _util import ROOT, peak_rss_mib

from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.qss.pipeline import gg_solver, ggv_map, lap_on_track, map_speeds


def main() -> None:
    cfg, _ = load_lap_config(ROOT / "tracks" / "brands_hatch.yaml")
    t0 = time.perf_counter()
    track = cfg.source.build(cfg.name)
    t_track = time.perf_counter() - t0
    car = cfg.vehicle
    speeds = cfg.qss.speeds or map_speeds(car)
    t0 = time.perf_counter()
    gg_solver(car, points=cfg.qss.points)  # models + solver, kept for the map below
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    ggv = ggv_map(car, friction=cfg.friction, speeds=speeds, points=cfg.qss.points)
    t_map = time.perf_counter() - t0
    gmap = ggv.ggv_map()
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        lap = lap_on_track(gmap, track.s, track.kappa, closed=True)
        best = min(best, time.perf_counter() - t0)
    print(f"Brands Hatch, {lap.s.size} points at {track.ds:g} m, diff {car.differential.type}")
    print(f"  track build {t_track:.3f} s; models + solver build {t_build:.2f} s")
    print(f"  GG-V map {len(speeds)} speeds x {cfg.qss.points} points: {t_map:.2f} s "
          f"({ggv.n_failed} unconverged)")
    print(f"  speed profile (map exists): {best:.3f} s (best of 5); lap time {lap.lap_time:.3f} s")
    total = t_build + t_map + best
    print(f"  total with the map: {total:.2f} s; peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
