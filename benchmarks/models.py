"""Build time and cost per call of the vehicle dynamics Function and of its Jacobian.

Run: ``python benchmarks/models.py`` (prints a table; no assertions).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from _util import ROOT, peak_rss_mib, timeit

from lsd_ocp.config import load_car
from lsd_ocp.models.differential import build_differential
from lsd_ocp.models.transient import build_transient_vehicle
from lsd_ocp.models.tyre import build_tyre_function
from lsd_ocp.models.vehicle import build_vehicle


def main() -> None:
    car = load_car(ROOT / "configs" / "rwd_touring_car.yaml")
    rows = []
    t0 = time.perf_counter()
    tyre = build_tyre_function(car.tyre)
    t_tyre = time.perf_counter() - t0
    for dynamic in (False, True):
        t0 = time.perf_counter()
        diff = build_differential(car.differential, dynamic=dynamic)
        vm = build_vehicle(car, tyre, diff)
        t_build = time.perf_counter() - t0
        f = vm.function
        x = ca.MX.sym("x", f.size1_in(0))
        u = ca.MX.sym("u", f.size1_in(1))
        a = ca.MX.sym("a", 2)
        p = ca.MX.sym("p", 1)
        xdot = f(x, u, a, p)[0]
        t0 = time.perf_counter()
        jx = ca.jacobian(xdot, ca.vertcat(x, u))
        jac = ca.Function("vehicle_jac", [x, u, a, p], [jx]).expand()
        t_jac = time.perf_counter() - t0
        x0 = np.r_[30.0, 0.5, 0.3, [100.0] * 4, np.asarray(diff.x0, dtype=float)]
        u0 = np.r_[0.02, 0.3, 0.0, np.zeros(f.size1_in(1) - 3)]
        args = (x0, u0, np.array([1.0, 9.0]), np.array([1.0]))
        rows.append(
            (
                f"vehicle (diff {'dynamic' if dynamic else 'static'})",
                vm.n_x,
                vm.n_u,
                t_build,
                timeit(lambda f=f, a=args: f(*a)),
                t_jac,
                timeit(lambda j=jac, a=args: j(*a)),
            )
        )
    t0 = time.perf_counter()
    tv = build_transient_vehicle(car, tyre)
    t_tv = time.perf_counter() - t0
    g = tv.function
    xt = np.r_[30.0, 0.5, 0.3, [100.0] * 4, [2900.0] * 4, 0.0, 0.5, 0.02]
    ut = np.r_[0.02, 1000.0, 100.0]
    targs = (xt, ut, 0.01, np.array([1.0]))
    xs = ca.SX.sym("x", g.size1_in(0))
    us = ca.SX.sym("u", g.size1_in(1))
    t0 = time.perf_counter()
    xdot_t = g(xs, us, 0.01, 1.0)[0]
    tj = ca.Function("ch7_jac", [xs, us], [ca.jacobian(xdot_t, ca.vertcat(xs, us))])
    t_tj = time.perf_counter() - t0
    rows.append(
        (
            "transient ch7",
            g.size1_in(0),
            g.size1_in(1),
            t_tv,
            timeit(lambda: g(*targs)),
            t_tj,
            timeit(lambda: tj(xt, ut)),
        )
    )
    print(f"tyre Function build: {t_tyre * 1e3:.1f} ms")
    print(
        f"{'model':32s} {'nx':>3s} {'nu':>3s} {'build ms':>9s} {'call us':>8s} "
        f"{'jac build ms':>12s} {'jac call us':>11s}"
    )
    for name, nx, nu, tb, tc, tjb, tjc in rows:
        print(
            f"{name:32s} {nx:3d} {nu:3d} {tb * 1e3:9.1f} {tc * 1e6:8.1f} {tjb * 1e3:12.1f} "
            f"{tjc * 1e6:11.1f}"
        )
    # Per-point cost without Python call overhead: the Function mapped over 1000 points.
    n = 1000
    fm = f.map(n)
    X = np.tile(x0[:, None], (1, n))
    U = np.tile(u0[:, None], (1, n))
    A = np.tile(np.array([[1.0], [9.0]]), (1, n))
    P = np.ones((1, n))
    t_map = timeit(lambda: fm(X, U, A, P), repeat=3, number=10)
    jm = jac.map(n)
    t_jmap = timeit(lambda: jm(X, U, A, P), repeat=3, number=10)
    print(f"inside map({n}): {t_map / n * 1e6:.2f} us per point (function), "
          f"{t_jmap / n * 1e6:.2f} us per point (Jacobian)")
    print(f"peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
