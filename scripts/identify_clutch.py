"""Identify the vehicle differential's clutch size from one published result (issue 20).

The unknown: the thesis never gives the clutch of its Chapter 5-7 vehicle differential.  Only
the combination (2/3) mu_p z_f K / R_rr enters the ramp locking gradient (Eq 3.43), and the
friction mu_p is measured (Table 3.2, 0.08-0.12), so the parameter identified here is the
clutch size: both radii of the rig clutch (70.0 / 89.4 mm, backed out of Table 3.5) scaled by
one factor ``s`` at the rig's ramp contact radius R_rr = 44.49 mm (Table 3.7).  ``s`` scales
nabla_r (Eq 3.43) and nothing else: preloads are given in Nm.

The target (the ONLY thesis result used): Fig 5.9 / Sec 5.4.1, the GG envelope at 20 m/s with
16 friction faces, 80 Nm positive preload and 0 Nm negative preload grows in its braking region
as the coast ramp falls, from open-like at 70 deg to locked-like at 30 deg.  Quantified (issue
20): with the braking-region area A_brake (the part of the mirrored GG envelope with ax < 0,
:func:`braking_area`) and the recovered fraction

    r(setup) = (A_brake(setup) - A_brake(open)) / (A_brake(locked) - A_brake(open)),

coast 70 deg must have r <= 0.20 and coast 30 deg r >= 0.80.  The drive ramp is not part of the
target; it is held at 45 deg (the middle of the Figs 5.6-5.7 range).

Solution rule (fixed before any validation was run): scan ``s`` on a log grid, take the
admissible interval {s: both bands hold} with its ends bisected, and fit its midpoint (maximum
margin for a monotone criterion).  If the interval is empty (it is, for the shipped car: the
80 Nm preload alone recovers about 40 % at coast 70 deg, whatever the clutch), the 70 deg band
is replaced by the lowest recovery reachable, r70(s_min) + ``TIE`` (s_min = ``GRID[0]``, just
above the scale at which nabla_r(70 deg) falls to nabla_pp and the config is rejected), and the
fit is the largest ``s`` meeting it with r(30) >= 0.80, bisected: the least departure from the
rig clutch that keeps coast 70 deg as open as any clutch can make it.

Run:  python scripts/identify_clutch.py [--points 25]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from lsd_ocp.config.car import CarConfig  # noqa: E402
from lsd_ocp.config.loader import load_data, validate  # noqa: E402
from lsd_ocp.models.build import build_models  # noqa: E402
from lsd_ocp.qss.gg import GGSolver  # noqa: E402

CAR = ROOT / "configs" / "rwd_touring_car.yaml"
#: Rig clutch radii (Table 3.5 via Eq 3.49) and ramp contact radius (Table 3.7), mm.
R_C1_RIG, R_C2_RIG, R_RR = 70.0, 89.4, 44.49
SPEED = 20.0  # m/s, Fig 5.9
FACES, PRELOAD, DRIVE_DEG = 16, 80.0, 45.0  # Sec 5.4.1; the drive ramp is not in the target
COAST_OPEN_DEG, COAST_LOCKED_DEG = 70.0, 30.0
BAND_OPEN, BAND_LOCKED = 0.20, 0.80  # issue 20: r(70) <= 0.20, r(30) >= 0.80
GRID = (0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0)
#: Tolerance on the reachable floor of r(70): twice the resolution noise of the recovered
#: fraction (25 against 49 envelope points: 0.422 against 0.431 at s = 0.15).
TIE = 0.02


def plate_diff(scale: float, coast_deg: float, drive_deg: float = DRIVE_DEG) -> dict:
    """The Sec 5.4.1 plate LSD with the clutch radii scaled by ``scale``."""
    return {
        "type": "plate",
        "ramp_angle_drive_deg": drive_deg,
        "ramp_angle_coast_deg": coast_deg,
        "friction_faces": FACES,
        "positive_preload": PRELOAD,
        "negative_preload_drive": 0.0,
        "ramp_contact_radius_mm": R_RR,
        "clutch_inner_radius_mm": R_C1_RIG * scale,
        "clutch_outer_radius_mm": R_C2_RIG * scale,
    }


def effective_radius_ratio(scale: float) -> float:
    """kappa = (2/3) K / R_rr, the clutch's effective friction radius over R_rr [1]."""
    r1, r2 = R_C1_RIG * scale, R_C2_RIG * scale
    k = (r1 * r1 + r1 * r2 + r2 * r2) / (r1 + r2)
    return 2.0 / 3.0 * k / R_RR


