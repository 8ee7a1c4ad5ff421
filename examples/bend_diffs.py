"""The 90-degree bend (thesis Sec 7.2.1) with an open, a locked and the optimal differential.

Solves the transient minimum-time lap of ``tracks/bend_90.yaml`` three times (thesis Ch. 7),
prints the three lap times (the pattern of Table 7.2: open slowest, optimal fastest) and plots
the laps together: speed traces (``bend_diffs_traces.png``), racing lines and wear.

Run:  python examples/bend_diffs.py [--out DIR] [--quick]   (--quick: a 3 m mesh)
"""

import argparse
from pathlib import Path

from lsd_ocp import Track, min_time_lap, plot_laps

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("results/examples"))
parser.add_argument("--quick", action="store_true", help="coarser mesh (3 m instead of 0.5 m)")
args = parser.parse_args()

track = Track.load(ROOT / "tracks" / "bend_90.yaml")
settings = {"step": 3.0} if args.quick else None  # None: the track file's transient settings
laps = [min_time_lap(track, diff=d, settings=settings) for d in ("open", "locked", "optimal")]
for lap in laps:
    print(f"{lap.mode:>8}: lap time {lap.lap_time:.6f} s "
          f"({lap.stats['iterations']} IPOPT iterations, mesh {lap.stats['mesh_step']:.2f} m)")

args.out.mkdir(parents=True, exist_ok=True)
for name, fig in plot_laps(laps).items():  # "map", "traces", "wear"
    fig.savefig(args.out / f"bend_diffs_{name}.png", dpi=120, bbox_inches="tight")
    print(f"wrote {args.out / f'bend_diffs_{name}.png'}")
