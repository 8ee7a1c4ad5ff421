"""Wall time of two sweeps: the 9 x 9 drive x coast ramp sweep of QSS lap times on Brands
Hatch (``configs/sweeps/ramp_9x9.yaml``, thesis Figs 5.6-5.8) with 1 and with 2 workers, run
by the study API (:func:`lsd_ocp.api.sweep.sweep`: the points and their resumable file, without
the CLI's PNGs); and a 5-point drive-ramp sweep of transient laps on the 90-degree bend
(passive plate differential, coarse mesh) in one process, which builds and compiles the
OCP once and then only re-solves (issue 17 item 1: the ramp angle is a named NLP parameter).

Run: ``python benchmarks/sweep.py [--what qss transient] [--workers 1 2] [--out DIR]``
(prints figures; no assertions).  Each QSS run writes a fresh result file in a temporary
directory, so nothing is skipped; the machine load (1-minute load average) is printed before
and after each run.  Targets: QSS sweep <= 5 minutes on 2 cores (issue 7); transient sweep:
the points after the first cost a re-solve, no build or compile (issue 17).  The first
point's compile may come from the on-disk object cache of :mod:`lsd_ocp.ocp._jitcc`; set
``LSD_OCP_JIT_CACHE=off`` to time a real compile.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from _util import ROOT, peak_rss_mib

from lsd_ocp.api.sweep import sweep

#: Drive ramp angles [deg] of the transient sweep (the plate LSD of Table 3.1 has 30 deg).
RAMPS = (30.0, 37.5, 45.0, 52.5, 60.0)
#: The transient sweep's coarse mesh: 4 m, no mesh sequence.
COARSE = {"step": 4.0, "mesh_sequence": []}


def transient_ramp_sweep(diff: Path, ramps: tuple[float, ...] = RAMPS) -> None:
    """The drive-ramp sweep of transient laps on the bend, one process, printed point by
    point: wall time, the lap's build and IPOPT times, and whether a model was built."""
    from lsd_ocp.api.car import Car
    from lsd_ocp.api.lap import min_time_lap
    from lsd_ocp.cache import CACHE

    bend = ROOT / "tracks" / "bend_90.yaml"
    car = Car.load(ROOT / "configs" / "rwd_touring_car.yaml", diff=diff)
    print(f"transient drive-ramp sweep on the bend ({diff.name}, passive, 4 m mesh): "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    CACHE.clear()
    walls = []
    for k, ramp in enumerate(ramps):
        point = car.with_values({"differential.ramp_angle_drive_deg": ramp})
        built0 = CACHE.stats()["ocp_model"].misses
        t0 = time.perf_counter()
        lap = min_time_lap(bend, car=point, settings=COARSE, check=False)
        wall = time.perf_counter() - t0
        walls.append(wall)
        built = CACHE.stats()["ocp_model"].misses - built0
        what = "build + compile + solve" if k == 0 else "re-solve"
        # the lap's build / solve times and iterations include its locked warm start's, also
        # when that solution is reused from the process: the passive stage's own are printed
        attrs = lap.result.attrs
        print(f"  {ramp:5.1f} deg: {lap.lap_time:.6f} s lap ({lap.ipopt_status}), "
              f"{wall:6.2f} s wall ({what}; passive stage {attrs['stage_iterations']} "
              f"iterations, solver build {attrs['solver_build_time']:.2f} s), "
              f"{built} model(s) built")
    rest = walls[1:]
    print(f"  first point {walls[0]:.2f} s; after it {sum(rest) / max(len(rest), 1):.2f} s "
          f"per point (min {min(rest, default=0.0):.2f}, max {max(rest, default=0.0):.2f}); "
          f"load average {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--what", nargs="+", choices=("qss", "transient"),
                    default=["qss", "transient"])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", type=Path, default=None, help="keep the result files here")
    ap.add_argument("--sweep", type=Path, default=ROOT / "configs" / "sweeps" / "ramp_9x9.yaml")
    ap.add_argument("--diff", type=Path, default=ROOT / "configs" / "diffs" / "plate.yaml",
                    help="plate differential of the transient sweep")
    args = ap.parse_args()
    if "transient" in args.what:
        transient_ramp_sweep(args.diff)
    if "qss" in args.what:
        qss_sweep(args)


def qss_sweep(args: argparse.Namespace) -> None:
    """The QSS 9 x 9 ramp sweep with each worker count of ``args.workers``."""
    print(f"{args.sweep.name}: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = args.out or Path(tmp)
        for n in args.workers:
            load0 = os.getloadavg()[0]
            t0 = time.perf_counter()
            res = sweep(args.sweep, workers=n, output=out_dir / f"ramp_9x9_w{n}.h5")
            wall = time.perf_counter() - t0
            times[n] = wall
            stats = res.stats
            per = [r.wall_time for r in res.records if r is not None]
            print(f"  {n} worker(s): {wall:7.1f} s wall ({stats['done']} done, "
                  f"{stats['failed']} failed); {sum(per) / max(len(per), 1):.2f} s per point on "
                  f"its worker; load average {load0:.2f} -> {os.getloadavg()[0]:.2f}")
            b = res.best()
            if b is not None:
                print(f"    optimum {b['objective']:.3f} s at "
                      + ", ".join(f"{k.split('.')[-1]} = {v}" for k, v in b["labels"].items()))
    if 1 in times:
        for n, t in times.items():
            if n != 1:
                print(f"  speed-up with {n} workers: {times[1] / t:.2f}x")
    print(f"  peak RSS of this process {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
