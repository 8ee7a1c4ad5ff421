"""Wall time of the passive plate-LSD fit (target <= 2 s).

Run: ``python benchmarks/fit.py`` (prints figures; no assertions).  The cloud is 2 x 240
synthetic points (a GG map of 5 speeds x 73 points has 365).
"""

from __future__ import annotations

import math
import time

import numpy as np

from lsd_ocp.fit.plate_fit import fit_plate, predict
from lsd_ocp.models.plate import ClutchFriction, PlateParams


def main() -> None:
    for model in ("speed", "speed_load"):
        truth = PlateParams(math.radians(36.0), math.radians(30.0), 16, preload_torque=50.0,
                            negative_preload_drive=250.0, negative_preload_coast=-100.0,
                            friction=ClutchFriction(model=model))
        rng = np.random.default_rng(0)
        T = np.r_[rng.uniform(-1700.0, -5.0, 240), rng.uniform(5.0, 3000.0, 240)]
        dw = rng.uniform(0.2, 20.0, T.size)
        y = predict(truth, T, dw) + rng.normal(0.0, 10.0, T.size)
        fit_plate(T[:20], y[:20], dw[:20], base=truth)  # build the CasADi Functions once
        t0 = time.perf_counter()
        fit = fit_plate(T, y, dw, base=truth)
        wall = time.perf_counter() - t0
        print(f"fit ({model} friction, {T.size} points, 7 face counts): {wall:.2f} s "
              f"(target <= 2 s); RMSE {fit.rmse:.1f} Nm, z_f {fit.friction_faces}")


if __name__ == "__main__":
    main()
