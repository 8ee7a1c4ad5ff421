"""Wall time of a QSS lap of Brands Hatch at 1 m, with and without building the GG-V map.

Run: ``python benchmarks/qss_lap.py`` (prints figures; no assertions).
"""

from __future__ import annotations

import time

from _util import ROOT, peak_rss_mib

from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.jobs.common import build_models
from lsd_ocp.jobs.lap import default_map_speeds
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.lap import qss_lap


def main() -> None:
    cfg, _ = load_lap_config(ROOT / "tracks" / "brands_hatch.yaml")
    t0 = time.perf_counter()
    track = cfg.source.build(cfg.name)
    t_track = time.perf_counter() - t0
    car = cfg.vehicle
    speeds = cfg.qss.speeds or default_map_speeds(car)
    t0 = time.perf_counter()
    vm, tyre = build_models(car)
    solver = GGSolver(vm, tyre, car.gg.model_copy(update={"points": cfg.qss.points}))
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    ggv = solver.compute(speeds, lam=cfg.friction)
    t_map = time.perf_counter() - t0
    gmap = ggv.ggv_map()
    s, kappa = track.s[:-1], track.kappa[:-1]
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        lap = qss_lap(gmap, s, kappa, closed=True)
        best = min(best, time.perf_counter() - t0)
    print(f"Brands Hatch, {len(s)} points at {track.ds:g} m, diff {car.differential.type}")
    print(f"  track build {t_track:.3f} s; models + solver build {t_build:.2f} s")
    print(f"  GG-V map {len(speeds)} speeds x {cfg.qss.points} points: {t_map:.2f} s "
          f"({ggv.n_failed} unconverged)")
    print(f"  speed profile (map exists): {best:.3f} s (best of 5); lap time {lap.lap_time:.3f} s")
    total = t_build + t_map + best
    print(f"  total with the map: {total:.2f} s; peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
