"""Wall time of the default GG-V map (5 speeds x 73 points) and IPOPT iterations per point.

Run: ``python benchmarks/gg.py [--method ipopt|sqpmethod]`` (prints figures; no assertions).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _util import ROOT, peak_rss_mib

from lsd_ocp.api.car import Car
from lsd_ocp.qss.pipeline import gg_solver, ggv_map


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", default="ipopt", choices=["ipopt", "sqpmethod"])
    ap.add_argument("--diff", default=None, help="differential YAML (default: the car's)")
    args = ap.parse_args()
    car = Car.load(ROOT / "configs" / "rwd_touring_car.yaml", diff=args.diff).config
    settings = car.gg.model_copy(
        update={"solver": car.gg.solver.model_copy(update={"method": args.method})}
    )
    t0 = time.perf_counter()
    solver = gg_solver(car, settings=settings)  # models + solver, kept for the map below
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = ggv_map(car, settings=settings)
    t_solve = time.perf_counter() - t0
    its = np.concatenate([e.iterations for e in res.envelopes])
    times = np.concatenate([e.solve_time for e in res.envelopes])
    n = its.size
    print(
        f"GG-V map: {len(settings.speeds)} speeds x {settings.points} points = {n} NLPs "
        f"({solver.problem.n_z} variables, {solver.problem.n_g} constraints each), "
        f"method {args.method}, diff {car.differential.type}"
    )
    print(
        f"  build {t_build:.2f} s, solve {t_solve:.2f} s wall, {1e3 * t_solve / n:.2f} ms per point"
    )
    print(
        f"  iterations per point: mean {its.mean():.1f}, median {np.median(its):.0f}, "
        f"max {its.max()}; solver time per point median {1e3 * np.median(times):.2f} ms"
    )
    print(f"  converged {n - res.n_failed}/{n}; peak RSS {peak_rss_mib():.0f} MiB")
    for row in res.summary():
        print(
            f"  U {row['speed']:5.1f}  area {row['area']:7.2f}  ay_peak {row['ay_peak']:6.3f}"
            f"  ax {row['ax_min']:7.3f}..{row['ax_max']:6.3f}"
        )


if __name__ == "__main__":
    main()