def braking_area(ax: np.ndarray, ay: np.ndarray) -> float:
    """Area of the mirrored GG envelope below ax = 0, (m/s^2)^2.

    The half envelope (ay >= 0, traction to braking) and its mirror image form a polygon; it is
    clipped by the half plane ax <= 0 (one Sutherland-Hodgman pass) and its area taken by the
    shoelace formula.
    """
    ay = np.abs(np.asarray(ay, float))
    ax = np.asarray(ax, float)
    x = np.concatenate([ay, -ay[::-1]])
    y = np.concatenate([ax, ax[::-1]])
    px: list[float] = []
    py: list[float] = []
    n = len(x)
    for i in range(n):
        j = (i + 1) % n
        inside_i, inside_j = y[i] <= 0.0, y[j] <= 0.0
        if inside_i:
            px.append(x[i])
            py.append(y[i])
        if inside_i != inside_j:
            t = y[i] / (y[i] - y[j])
            px.append(x[i] + t * (x[j] - x[i]))
            py.append(0.0)
    if len(px) < 3:
        return 0.0
    X, Y = np.array(px), np.array(py)
    return float(0.5 * abs(np.dot(X, np.roll(Y, -1)) - np.dot(Y, np.roll(X, -1))))


@dataclass
class Envelope20:
    """Braking-region area of one differential at 20 m/s, and whether every point converged."""

    area: float
    n_failed: int

    @property
    def converged(self) -> bool:
        return self.n_failed == 0


def envelope(diff: dict, points: int, car_path: Path = CAR) -> Envelope20:
    """The 20 m/s envelope of the car with ``diff``, computed in-process (as ``lsd-ocp gg``)."""
    data, src = load_data(car_path)
    gg = {**data.get("gg", {}), "points": points, "speeds": [SPEED]}
    car = validate({**data, "differential": diff, "gg": gg}, CarConfig, src)
    vm, tyre = build_models(car)
    env, _ = GGSolver(vm, tyre, car.gg).envelope(SPEED)
    ok = env.converged
    return Envelope20(braking_area(env.ax[ok], env.ay[ok]), int((~ok).sum()))


class Identification:
    """Recovered fractions r(s) of the two coast ramps, cached per clutch scale."""

    def __init__(self, points: int = 25, car_path: Path = CAR):
        self.points, self.car_path = points, car_path
        self.open = envelope({"type": "open"}, points, car_path)
        self.locked = envelope({"type": "locked"}, points, car_path)
        self.cache: dict[tuple[float, float], Envelope20] = {}

    def fraction(self, scale: float, coast_deg: float) -> float:
        """r = (A - A_open)/(A_locked - A_open) of the coast ramp at clutch scale ``scale``."""
        key = (round(scale, 6), coast_deg)
        if key not in self.cache:
            self.cache[key] = envelope(plate_diff(scale, coast_deg), self.points, self.car_path)
        a = self.cache[key].area
        return (a - self.open.area) / (self.locked.area - self.open.area)

    def violation(self, scale: float) -> float:
        """Worst band violation (0 inside both bands) [1]."""
        return max(self.fraction(scale, COAST_OPEN_DEG) - BAND_OPEN,
                   BAND_LOCKED - self.fraction(scale, COAST_LOCKED_DEG), 0.0)

    def failed(self) -> list[str]:
        """Envelopes with points that did not converge (left out of their areas)."""
        out = [f"{n}: {e.n_failed}" for n, e in (("open", self.open), ("locked", self.locked))
               if not e.converged]
        out += [f"s={k[0]:g} coast {k[1]:g}: {e.n_failed}" for k, e in self.cache.items()
                if not e.converged]
        return out


