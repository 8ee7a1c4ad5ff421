"""Wall time and point count of one speed's handling maps at 0.2 m/s^2 (thesis Sec 6.3.2):
feasibility grid, exact linearisation, eigenvalues and yaw-rate bandwidths.

Run: ``python benchmarks/grid.py [--speed 20] [--step 0.2] [--diff FILE]`` (prints figures;
no assertions).  Target: <= 20 s on 2 cores for about 5,000 points.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _util import ROOT, peak_rss_mib

from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import handling_settings
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.gg import GGSolver
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.handling import handling_maps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=20.0)
    ap.add_argument("--step", type=float, default=0.2)
    ap.add_argument("--diff", default=None, help="differential YAML (default: the car's)")
    args = ap.parse_args()
    car = Car.load(ROOT / "configs" / "rwd_touring_car.yaml", diff=args.diff).config
    vm, tyre = build_models(car)
    t0 = time.perf_counter()
    gg = GGSolver(vm, tyre, car.gg).compute([args.speed])
    t_gg = time.perf_counter() - t0
    t0 = time.perf_counter()
    fs = FeasibilitySolver(vm, tyre)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    grid = fs.grid(gg.ggv_map(), args.speed, args.step)
    t_grid = time.perf_counter() - t0
    t0 = time.perf_counter()
    maps = handling_maps(fs, grid, handling_settings(car))
    t_lin = time.perf_counter() - t0
    its = grid.iterations[grid.inside]
    n = grid.n_points
    print(f"handling maps at {args.speed:g} m/s, step {args.step:g} m/s^2, diff "
          f"{car.differential.type}: {n} points inside the envelope, {grid.n_feasible} feasible")
    print(f"  envelope {t_gg:.2f} s ({car.gg.points} points); NLP build {t_build:.2f} s")
    print(f"  feasibility grid {t_grid:.2f} s ({1e3 * t_grid / max(n, 1):.2f} ms per point; "
          f"{fs.newton_solves} by Newton, the rest by IPOPT: iterations max {its.max()})")
    print(f"  linearisation + eigenvalues + bandwidths {t_lin:.2f} s")
    print(f"  total (grid + metrics) {t_grid + t_lin:.2f} s; peak RSS {peak_rss_mib():.0f} MiB")
    e = maps.maps["eig_max"]
    b = maps.maps["yaw_bandwidth_norm"]
    print(f"  Re(lambda) {np.nanmin(e):.2f}..{np.nanmax(e):.2f} 1/s; normalised bandwidth "
          f"{np.nanmin(b):.2f}..{np.nanmax(b):.2f} (reference {maps.bandwidth_ref:.3f} Hz); "
          f"bandwidth NaN at {int(np.isnan(b[grid.feasible]).sum())} feasible points")


if __name__ == "__main__":
    main()
