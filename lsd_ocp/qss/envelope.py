"""The GG-V map: acceleration envelopes at several speeds, and interpolation inside them.

An envelope at speed U is stored as its boundary on the ``ay >= 0`` side (the car is
left/right symmetric, so the other side is its mirror image), ordered from the traction point
A (maximum ax, ay = 0) over the lateral peak C to the braking point B (minimum ax, ay = 0), as
in thesis Fig 5.1.  Between the speeds of the map, limits are interpolated linearly in speed;
outside them the nearest envelope is used (the caller is told, see :meth:`GGVMap.covers`).
Only converged points are used: an unconverged point is never interpolated as if it were real.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Branches:
    """One envelope split into its traction (upper) and braking (lower) branches."""

    ay_up: np.ndarray  # increasing ay along the traction branch, m/s^2
    ax_up: np.ndarray
    ay_lo: np.ndarray  # increasing ay along the braking branch, m/s^2
    ax_lo: np.ndarray
    ay_peak: float
    ax_at_peak: float

    @classmethod
    def from_boundary(cls, ax: np.ndarray, ay: np.ndarray) -> Branches:
        ay = np.abs(ay)
        k = int(np.argmax(ay))
        up_ax, up_ay = ax[: k + 1], ay[: k + 1]
        lo_ax, lo_ay = ax[k:][::-1], ay[k:][::-1]
        # Along each branch ay must increase towards the peak; a solver wiggle that breaks
        # monotonicity is removed conservatively (the smaller envelope is kept).
        up_ay = np.minimum.accumulate(up_ay[::-1])[::-1]
        lo_ay = np.minimum.accumulate(lo_ay[::-1])[::-1]
        return cls(up_ay, up_ax, lo_ay, lo_ax, float(ay[k]), float(ax[k]))

    def ax_limits(self, ay: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(maximum, minimum) ax available at lateral acceleration |ay| (clipped to the peak)."""
        a = np.minimum(np.abs(ay), self.ay_peak)
        return np.interp(a, self.ay_up, self.ax_up), np.interp(a, self.ay_lo, self.ax_lo)


@dataclass(frozen=True)
class GGVMap:
    """Envelopes at ``speeds`` (m/s): boundary points ``ax``, ``ay`` (n_speed x n_point, m/s^2)."""

    speeds: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    converged: np.ndarray
    _branches: list[Branches] = field(init=False, repr=False, compare=False)
    _tables: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        speeds = np.asarray(self.speeds, dtype=float)
        if speeds.ndim != 1 or np.any(np.diff(speeds) <= 0):
            raise ValueError("GG-V map speeds must be strictly increasing")
        branches = []
        for j in range(len(speeds)):
            ok = np.asarray(self.converged[j], dtype=bool)
            if ok.sum() < 3:
                raise ValueError(f"envelope at {speeds[j]:g} m/s has fewer than 3 converged points")
            branches.append(
                Branches.from_boundary(np.asarray(self.ax[j])[ok], np.asarray(self.ay[j])[ok])
            )
        object.__setattr__(self, "_branches", branches)

    def covers(self, speed: float) -> bool:
        """Whether ``speed`` lies within the map's speed range."""
        return bool(self.speeds[0] <= speed <= self.speeds[-1])

    def _bracket(self, speed: float) -> tuple[int, int, float]:
        s = self.speeds
        if speed <= s[0]:
            return 0, 0, 0.0
        if speed >= s[-1]:
            n = len(s) - 1
            return n, n, 0.0
        j = int(np.searchsorted(s, speed) - 1)
        return j, j + 1, float((speed - s[j]) / (s[j + 1] - s[j]))

    def ay_peak(self, speed: float | np.ndarray) -> np.ndarray:
        """Peak lateral acceleration at ``speed`` (m/s^2), linear in speed."""
        return np.interp(speed, self.speeds, [b.ay_peak for b in self._branches])

    def ax_limits(self, speed: float, ay: float) -> tuple[float, float]:
        """(max, min) ax at ``speed`` and lateral acceleration ``ay``.

        Between two envelopes the limits are blended at the same *fraction* of each envelope's
        lateral peak (``|ay| / ay_peak(speed)``), so the shape scales smoothly with speed; an
        ``|ay|`` above the interpolated peak is clipped to it.  Every consumer (the QSS lap,
        :meth:`contains`) uses the same tabulated form (:meth:`table`), so "inside the map"
        means one thing.
        """
        return self.table().limits(speed, ay)

    def contains(self, speed: float, ax: float, ay: float, tol: float = 1e-6) -> bool:
        """Whether (ax, ay) is inside the (interpolated) envelope at ``speed``."""
        if abs(ay) > float(self.ay_peak(speed)) + tol:
            return False
        hi, lo = self.ax_limits(speed, ay)
        return lo - tol <= ax <= hi + tol

    def table(self, n_speed: int = 241, n_lat: int = 241) -> LimitTable:
        """The limits tabulated on a regular (speed, ay / ay_peak) grid, for fast lookups
        (built once per map and cached)."""
        key = (n_speed, n_lat)
        if key in self._tables:
            return self._tables[key]
        v = np.linspace(self.speeds[0], self.speeds[-1], n_speed)
        # Columns are dense near the lateral peak (q = 1 - (1 - t)^2 for uniform t), where the
        # boundary is steepest in ax.
        t = np.linspace(0.0, 1.0, n_lat)
        q = 1.0 - (1.0 - t) ** 2
        ayp = self.ay_peak(v)
        hi = np.empty((n_speed, n_lat))
        lo = np.empty((n_speed, n_lat))
        for i, vi in enumerate(v):
            j0, j1, w = self._bracket(float(vi))
            b0, b1 = self._branches[j0], self._branches[j1]
            h0, l0 = b0.ax_limits(q * b0.ay_peak)
            h1, l1 = b1.ax_limits(q * b1.ay_peak)
            hi[i], lo[i] = (1 - w) * h0 + w * h1, (1 - w) * l0 + w * l1
        table = LimitTable(
            float(v[0]),
            float(v[1] - v[0]) if n_speed > 1 and v[-1] > v[0] else 1.0,
            ayp.tolist(),
            hi.tolist(),
            lo.tolist(),
            n_lat - 1,
        )
        self._tables[key] = table
        return table

    def area(self, j: int) -> float:
        """Area of the full (mirrored) envelope at ``speeds[j]`` ((m/s^2)^2), shoelace formula."""
        ok = np.asarray(self.converged[j], dtype=bool)
        return envelope_area(np.asarray(self.ax[j])[ok], np.asarray(self.ay[j])[ok])