def bisect(f, lo: float, hi: float, steps: int = 8) -> float:
    """The switch of the boolean ``f`` between ``lo`` (f true) and ``hi`` (f false), in log s."""
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if f(mid) else (lo, mid)
    return math.sqrt(lo * hi)


def identify(points: int = 25, car_path: Path = CAR, grid=GRID) -> dict:
    """Run the identification; returns the fitted scale and everything it rests on."""
    t0 = time.perf_counter()
    idn = Identification(points, car_path)
    viol = [idn.violation(s) for s in grid]
    ok = [v == 0.0 for v in viol]
    if any(ok):
        i0, i1 = ok.index(True), len(ok) - 1 - ok[::-1].index(True)
        lo = grid[i0] if i0 == 0 else bisect(lambda s: idn.violation(s) > 0, grid[i0 - 1], grid[i0])
        hi = (grid[i1] if i1 == len(grid) - 1
              else bisect(lambda s: idn.violation(s) == 0, grid[i1], grid[i1 + 1]))
        interval = (lo, hi)
        fitted = math.sqrt(lo * hi)
        rule = "midpoint (in log s) of the admissible interval"
    else:
        interval = None
        floor = idn.fraction(grid[0], COAST_OPEN_DEG) + TIE

        def good(s: float) -> bool:
            return (idn.fraction(s, COAST_OPEN_DEG) <= floor
                    and idn.fraction(s, COAST_LOCKED_DEG) >= BAND_LOCKED)

        flags = [good(s) for s in grid]
        i1 = len(flags) - 1 - flags[::-1].index(True) if any(flags) else 0
        fitted = grid[i1] if i1 == len(grid) - 1 else bisect(good, grid[i1], grid[i1 + 1])
        rule = (f"admissible interval empty: largest s with r(70) <= r70(s_min) + {TIE} = "
                f"{floor:.3f} and r(30) >= {BAND_LOCKED}")
    return {
        "scale": fitted,
        "kappa": effective_radius_ratio(fitted),
        "r_c1_mm": R_C1_RIG * fitted,
        "r_c2_mm": R_C2_RIG * fitted,
        "r70": idn.fraction(fitted, COAST_OPEN_DEG),
        "r30": idn.fraction(fitted, COAST_LOCKED_DEG),
        "interval": interval,
        "rule": rule,
        "grid": [(s, idn.fraction(s, COAST_OPEN_DEG), idn.fraction(s, COAST_LOCKED_DEG))
                 for s in grid],
        "area_open": idn.open.area,
        "area_locked": idn.locked.area,
        "failed": idn.failed(),
        "points": points,
        "time": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=25, help="envelope points (default 25)")
    args = ap.parse_args(argv)
    res = identify(args.points)
    print(f"braking-region area at {SPEED:g} m/s ({res['points']} points): open "
          f"{res['area_open']:.3f}, locked {res['area_locked']:.3f} (m/s^2)^2")
    print("   s    kappa   r(coast 70)  r(coast 30)")
    for s, r70, r30 in res["grid"]:
        print(f"{s:6.3f} {effective_radius_ratio(s):6.3f}   {r70:8.3f}    {r30:8.3f}")
    iv = res["interval"]
    print("admissible interval: " + ("empty (no s puts both fractions in their bands)"
                                     if iv is None else f"s in [{iv[0]:.4f}, {iv[1]:.4f}]"))
    print(f"rule: {res['rule']}")
    print(f"fitted clutch scale s = {res['scale']:.4f}: r_c1 = {res['r_c1_mm']:.2f} mm, "
          f"r_c2 = {res['r_c2_mm']:.2f} mm, kappa = (2/3)K/R_rr = {res['kappa']:.3f} "
          f"(rig {effective_radius_ratio(1.0):.3f})")
    print(f"recovered fractions at the fit: coast 70 deg {res['r70']:.3f} (band <= {BAND_OPEN}), "
          f"coast 30 deg {res['r30']:.3f} (band >= {BAND_LOCKED})")
    failed = res["failed"]
    print("envelope points not converged (left out of the area): "
          + (", ".join(failed) if failed else "none") + f"; run time {res['time']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
