"""Wall time of the 9 x 9 drive x coast ramp sweep of QSS lap times on Brands Hatch
(``configs/sweeps/ramp_9x9.yaml``, thesis Figs 5.6-5.8) with 1 and with 2 workers, run by
the study API (:func:`lsd_ocp.api.sweep.sweep`: the points and their resumable file, without
the CLI's PNGs).

Run: ``python benchmarks/sweep.py [--workers 1 2] [--out DIR]`` (prints figures; no
assertions).  Each run writes a fresh result file in a temporary directory, so nothing is
skipped; the machine load (1-minute load average) is printed before and after each run.
Target (issue 7): <= 5 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from _util import ROOT, peak_rss_mib

from lsd_ocp.api.sweep import sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", type=Path, default=None, help="keep the result files here")
    ap.add_argument("--sweep", type=Path, default=ROOT / "configs" / "sweeps" / "ramp_9x9.yaml")
    args = ap.parse_args()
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