def envelope_area(ax: np.ndarray, ay: np.ndarray) -> float:
    """Area enclosed by a half envelope (ay >= 0, from A to B) and its mirror image."""
    ay = np.abs(ay)
    x = np.concatenate([ay, -ay[::-1]])
    y = np.concatenate([ax, ax[::-1]])
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True)
class LimitTable:
    """Envelope limits on a regular grid; :meth:`limits` is pure-Python bilinear lookup.

    Rows are speeds ``v0 + i * dv``; columns are ``q = ay / ay_peak(v)`` from 0 to 1 at
    ``q = 1 - (1 - t)^2`` for uniform ``t`` (dense near the peak).  Speeds outside the grid are
    clamped to it, and ``|ay|`` above the peak is clamped to the peak.
    """

    v0: float
    dv: float
    ay_peak: list[float]
    hi: list[list[float]]
    lo: list[list[float]]
    n_q: int

    def limits(self, speed: float, ay: float) -> tuple[float, float]:
        """(max, min) ax at ``speed`` and lateral acceleration ``ay``."""
        x = (speed - self.v0) / self.dv
        n = len(self.ay_peak) - 1
        i = min(max(int(x), 0), n - 1) if n > 0 else 0
        w = min(max(x - i, 0.0), 1.0) if n > 0 else 0.0
        ayp = (1 - w) * self.ay_peak[i] + w * self.ay_peak[min(i + 1, n)]
        q = min(abs(ay) / ayp, 1.0) if ayp > 0 else 0.0
        y = (1.0 - math.sqrt(1.0 - q)) * self.n_q
        k = min(int(y), self.n_q - 1)
        u = y - k
        r0, r1 = self.hi[i], self.hi[min(i + 1, n)]
        hi = (1 - w) * ((1 - u) * r0[k] + u * r0[k + 1]) + w * ((1 - u) * r1[k] + u * r1[k + 1])
        r0, r1 = self.lo[i], self.lo[min(i + 1, n)]
        lo = (1 - w) * ((1 - u) * r0[k] + u * r0[k + 1]) + w * ((1 - u) * r1[k] + u * r1[k + 1])
        return hi, lo
