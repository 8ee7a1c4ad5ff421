"""An optimal (active) LSD -> a fitted passive plate LSD -> verified (thesis Sec 5.7.1, 7.3).

As the README's ``lsd-ocp gg configs/rwd_touring_car.yaml --diff configs/diffs/active.yaml``
then ``lsd-ocp fit-passive --verify``, in memory: the GG-V map of the car with the active
(optimal) LSD, a plate LSD fitted to its locking torques, and the map re-run with the fitted,
open and locked differentials.  Prints the fitted setup and the verify table; writes the
fitted differential (``fitted_plate.yaml``) and the fit figure (``fit.png``).

Run:  python examples/fit_and_verify.py [--out DIR] [--quick]   (--quick: 20, 40 m/s, 37 points)
"""

import argparse
from pathlib import Path

from lsd_ocp import Car, fit_passive, ggv

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("results/examples"))
parser.add_argument("--quick", action="store_true", help="two speeds, 37 points per envelope")
args = parser.parse_args()

car = Car.load(ROOT / "configs" / "rwd_touring_car.yaml")
active = car.with_diff(ROOT / "configs" / "diffs" / "active.yaml")
if args.quick:
    active = active.with_values({"gg.points": 37})
optimal = ggv(active, [20.0, 40.0] if args.quick else None)  # None: the car's gg.speeds
fit = fit_passive(optimal, verify=True)
print(fit.report())  # the fit-passive table, then the verify table
print("fitted setup: " + ", ".join(f"{k} {v:.4g}" for k, v in fit.params.items()))
runs = fit.verification["runs"]
print("verify runs converged: " + ", ".join(f"{n} {r['converged']}" for n, r in runs.items()))

args.out.mkdir(parents=True, exist_ok=True)
print(f"wrote {fit.save_yaml(args.out / 'fitted_plate.yaml')}")
print("wrote " + ", ".join(map(str, fit.save_plots(args.out / "fit"))))
passive = car.with_diff(args.out / "fitted_plate.yaml")  # the written file loads as a diff
print(f"the fitted file loads: {passive!r}")
