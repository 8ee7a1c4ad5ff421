"""GG-V envelope areas against road friction for two differentials (thesis Ch. 5, Sec 7.3.1).

The shipped RWD touring car with its plate LSD and with an open differential
(``car.with_diff("open")``): the area of the GG envelope at 20 and 50 m/s for road friction
scales 0.6-1.2, printed as a table and plotted in one figure (``gg_area_vs_friction.png``).

Run:  python examples/gg_area_vs_friction.py [--out DIR] [--quick]   (--quick: 20 m/s, 37 points)
"""

import argparse
from pathlib import Path

import matplotlib.pyplot as plt

from lsd_ocp import Car, ggv

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("results/examples"))
parser.add_argument("--quick", action="store_true", help="one speed, 37 points per envelope")
args = parser.parse_args()

plate = Car.load(ROOT / "configs" / "rwd_touring_car.yaml")
speeds = [20.0] if args.quick else [20.0, 50.0]
frictions = [0.6, 0.8, 1.0, 1.2]
fig, ax = plt.subplots(figsize=(6, 4))
for label, car in (("plate LSD", plate), ("open", plate.with_diff("open"))):
    if args.quick:
        car = car.with_values({"gg.points": 37})  # sweep-file key paths
    maps = [ggv(car, speeds, friction=f) for f in frictions]
    for U in speeds:
        areas = [m.area(U) for m in maps]  # (m/s^2)^2, the full (mirrored) envelope
        print(f"{label:>9} at {U:g} m/s: areas " + ", ".join(
            f"{f:g}: {a:.1f}" for f, a in zip(frictions, areas, strict=True)))
        ax.plot(frictions, areas, "o-", label=f"{label}, {U:g} m/s")
ax.set(xlabel="road friction scale [1]", ylabel="GG area [(m/s²)²]", title=plate.name)
ax.grid(alpha=0.3)
ax.legend()
args.out.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out / "gg_area_vs_friction.png", dpi=120, bbox_inches="tight")
print(f"wrote {args.out / 'gg_area_vs_friction.png'}")
