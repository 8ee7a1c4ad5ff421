"""Wall time of the passive plate-LSD fit (target <= 2 s).

Run: ``python benchmarks/fit.py [RESULT.h5]`` (prints figures; no assertions).  The
synthetic clouds have 2 x 240 points (a GG map of 5 speeds x 73 points has 365); the censored
case marks 60 % of them locked (the share on an active-diff GG map of the shipped car) with
needs of 20-100 % of the true capacity.  With a result file -- a ``gg`` map or a transient
``lap`` (e.g. ``lsd-ocp lap tracks/bend_90.yaml --method transient --diff optimal``) -- the
pooled fit of its cloud is timed as well (the bend at 3 m: 83 points, 0.7 s, docs/fit.md).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from _util import ROOT  # noqa: F401  (puts the repository on sys.path)

from lsd_ocp.config.clutch import ClutchFriction
from lsd_ocp.config.plate_params import PlateParams
from lsd_ocp.fit.plate_fit import fit_plate, predict


def main() -> None:
    for model, locked_share in (("speed", 0.0), ("speed_load", 0.0), ("speed", 0.6)):
        truth = PlateParams(math.radians(36.0), math.radians(30.0), 16, preload_torque=50.0,
                            negative_preload_drive=250.0, negative_preload_coast=-100.0,
                            friction=ClutchFriction(model=model))
        rng = np.random.default_rng(0)
        T = np.r_[rng.uniform(-1700.0, -5.0, 240), rng.uniform(5.0, 3000.0, 240)]
        lk = rng.uniform(size=T.size) < locked_share
        dw = np.where(lk, 0.01, rng.uniform(0.2, 20.0, T.size))
        y = predict(truth, T, dw)
        y = np.where(lk, y * rng.uniform(0.2, 1.0, T.size), y + rng.normal(0.0, 10.0, T.size))
        fit_plate(T[:20], y[:20], dw[:20], base=truth)  # build the CasADi Functions once
        t0 = time.perf_counter()
        fit = fit_plate(T, y, dw, base=truth)
        wall = time.perf_counter() - t0
        print(f"fit ({model} friction, {T.size} points, {fit.n_locked} locked, 7 face counts): "
              f"{wall:.2f} s (target <= 2 s); RMSE {fit.rmse:.1f} Nm, z_f {fit.friction_faces}")
    if len(sys.argv) > 1:
        from lsd_ocp.api.fit import _base_config
        from lsd_ocp.config.differential import PlateConfig
        from lsd_ocp.fit.extract import extract_cloud

        cloud = extract_cloud(sys.argv[1])
        base = PlateConfig.model_validate(_base_config(cloud)).params()
        fit_plate(cloud.T_in[:20], cloud.T_lock[:20], cloud.dw[:20], base=base)
        t0 = time.perf_counter()
        fit = fit_plate(cloud.T_in, cloud.T_lock, cloud.dw, locked=cloud.locked, base=base)
        wall = time.perf_counter() - t0
        print(f"fit of {sys.argv[1]} ({cloud.n} points, {fit.n_locked} locked): {wall:.2f} s; "
              f"RMSE {fit.rmse:.1f} Nm, NMSE {fit.nmse:.1f} % (slipping), locked needs met "
              f"{100 * fit.locked_met:.0f} %")


if __name__ == "__main__":
    main()
