"""Track geometry: centreline, curvature and widths on a uniform arclength grid.

A :class:`Track` holds numpy arrays sampled at ``s = 0, ds, 2 ds, ..., length`` (the last sample
is at ``s = length``; on a closed track it repeats the first one).  Three constructors build one:

* :func:`track_from_csv` -- a centreline in the TUMFTM racetrack-database format, smoothed by a
  cubic smoothing spline whose strength is a wavelength (``smoothing``, m);
* :func:`track_from_segments` -- straights and circular arcs, optionally eased by clothoid-like
  curvature ramps of length ``transition``;
* :func:`track_from_logged` / :func:`track_from_logged_csv` -- logged speed and lateral
  acceleration, turned into curvature by thesis Eq 4.51 (kappa ~ a_y / U**2) after a Chebyshev
  type II low-pass filter.

Sign conventions (they match the SAE vehicle axes used by the models: x forward, y right, yaw
rate positive to the right):

* ``kappa > 0`` is a **right-hand** turn (the centre of curvature lies to the right);
* ``heading`` psi is the angle of the centreline tangent measured **clockwise** from the global
  +x axis, seen from above, so ``d(heading)/ds = kappa`` and the unit tangent in the global
  (x, y) frame of the CSV files (y to the left of x, z up) is ``(cos psi, -sin psi)``.
  Equivalently psi is the ordinary SAE yaw angle in the earth frame (X = x, Y = -y, Z down);
* the lateral offset ``n`` (thesis s_v, Eq 7.4-7.6) is positive to the **right** of the
  centreline; the right edge is at ``n = +width_right`` and the left edge at
  ``n = -width_left`` (thesis Eq 7.15-7.16 with t_r = width_right, t_l = width_left).

With these signs the curvilinear equations of thesis Eq 7.4-7.6 hold as printed:
``ds/dt = (U cos psi_d - V sin psi_d) / (1 - n kappa)`` and ``dpsi_d/dt = r - kappa ds/dt``.

Every user-facing problem raises :class:`TrackError` with a message that names the file (or the
source) and what is wrong.  Nothing here reads YAML (see :mod:`lsd_ocp.config.track`).
"""

from __future__ import annotations

import math
import stat
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

import casadi as ca
import numpy as np
from scipy import interpolate, signal

from lsd_ocp.errors import InputError

__all__ = [
    "CASADI_PAD_OPEN",
    "CLOSURE_TOLERANCE",
    "CLOSURE_TOLERANCE_ANGLE",
    "CSV_SMOOTHING",
    "DEFAULT_STEP",
    "LENGTH_RANGE",
    "LOGGED_ATTENUATION_DB",
    "LOGGED_FILTER_ORDER",
    "LOGGED_STOPBAND_WAVELENGTH",
    "MAX_COORDINATE",
    "MAX_HALF_WIDTH",
    "MIN_POINTS",
    "TUMFTM_HEADER",
    "Segment",
    "Track",
    "TrackError",
    "arc",
    "cheby2_lowpass",
    "read_logged_csv",
    "read_tumftm_csv",
    "self_crossings",
    "straight",
    "track_from_centreline",
    "track_from_csv",
    "track_from_curvature",
    "track_from_logged",
    "track_from_logged_csv",
    "track_from_segments",
]

#: Default grid step of every constructor, m.
DEFAULT_STEP = 1.0
#: Fewest centreline points / log samples accepted.
MIN_POINTS = 10
#: Header line of a TUMFTM racetrack-database centreline file.
TUMFTM_HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m"
#: Default smoothing of CSV centrelines: the wavelength (m) at which the smoothing spline halves
#: the amplitude of a centreline wiggle (see ``docs/tracks.md`` for how it was chosen).
CSV_SMOOTHING = 20.0
#: Default closure tolerance of closed segment tracks: end-to-start distance, m.
CLOSURE_TOLERANCE = 0.1
#: Default closure tolerance of closed segment tracks: heading mismatch, rad (0.5 deg).
CLOSURE_TOLERANCE_ANGLE = math.radians(0.5)
#: Default Chebyshev II filter order for logged data.
LOGGED_FILTER_ORDER = 4
#: Default Chebyshev II stopband attenuation for logged data, dB.
LOGGED_ATTENUATION_DB = 40.0
#: Default Chebyshev II stopband-edge wavelength along the track for logged data, m.
LOGGED_STOPBAND_WAVELENGTH = 10.0
#: Length of the constant extension before s = 0 and after s = length of the CasADi
#: interpolants of an open track, m (inputs beyond it are clamped).
CASADI_PAD_OPEN = 100.0
#: A closed logged lap may miss closing by at most this fraction of its length ...
_LOGGED_MAX_GAP_FRACTION = 0.05
#: ... and its total turning may miss a multiple of 2 pi by at most this angle, rad.
_LOGGED_MAX_TURN_ERROR = math.radians(30.0)
#: Largest |x| or |y| of a centreline point, m: a road lies within 100 km of its origin (a
#: file in mm puts a 4 km circuit at 1e6 "m").
MAX_COORDINATE = 1.0e5
#: Shortest and longest centreline (lap) of a file-based track, m (Nordschleife: 20.8 km).
LENGTH_RANGE = (50.0, 1.0e5)
#: Largest distance from the centreline to an edge, m.
MAX_HALF_WIDTH = 100.0
#: A closed CSV loop's last point may lie at most this many median point spacings ...
CLOSED_GAP_SPACINGS = 4.0
#: ... or one mean track width (at its two ends), whichever is larger, from its first point.
#: (The racetrack-database circuits close within one spacing: 5 m apart, 5 m end gap.)
#: Largest ratio of one point spacing to the median spacing (rows out of order or missing).
MAX_SPACING_RATIO = 50.0
#: Largest ratio of a centreline's length to the perimeter of its bounding box (the
#: racetrack-database circuits: 0.75-1.32; rows in random order: about 100).
MAX_LENGTH_TO_PERIMETER = 8.0
#: Most samples of the output grid (length / step).
MAX_SAMPLES = 1_000_000
#: Largest heading change over one output grid step, rad (a step of 20 m in a 20 m radius
#: bend): a coarser grid steps over the bend.
MAX_STEP_TURN = 1.0
#: Largest CSV (centreline or log) read, bytes: 200 000 rows of a racetrack-database file
#: (about 40 bytes each) at 1 m spacing would be a 200 km circuit.
MAX_CSV_BYTES = 8_000_000


class TrackError(InputError, ValueError):
    """A track input (file, segment list or logged data) is invalid; the message says why.

    ``key`` names the key of the track source that holds the problem (``closed``, ``step``,
    ``smoothing``, ...), or is ``None`` when it lies in the data (the file or the segments).
    """

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


def _where(source: str | Path) -> str:
    """A short display name for a file (relative to the working directory when possible)."""
    if isinstance(source, Path):
        try:
            return str(source.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            return str(source)
    return str(source)


# ---------------------------------------------------------------------------------------------
# The Track object
# ---------------------------------------------------------------------------------------------


def _hermite(sq: np.ndarray, s: np.ndarray, f: np.ndarray, df: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of samples ``f`` with slopes ``df`` on the uniform grid ``s``."""
    ds = s[1] - s[0]
    i = np.clip(np.floor((sq - s[0]) / ds).astype(int), 0, len(s) - 2)
    t = (sq - s[i]) / ds
    h00 = (1 + 2 * t) * (1 - t) ** 2
    h10 = t * (1 - t) ** 2
    h01 = t * t * (3 - 2 * t)
    h11 = t * t * (t - 1)
    return h00 * f[i] + h10 * ds * df[i] + h01 * f[i + 1] + h11 * ds * df[i + 1]


@dataclass(frozen=True, eq=False)
class Track:
    """A track centreline sampled on a uniform arclength grid.

    Attributes
    ----------
    name : str
        Short name (tables, plot legends).
    s : numpy.ndarray
        Arclength grid, m: ``s[0] = 0``, uniform step, ``s[-1] = length``.
    kappa : numpy.ndarray
        Centreline curvature kappa(s), 1/m, **positive for right-hand turns** (SAE sign).
    x, y : numpy.ndarray
        Centreline position in the global frame, m (the frame of the CSV files: z up).
    heading : numpy.ndarray
        Tangent angle psi(s), rad, clockwise from +x (d psi / ds = kappa), unwrapped.
    width_left, width_right : numpy.ndarray
        Distances from the centreline to the left and right edges, m (> 0).
    closed : bool
        True for a closed loop: the last sample repeats the first, and the curvature and
        width functions are periodic with period ``length``.
    length : float
        Centreline length, m (``s[-1]``).
    friction : callable, optional
        The road friction scale along the centreline relative to the lap's (friction
        sectors, ``LapConfig.friction_at`` divided by its base): ``s`` [m] -> [-]; None: 1
        everywhere.  :meth:`friction_at` evaluates it.
    """

    name: str
    s: np.ndarray
    kappa: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    width_left: np.ndarray
    width_right: np.ndarray
    closed: bool
    length: float
    friction: Any = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = ("s", "kappa", "x", "y", "heading", "width_left", "width_right")
        n = None
        for key in arrays:
            a = np.array(getattr(self, key), dtype=float)
            if a.ndim != 1:
                raise TrackError(f"{self.name}: {key} must be a 1-D array")
            if n is None:
                n = a.size
            elif a.size != n:
                raise TrackError(f"{self.name}: {key} has {a.size} samples, s has {n}")
            if not np.all(np.isfinite(a)):
                raise TrackError(f"{self.name}: {key} has NaN or infinite values")
            a.flags.writeable = False
            object.__setattr__(self, key, a)
        if n is None or n < 2:
            raise TrackError(f"{self.name}: a track needs at least 2 samples")
        s = self.s
        ds = np.diff(s)
        if s[0] != 0.0 or np.any(ds <= 0) or np.ptp(ds) > 1e-9 * max(1.0, s[-1]):
            raise TrackError(f"{self.name}: s must start at 0 and be uniformly spaced")
        if abs(float(self.length) - s[-1]) > 1e-9 * max(1.0, s[-1]):
            raise TrackError(f"{self.name}: length {self.length} differs from s[-1] = {s[-1]}")
        object.__setattr__(self, "length", float(s[-1]))
        object.__setattr__(self, "closed", bool(self.closed))
        for key in ("width_left", "width_right"):
            w = getattr(self, key)
            if np.any(w <= 0):
                i = int(np.argmax(w <= 0))
                raise TrackError(
                    f"{self.name}: {key} must be > 0, got {w[i]:g} m at s = {s[i]:.1f} m"
                )
        if self.closed:
            gap = math.hypot(self.x[-1] - self.x[0], self.y[-1] - self.y[0])
            if gap > 1e-6 * max(1.0, self.length):
                raise TrackError(
                    f"{self.name}: a closed track must end where it starts (gap {gap:.3g} m)"
                )

    # -- basic properties ---------------------------------------------------------------------

    @property
    def ds(self) -> float:
        """Grid step, m."""
        return float(self.s[1] - self.s[0])

    @property
    def total_turning(self) -> float:
        """Net heading change from start to end, rad (integral of kappa ds; +2 pi for a
        clockwise closed loop)."""
        return float(self.heading[-1] - self.heading[0])

    def __repr__(self) -> str:
        kind = "closed" if self.closed else "open"
        return (
            f"Track(name={self.name!r}, {kind}, length={self.length:.1f} m, "
            f"ds={self.ds:.3g} m, n={self.s.size})"
        )

    # -- evaluation ---------------------------------------------------------------------------

    def _wrap(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map ``s`` into [0, length]; returns the wrapped s and the number of laps removed."""
        s = np.asarray(s, dtype=float)
        if self.closed:
            laps = np.floor(s / self.length)
            return s - laps * self.length, laps
        return np.clip(s, 0.0, self.length), np.zeros_like(s)

    def kappa_at(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature at ``s`` (m) by linear interpolation, 1/m; periodic for a closed track,
        held constant beyond the ends of an open one."""
        sw, _ = self._wrap(s)
        return np.interp(sw, self.s, self.kappa)

    def friction_at(self, s: np.ndarray | float) -> np.ndarray:
        """Road friction scale at ``s`` (m) relative to the lap's [-] (see ``friction``);
        periodic for a closed track, held beyond the ends of an open one."""
        sw, _ = self._wrap(s)
        if self.friction is None:
            return np.ones_like(sw)
        return np.asarray(self.friction(sw), dtype=float).reshape(sw.shape)

    def width_left_at(self, s: np.ndarray | float) -> np.ndarray:
        """Left width at ``s`` (m), m (linear interpolation, periodic when closed)."""
        sw, _ = self._wrap(s)
        return np.interp(sw, self.s, self.width_left)

    def width_right_at(self, s: np.ndarray | float) -> np.ndarray:
        """Right width at ``s`` (m), m (linear interpolation, periodic when closed)."""
        sw, _ = self._wrap(s)
        return np.interp(sw, self.s, self.width_right)

    def heading_at(self, s: np.ndarray | float) -> np.ndarray:
        """Heading psi at ``s`` (m), rad (cubic Hermite with slope kappa); on a closed track
        each lap adds ``total_turning``."""
        sw, laps = self._wrap(s)
        return _hermite(sw, self.s, self.heading, self.kappa) + laps * self.total_turning

    def to_xy(
        self, s: np.ndarray | float, n: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Global position of the curvilinear point (s, n).

        Parameters
        ----------
        s : array_like
            Distance along the centreline, m (periodic on a closed track).
        n : array_like
            Lateral offset from the centreline, m, **positive to the right** (thesis s_v).

        Returns
        -------
        x, y : numpy.ndarray
            Global coordinates, m: ``(x, y) = c(s) + n * (-sin psi, -cos psi)`` where c is the
            centreline (cubic Hermite between samples, with the tangent as slope).
        """
        sw, _ = self._wrap(s)
        sw, n = np.broadcast_arrays(sw, np.asarray(n, dtype=float))
        psi_grid = self.heading
        tx, ty = np.cos(psi_grid), -np.sin(psi_grid)
        xc = _hermite(sw, self.s, self.x, tx)
        yc = _hermite(sw, self.s, self.y, ty)
        psi = _hermite(sw, self.s, self.heading, self.kappa)
        return xc - n * np.sin(psi), yc - n * np.cos(psi)

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Left and right track edges at the grid points: ``(x_left, y_left, x_right, y_right)``."""
        xl, yl = self.to_xy(self.s, -self.width_left)
        xr, yr = self.to_xy(self.s, self.width_right)
        return xl, yl, xr, yr

    def resample(self, ds: float) -> Track:
        """The same track on a new uniform grid with step close to ``ds`` (m).

        The step is adjusted so that a whole number of steps fits the length.  Curvature and
        widths are interpolated linearly; heading and position by cubic Hermite interpolation
        with their exact slopes (kappa and the unit tangent).
        """
        if not ds > 0:
            raise TrackError(f"{self.name}: resample step must be > 0, got {ds}")
        nseg = max(1, round(self.length / ds))
        s_new = np.linspace(0.0, self.length, nseg + 1)
        x, y = self.to_xy(s_new, 0.0)
        if self.closed:
            x[-1], y[-1] = x[0], y[0]
        return Track(
            name=self.name,
            s=s_new,
            kappa=np.interp(s_new, self.s, self.kappa),
            x=x,
            y=y,
            heading=_hermite(s_new, self.s, self.heading, self.kappa),
            width_left=np.interp(s_new, self.s, self.width_left),
            width_right=np.interp(s_new, self.s, self.width_right),
            closed=self.closed,
            length=self.length,
            friction=self.friction,
        )

    # -- CasADi interpolants ------------------------------------------------------------------

    def _padded_grid(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Grid and values for the B-spline interpolants, padded beyond both ends.

        Closed: one whole lap of periodic copies on each side, so the spline is smooth across
        s = 0 and s = length.  Open: ``CASADI_PAD_OPEN`` metres of constant extension.
        """
        s, ds = self.s, self.ds
        names = ("kappa", "width_left", "width_right")
        if self.closed:
            core = {k: getattr(self, k)[:-1] for k in names}
            n = s.size - 1
            grid = ds * np.arange(-n, 2 * n + 1)
            vals = {k: np.r_[v, v, v, v[0]] for k, v in core.items()}
        else:
            npad = max(4, math.ceil(CASADI_PAD_OPEN / ds))
            grid = np.r_[s[0] - ds * np.arange(npad, 0, -1), s, s[-1] + ds * np.arange(1, npad + 1)]
            vals = {}
            for k in names:
                v = getattr(self, k)
                vals[k] = np.r_[np.full(npad, v[0]), v, np.full(npad, v[-1])]
        return grid, vals

    def _casadi_arg(self) -> tuple[ca.SX, ca.SX]:
        """The symbolic input ``s`` and its wrapped (closed) or clamped (open) form."""
        s = ca.SX.sym("s")
        if self.closed:
            sw = s - self.length * ca.floor(s / self.length)
        else:
            pad = max(4, math.ceil(CASADI_PAD_OPEN / self.ds)) * self.ds
            sw = ca.fmin(ca.fmax(s, -pad), self.length + pad)
        return s, sw

    def _casadi(self, outputs: Sequence[str], name: str) -> ca.Function:
        key = (tuple(outputs), name)
        if key not in self._cache:
            grid, vals = self._padded_grid()
            s, sw = self._casadi_arg()
            outs = []
            for k in outputs:
                spline = ca.interpolant(f"{name}_{k}_bspline", "bspline", [grid], vals[k])
                outs.append(spline(sw))
            fun = ca.Function(name, [s], outs, ["s"], list(outputs))
            if fun.has_free():
                raise RuntimeError(f"{name}: free symbols {fun.free_sx()}")
            self._cache[key] = fun
        return self._cache[key]

    def casadi_kappa(self) -> ca.Function:
        """CasADi Function ``kappa(s) -> kappa``: cubic B-spline through the curvature samples.

        Input ``s`` (m); output ``kappa`` (1/m, positive right).  Periodic in s for a closed
        track (wrapped by ``floor``; the spline is built over three laps so it is smooth across
        the start line); clamped to a constant extension 100 m beyond the ends of an open one.
        """
        return self._casadi(("kappa",), "kappa")

    def casadi_width_left(self) -> ca.Function:
        """CasADi Function ``width_left(s) -> width_left`` (m -> m), like :meth:`casadi_kappa`."""
        return self._casadi(("width_left",), "width_left")

    def casadi_width_right(self) -> ca.Function:
        """CasADi Function ``width_right(s) -> width_right`` (m -> m), like :meth:`casadi_kappa`."""
        return self._casadi(("width_right",), "width_right")

    def casadi_track(self) -> ca.Function:
        """CasADi Function ``track(s) -> (kappa, width_left, width_right)`` in one call.

        Inputs: ``s`` [m].  Outputs: ``kappa`` [1/m, positive right], ``width_left`` [m],
        ``width_right`` [m].  Same splines as the single-output functions.
        """
        return self._casadi(("kappa", "width_left", "width_right"), "track")


# ---------------------------------------------------------------------------------------------
# Shared helpers
# ---------------------------------------------------------------------------------------------


def _check_step(length: float, step: float, where: str) -> None:
    """The output grid ``length / step`` must hold 3 .. MAX_SAMPLES cells (a closed line
    keeps 3 distinct samples, the fewest a speed profile takes)."""
    if not (math.isfinite(step) and step > 0):
        raise TrackError(f"{where}: step must be a finite number > 0 m, got {step}", key="step")
    cells = length / step
    if cells > MAX_SAMPLES:
        raise TrackError(
            f"{where}: step {step:g} m gives {cells:.3g} grid cells on a {length:.6g} m line; "
            f"at most {MAX_SAMPLES:,} (use a step of at least {length / MAX_SAMPLES:.3g} m)",
            key="step",
        )
    if cells < 3:
        raise TrackError(
            f"{where}: step {step:g} m is longer than a third of the line ({length:.6g} m); use "
            "a step of a few metres",
            key="step",
        )


def _check_step_turn(kappa_max: float, step: float, where: str) -> None:
    """One grid step may turn the heading by at most :data:`MAX_STEP_TURN` (``kappa_max``:
    the largest |curvature| of the line, 1/m): a coarser grid steps over its tightest bend."""
    if kappa_max * step > MAX_STEP_TURN:
        raise TrackError(
            f"{where}: step {step:g} m turns the heading by {math.degrees(kappa_max * step):.0f} "
            f"deg in the tightest bend (radius {1.0 / kappa_max:.3g} m); at most "
            f"{math.degrees(MAX_STEP_TURN):.0f} deg per step (use a step of at most "
            f"{MAX_STEP_TURN / kappa_max:.3g} m)",
            key="step",
        )


def _check_length(length: float, where: str, what: str = "centreline") -> None:
    """A file-based line must be LENGTH_RANGE long; outside it the unit is likely wrong."""
    lo, hi = LENGTH_RANGE
    if not (lo <= length <= hi):
        hint = "mm or ft instead of m?" if length > hi else "km instead of m?"
        raise TrackError(
            f"{where}: the {what} is {length / 1e3:.6g} km long; a road is "
            f"{lo:g} m .. {hi / 1e3:g} km: the unit looks wrong ({hint})"
        )


def _uniform_grid(length: float, step: float) -> np.ndarray:
    nseg = max(1, round(length / step))
    return np.linspace(0.0, length, nseg + 1)


def _integrate_heading(s: np.ndarray, kappa: np.ndarray, heading0: float) -> np.ndarray:
    """Heading at the nodes: trapezoid rule (exact for piecewise-linear kappa)."""
    ds = np.diff(s)
    return heading0 + np.r_[0.0, np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)]


def _integrate_xy(
    s: np.ndarray, kappa: np.ndarray, heading: np.ndarray, x0: float, y0: float
) -> tuple[np.ndarray, np.ndarray]:
    """Position at the nodes by Simpson's rule on each interval.

    The heading is taken as the quadratic whose slope is the linear interpolant of kappa,
    so its mid-interval value is ``(psi_i + psi_i+1) / 2 + (kappa_i - kappa_i+1) ds / 8``.
    """
    ds = np.diff(s)
    psi_mid = 0.5 * (heading[1:] + heading[:-1]) + (kappa[:-1] - kappa[1:]) * ds / 8.0
    dx = ds / 6.0 * (np.cos(heading[:-1]) + 4 * np.cos(psi_mid) + np.cos(heading[1:]))
    dy = -ds / 6.0 * (np.sin(heading[:-1]) + 4 * np.sin(psi_mid) + np.sin(heading[1:]))
    return x0 + np.r_[0.0, np.cumsum(dx)], y0 + np.r_[0.0, np.cumsum(dy)]


def _nearest_turns(turning: float) -> int:
    return round(turning / (2.0 * math.pi))


def _close_xy(s: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Remove the end-to-start gap by a correction growing linearly with s."""
    frac = s / s[-1]
    x = x - frac * (x[-1] - x[0])
    y = y - frac * (y[-1] - y[0])
    return x, y


def self_crossings(x: np.ndarray, y: np.ndarray, closed: bool) -> np.ndarray:
    """Pairs ``(i, j)`` of polyline segments that cross each other (i < j).

    Segment ``i`` joins points i and i+1.  Neighbouring segments (and, when ``closed``, the
    first and the last) are not compared.  Runs in about O(n) time: segments are binned in a
    uniform grid of cells no smaller than the longest segment, and only segments sharing a cell
    are tested (by the exact orientation test for a proper crossing).
    """
    p = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    a, b = p[:-1], p[1:]
    nseg = len(a)
    if nseg < 3:
        return np.zeros((0, 2), dtype=int)
    seglen = np.hypot(*(b - a).T)
    cell = max(float(seglen.max()), 1e-9)
    lo = np.minimum(a, b) - p.min(axis=0)
    hi = np.maximum(a, b) - p.min(axis=0)
    c_lo = np.floor(lo / cell).astype(np.int64)
    c_hi = np.floor(hi / cell).astype(np.int64)
    ny = int(c_hi[:, 1].max()) + 2
    keys, segs = [], []
    idx = np.arange(nseg)
    for dx in (0, 1):
        for dy in (0, 1):
            cx = c_lo[:, 0] + dx
            cy = c_lo[:, 1] + dy
            ok = (cx <= c_hi[:, 0]) & (cy <= c_hi[:, 1])
            keys.append(cx[ok] * ny + cy[ok])
            segs.append(idx[ok])
    key = np.concatenate(keys)
    seg = np.concatenate(segs)
    order = np.lexsort((seg, key))
    key, seg = key[order], seg[order]
    pairs = []
    k = 1
    while k < key.size:
        same = key[k:] == key[:-k]
        if not same.any():
            break
        pairs.append(np.column_stack([seg[:-k][same], seg[k:][same]]))
        k += 1
    if not pairs:
        return np.zeros((0, 2), dtype=int)
    pr = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
    i, j = pr[:, 0], pr[:, 1]
    keep = j - i > 1
    if closed:
        keep &= ~((i == 0) & (j == nseg - 1))
    i, j = i[keep], j[keep]

    def orient(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
        return (p2[:, 0] - p1[:, 0]) * (p3[:, 1] - p1[:, 1]) - (p2[:, 1] - p1[:, 1]) * (
            p3[:, 0] - p1[:, 0]
        )

    o1 = orient(a[i], b[i], a[j])
    o2 = orient(a[i], b[i], b[j])
    o3 = orient(a[j], b[j], a[i])
    o4 = orient(a[j], b[j], b[i])
    cross = (o1 * o2 < 0) & (o3 * o4 < 0)
    return np.column_stack([i[cross], j[cross]])


def _check_crossing(track: Track, where: str) -> None:
    hits = self_crossings(track.x, track.y, track.closed)
    if hits.size:
        i, j = hits[0]
        raise TrackError(
            f"{where}: the centreline crosses itself near s = {track.s[i]:.1f} m and "
            f"s = {track.s[j]:.1f} m ({len(hits)} crossing segment pair(s)); set "
            "allow_self_crossing for a figure-of-eight circuit"
        )


def _widths(
    n: int, width_left: float | np.ndarray, width_right: float | np.ndarray, where: str
) -> tuple[np.ndarray, np.ndarray]:
    out = []
    for key, w in (("width_left", width_left), ("width_right", width_right)):
        arr = np.broadcast_to(np.asarray(w, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0) or np.any(arr > MAX_HALF_WIDTH):
            raise TrackError(
                f"{where}: {key} must be a positive number of metres up to "
                f"{MAX_HALF_WIDTH:g}, got {w}",
                key=key,
            )
        out.append(arr)
    return out[0], out[1]


# ---------------------------------------------------------------------------------------------
# From a curvature profile
# ---------------------------------------------------------------------------------------------


def track_from_curvature(
    s: np.ndarray,
    kappa: np.ndarray,
    *,
    width_left: float | np.ndarray,
    width_right: float | np.ndarray,
    closed: bool = False,
    name: str = "track",
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float = 0.0,
    max_gap: float | None = None,
    max_turn_error: float | None = None,
    source: str = "",
) -> Track:
    """Build a track by integrating a curvature profile given on a uniform grid.

    Parameters
    ----------
    s : array_like
        Uniform arclength grid starting at 0, m.
    kappa : array_like
        Curvature at ``s``, 1/m, positive right.  Treated as linear between samples:
        heading psi = psi0 + integral of kappa (trapezoid, exact for that), position by
        Simpson's rule with ``dx/ds = cos psi``, ``dy/ds = -sin psi``.
    width_left, width_right : float or array_like
        Track half-widths, m (> 0).
    closed : bool
        Close the loop: the curvature is scaled so that the total turning is the nearest
        multiple of 2 pi (left alone if that multiple is 0), and the remaining end-to-start gap
        is removed by a position correction growing linearly with s.
    name : str
        Track name (also used in error messages).
    x0, y0, heading0 : float
        Start point (m) and heading (rad, clockwise from +x).
    max_gap : float, optional
        With ``closed``: largest end-to-start gap (m) accepted before the correction (default:
        no limit).
    max_turn_error : float, optional
        With ``closed``: largest distance (rad) of the total turning from a multiple of 2 pi
        (default: no limit).
    source : str
        What to name in error messages (default: ``name``).

    Returns
    -------
    Track
    """
    where = source or name
    s = np.asarray(s, dtype=float)
    kappa = np.array(kappa, dtype=float)
    if s.shape != kappa.shape or s.ndim != 1 or s.size < 2:
        raise TrackError(f"{where}: s and kappa must be 1-D arrays of the same length (>= 2)")
    if not np.all(np.isfinite(kappa)):
        raise TrackError(f"{where}: curvature has NaN or infinite values")
    if closed:
        kappa[-1] = kappa[0] = 0.5 * (kappa[0] + kappa[-1])
    heading = _integrate_heading(s, kappa, heading0)
    if closed:
        turning = heading[-1] - heading[0]
        turns = _nearest_turns(turning)
        err = turning - 2 * math.pi * turns
        if max_turn_error is not None and abs(err) > max_turn_error:
            raise TrackError(
                f"{where}: the loop does not close: its total turning is "
                f"{math.degrees(turning):.1f} deg, {math.degrees(abs(err)):.1f} deg from a "
                f"multiple of 360 deg (tolerance {math.degrees(max_turn_error):.2f} deg)",
                key="closed",
            )
        if turns != 0:
            kappa *= 2 * math.pi * turns / turning
            heading = _integrate_heading(s, kappa, heading0)
    x, y = _integrate_xy(s, kappa, heading, x0, y0)
    if closed:
        gap = math.hypot(x[-1] - x[0], y[-1] - y[0])
        if max_gap is not None and gap > max_gap:
            raise TrackError(
                f"{where}: the loop does not close: its end is {gap:.2f} m from its start "
                f"(tolerance {max_gap:g} m)",
                key="closed",
            )
        x, y = _close_xy(s, x, y)
    wl, wr = _widths(s.size, width_left, width_right, where)
    return Track(
        name=name,
        s=s,
        kappa=kappa,
        x=x,
        y=y,
        heading=heading,
        width_left=wl,
        width_right=wr,
        closed=closed,
        length=float(s[-1]),
    )


# ---------------------------------------------------------------------------------------------
# Parametric segments
# ---------------------------------------------------------------------------------------------


class Segment(NamedTuple):
    """A piece of constant curvature: ``length`` (m, > 0) and ``kappa`` (1/m, positive right)."""

    length: float
    kappa: float


def straight(length: float) -> Segment:
    """A straight of ``length`` m."""
    return Segment(float(length), 0.0)


def arc(radius: float, angle: float, direction: Literal["left", "right"]) -> Segment:
    """A circular arc of ``radius`` (m) turning by ``angle`` (rad, > 0) to ``direction``."""
    if direction not in ("left", "right"):
        raise TrackError(f"arc direction must be 'left' or 'right', got {direction!r}")
    if not (radius > 0 and math.isfinite(radius)):
        raise TrackError(f"arc radius must be > 0, got {radius}")
    if not (angle > 0 and math.isfinite(angle)):
        raise TrackError(f"arc angle must be > 0, got {angle}")
    sign = 1.0 if direction == "right" else -1.0
    return Segment(float(radius * angle), sign / float(radius))


class _Piecewise:
    """Exact integrals of piecewise-constant curvature: K(s) = int kappa, Q(s) = int K."""

    def __init__(self, lengths: np.ndarray, kappas: np.ndarray, start: float) -> None:
        self.b = start + np.r_[0.0, np.cumsum(lengths)]
        self.k = kappas
        self.K = np.r_[0.0, np.cumsum(kappas * lengths)]
        self.Q = np.r_[0.0, np.cumsum(self.K[:-1] * lengths + 0.5 * kappas * lengths**2)]

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(self.b, s, side="right") - 1, 0, len(self.k) - 1)
        return i, s - self.b[i]

    def K_at(self, s: np.ndarray) -> np.ndarray:
        i, t = self._locate(s)
        return self.K[i] + self.k[i] * t

    def Q_at(self, s: np.ndarray) -> np.ndarray:
        i, t = self._locate(s)
        return self.Q[i] + self.K[i] * t + 0.5 * self.k[i] * t * t


def _extended(lengths: np.ndarray, kappas: np.ndarray, closed: bool, margin: float) -> _Piecewise:
    """The piecewise curvature continued beyond both ends by at least ``margin`` m.

    Closed: three laps (from -length), so windows near the start line see the neighbouring
    lap.  Open: the first and last pieces continue beyond the ends.
    """
    total = float(lengths.sum())
    if closed:
        reps = 1 + 2 * math.ceil(margin / total)
        return _Piecewise(np.tile(lengths, reps), np.tile(kappas, reps), -total * (reps // 2))
    ext = margin + 1.0
    return _Piecewise(np.r_[ext, lengths, ext], np.r_[kappas[0], kappas, kappas[-1]], -ext)


def track_from_segments(
    segments: Sequence[Segment | tuple[float, float]],
    *,
    width_left: float,
    width_right: float,
    closed: bool = False,
    transition: float = 0.0,
    step: float = DEFAULT_STEP,
    closure_tolerance: float = CLOSURE_TOLERANCE,
    closure_tolerance_angle: float = CLOSURE_TOLERANCE_ANGLE,
    name: str = "segments",
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float = 0.0,
    allow_self_crossing: bool = False,
) -> Track:
    """Build a track from straights and arcs (piecewise-constant curvature).

    Parameters
    ----------
    segments : sequence of Segment
        ``(length [m], kappa [1/m, positive right])`` pieces, e.g. from :func:`straight` and
        :func:`arc`.
    width_left, width_right : float
        Half-widths, m (> 0).
    closed : bool
        The segments form a loop.  The exact (unsmoothed) geometry must end within
        ``closure_tolerance`` m of its start with a heading within ``closure_tolerance_angle``
        rad of a multiple of 2 pi; the small remainder is then removed as in
        :func:`track_from_curvature`.
    transition : float
        Clothoid-like easing length, m (default 0: exact steps).  The curvature is averaged
        over a window of this length (a box filter), which turns each step into a linear ramp
        of this length centred on the joint -- a clothoid -- and keeps the total turning and the
        length exactly.  Relative to the exact arcs, the path after a straight-to-arc joint of
        radius R is offset by the classic transition shift ``transition**2 / (24 R)``.  Must not
        exceed the shortest segment.
    step : float
        Grid step, m (adjusted so a whole number of steps fits the length).
    closure_tolerance, closure_tolerance_angle : float
        Closure tolerances (m, rad) for ``closed``.
    name : str
        Track name, also used in error messages.
    x0, y0, heading0 : float
        Start point (m) and heading (rad, clockwise from +x).
    allow_self_crossing : bool
        Accept a centreline that crosses itself.

    Returns
    -------
    Track
        With ``transition = 0`` the positions and headings are the exact arcs and lines
        (closed form), and each ``kappa`` sample is the mean curvature over its grid cell
        ``[s - ds/2, s + ds/2]`` (the exact value except in cells holding a joint), so the
        trapezoid rule on ``kappa`` gives the exact total turning.
    """
    segs = [Segment(float(a), float(b)) for a, b in segments]
    if not segs:
        raise TrackError(f"{name}: the segment list is empty")
    for i, sg in enumerate(segs):
        if not (sg.length > 0 and math.isfinite(sg.length)):
            raise TrackError(f"{name}: segment {i}: length must be > 0, got {sg.length}")
        if not math.isfinite(sg.kappa):
            raise TrackError(f"{name}: segment {i}: curvature must be finite, got {sg.kappa}")
    if not step > 0:
        raise TrackError(f"{name}: step must be > 0, got {step}")
    if not transition >= 0:
        raise TrackError(f"{name}: transition must be >= 0, got {transition}")
    lengths = np.array([sg.length for sg in segs])
    kappas = np.array([sg.kappa for sg in segs])
    if transition > lengths.min():
        i = int(np.argmin(lengths))
        raise TrackError(
            f"{name}: transition {transition:g} m is longer than segment {i} "
            f"({lengths[i]:g} m); use at most the shortest segment length"
        )
    total = float(lengths.sum())
    _check_step(total, step, name)

    # Exact geometry at the joints (closed-form arcs), for the closure check.
    def advance(x: float, y: float, psi: float, length: float, k: float) -> tuple:
        half = 0.5 * k * length
        chord = length * np.sinc(half / math.pi)
        return (
            x + chord * math.cos(psi + half),
            y - chord * math.sin(psi + half),
            psi + k * length,
        )

    joints = [(x0, y0, heading0)]
    for sg in segs:
        joints.append(advance(*joints[-1], sg.length, sg.kappa))
    turning = joints[-1][2] - heading0
    if closed:
        gap = math.hypot(joints[-1][0] - x0, joints[-1][1] - y0)
        turns = _nearest_turns(turning)
        err = turning - 2 * math.pi * turns
        if gap > closure_tolerance or abs(err) > closure_tolerance_angle:
            raise TrackError(
                f"{name}: the segments do not close the loop: the end is {gap:.3f} m from the "
                f"start (tolerance {closure_tolerance:g} m) and the heading turns by "
                f"{math.degrees(turning):.2f} deg, {math.degrees(abs(err)):.2f} deg from a "
                f"multiple of 360 deg (tolerance {math.degrees(closure_tolerance_angle):.2f} deg)"
            )
        if turns != 0:  # remove the (tolerated) heading error by scaling all curvatures
            kappas = kappas * (2 * math.pi * turns / turning)

    s = _uniform_grid(total, step)
    if transition == 0.0:
        # kappa samples are averages over each grid cell [s - ds/2, s + ds/2]: equal to the
        # exact value away from the joints, and the trapezoid rule keeps the total turning
        ds = float(s[1] - s[0])
        ext = _extended(lengths, kappas, closed, ds)
        kap = (ext.K_at(s + 0.5 * ds) - ext.K_at(s - 0.5 * ds)) / ds
        pw = _Piecewise(lengths, kappas, 0.0)
        i, t = pw._locate(s)
        # joints again, with the (possibly rescaled) curvature
        jx, jy, jp = [x0], [y0], [heading0]
        for length, k in zip(lengths, kappas, strict=True):
            nx, ny, npsi = advance(jx[-1], jy[-1], jp[-1], length, k)
            jx.append(nx)
            jy.append(ny)
            jp.append(npsi)
        jx_a, jy_a, jp_a = np.array(jx), np.array(jy), np.array(jp)
        k_i = kappas[i]
        half = 0.5 * k_i * t
        chord = t * np.sinc(half / math.pi)
        x = jx_a[i] + chord * np.cos(jp_a[i] + half)
        y = jy_a[i] - chord * np.sin(jp_a[i] + half)
        heading = jp_a[i] + k_i * t
        if closed:
            x, y = _close_xy(s, x, y)
            x[-1], y[-1] = x[0], y[0]
        wl, wr = _widths(s.size, width_left, width_right, name)
        track = Track(
            name=name,
            s=s,
            kappa=kap,
            x=x,
            y=y,
            heading=heading,
            width_left=wl,
            width_right=wr,
            closed=closed,
            length=float(s[-1]),
        )
    else:
        track = _segments_smoothed(
            lengths, kappas, s, transition, closed, width_left, width_right, name, x0, y0, heading0
        )
    if not allow_self_crossing:
        _check_crossing(track, name)
    return track


def _segments_smoothed(
    lengths: np.ndarray,
    kappas: np.ndarray,
    s: np.ndarray,
    transition: float,
    closed: bool,
    width_left: float,
    width_right: float,
    name: str,
    x0: float,
    y0: float,
    heading0: float,
) -> Track:
    """Box-filtered curvature (clothoid ramps), exact heading, Simpson positions."""
    total = float(lengths.sum())
    pw = _extended(lengths, kappas, closed, transition)
    h = 0.5 * transition
    k0 = pw.K_at(np.array([0.0]))[0]

    def kappa_s(u: np.ndarray) -> np.ndarray:
        return (pw.K_at(u + h) - pw.K_at(u - h)) / transition

    def psi_s(u: np.ndarray) -> np.ndarray:
        return (pw.Q_at(u + h) - pw.Q_at(u - h)) / transition - k0

    q0 = psi_s(np.array([0.0]))[0]
    # Simpson on sub-intervals: 8 sub-steps per grid step
    nsub = 8
    u = np.linspace(0.0, total, (s.size - 1) * nsub + 1)
    psi_u = heading0 + psi_s(u) - q0
    cu, su = np.cos(psi_u), -np.sin(psi_u)
    du = u[1] - u[0]
    # cumulative Simpson over pairs of sub-steps (nsub even)
    dx2 = du / 3.0 * (cu[:-2:2] + 4 * cu[1:-1:2] + cu[2::2])
    dy2 = du / 3.0 * (su[:-2:2] + 4 * su[1:-1:2] + su[2::2])
    xs = x0 + np.r_[0.0, np.cumsum(dx2)][:: nsub // 2]
    ys = y0 + np.r_[0.0, np.cumsum(dy2)][:: nsub // 2]
    kap = kappa_s(s)
    heading = heading0 + psi_s(s) - q0
    if closed:
        kap[-1] = kap[0]
        xs, ys = _close_xy(s, xs, ys)
        xs[-1], ys[-1] = xs[0], ys[0]
    wl, wr = _widths(s.size, width_left, width_right, name)
    return Track(
        name=name,
        s=s,
        kappa=kap,
        x=xs,
        y=ys,
        heading=heading,
        width_left=wl,
        width_right=wr,
        closed=closed,
        length=float(s[-1]),
    )


# ---------------------------------------------------------------------------------------------
# CSV centrelines (TUMFTM racetrack-database format)
# ---------------------------------------------------------------------------------------------


def _text_lines(path: Path, where: str) -> list[str]:
    """The lines of a CSV data file: UTF-8 (a leading byte-order mark is dropped), at most
    :data:`MAX_CSV_BYTES`, no NUL bytes; CRLF and CR line ends are accepted."""
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):  # a FIFO or /dev/zero would block or never end
            raise TrackError(f"{where}: not a regular file (a FIFO, device or directory?)")
        if st.st_size > MAX_CSV_BYTES:
            raise TrackError(
                f"{where}: the file is {st.st_size / 1e6:.1f} MB; at most "
                f"{MAX_CSV_BYTES / 1e6:g} MB of CSV is read"
            )
        with path.open("rb") as fh:
            data = fh.read(MAX_CSV_BYTES + 1)
        if len(data) > MAX_CSV_BYTES:
            raise TrackError(f"{where}: more than {MAX_CSV_BYTES / 1e6:g} MB of CSV")
    except OSError as exc:
        raise TrackError(f"{where}: cannot read the file: {exc.strerror or exc}") from None
    nul = data.find(b"\x00")
    if nul >= 0:
        raise TrackError(f"{where}: byte {nul} is a NUL byte: not UTF-8 CSV text (a binary file?)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise TrackError(f"{where}: cannot read the file as UTF-8 text: {exc}") from None
    return text.splitlines()


def read_tumftm_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Read a TUMFTM racetrack-database centreline file.

    The first line must be ``# x_m,y_m,w_tr_right_m,w_tr_left_m`` and every other non-blank line
    must hold four finite numbers.  Widths must be > 0.

    Returns
    -------
    x, y, width_right, width_left : numpy.ndarray
        Centreline points (m) and the distances to the right and left edges (m).
    """
    path = Path(path)
    where = _where(path)
    if not path.exists():
        raise TrackError(f"{where}: file not found")
    lines = _text_lines(path, where)
    if not lines or lines[0].replace(" ", "").lower() != TUMFTM_HEADER.replace(" ", ""):
        got = lines[0][:80] if lines else "an empty file"
        raise TrackError(
            f"{where}: line 1: expected the header '{TUMFTM_HEADER}' "
            f"(TUMFTM racetrack-database format), got '{got}'"
        )
    rows = []
    for lineno, line in enumerate(lines[1:], start=2):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.split(",")
        if len(parts) != 4:
            raise TrackError(
                f"{where}: line {lineno}: expected 4 comma-separated values "
                f"(x_m, y_m, w_tr_right_m, w_tr_left_m), got {len(parts)}"
            )
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise TrackError(f"{where}: line {lineno}: not a number in '{text}'") from None
        if not all(math.isfinite(v) for v in vals):
            raise TrackError(f"{where}: line {lineno}: NaN or infinite value in '{text}'")
        if vals[2] <= 0 or vals[3] <= 0:
            raise TrackError(
                f"{where}: line {lineno}: track widths must be > 0, got right {vals[2]:g} m, "
                f"left {vals[3]:g} m"
            )
        if max(abs(vals[0]), abs(vals[1])) > MAX_COORDINATE:
            raise TrackError(
                f"{where}: line {lineno}: point ({vals[0]:.6g}, {vals[1]:.6g}) lies more than "
                f"{MAX_COORDINATE / 1e3:g} km from the origin; the columns are in m: the unit "
                "looks wrong (mm or ft instead of m?)"
            )
        if max(vals[2], vals[3]) > MAX_HALF_WIDTH:
            raise TrackError(
                f"{where}: line {lineno}: track widths must be at most {MAX_HALF_WIDTH:g} m "
                f"from the centreline, got right {vals[2]:g} m, left {vals[3]:g} m: the unit "
                "looks wrong (mm instead of m?)"
            )
        rows.append(vals)
    if len(rows) < MIN_POINTS:
        raise TrackError(
            f"{where}: too few centreline points: {len(rows)} (at least {MIN_POINTS} needed)"
        )
    data = np.array(rows)
    return data[:, 0], data[:, 1], data[:, 2], data[:, 3]


def _spline_lambda(smoothing: float, spacing: float) -> float:
    """Penalty weight of ``make_smoothing_spline`` for a half-amplitude wavelength (m).

    With unit weights on points ``spacing`` apart, the cubic smoothing spline acts on a wiggle
    of angular wavenumber w like the filter ``1 / (1 + lam spacing w**4)``; choosing
    ``lam = (smoothing / 2 pi)**4 / spacing`` halves wiggles of wavelength ``smoothing``.
    """
    return (smoothing / (2.0 * math.pi)) ** 4 / spacing


def track_from_centreline(
    x: np.ndarray,
    y: np.ndarray,
    width_right: np.ndarray,
    width_left: np.ndarray,
    *,
    closed: bool = True,
    smoothing: float = CSV_SMOOTHING,
    step: float = DEFAULT_STEP,
    name: str = "track",
    source: str = "",
    allow_self_crossing: bool = False,
) -> Track:
    """Build a track from centreline points and widths (e.g. from :func:`read_tumftm_csv`).

    Parameters
    ----------
    x, y : array_like
        Centreline points, m, in driving order.  For a closed loop the last point must not
        repeat the first (a repeated end point is dropped).
    width_right, width_left : array_like
        Distances from each point to the right and left edges, m.
    closed : bool
        Closed loop (periodic spline) or open stretch (natural spline: zero curvature at
        both ends).
    smoothing : float
        Wavelength (m) at which the cubic smoothing spline of x(u) and y(u) (u: chord length
        along the points) halves a wiggle of the centreline; 0 interpolates the points exactly.
        Curvature comes from the spline's derivatives, ``kappa = -(x'y'' - y'x'') / |r'|**3``
        (minus: positive right).
    step : float
        Output grid step, m.
    name : str
        Track name.
    source : str
        What to name in error messages (the file); defaults to ``name``.
    allow_self_crossing : bool
        Accept a centreline that crosses itself (figure-of-eight circuits).

    Returns
    -------
    Track
        Widths are the file's, interpolated linearly along the points and mapped onto the
        smoothed centreline's arclength.
    """
    where = source or name
    x, y = np.asarray(x, float), np.asarray(y, float)
    wr, wl = np.asarray(width_right, float), np.asarray(width_left, float)
    if not (x.shape == y.shape == wr.shape == wl.shape) or x.ndim != 1:
        raise TrackError(f"{where}: x, y and widths must be 1-D arrays of one length")
    for key, arr in (("x", x), ("y", y), ("width_right", wr), ("width_left", wl)):
        if not np.all(np.isfinite(arr)):
            i = int(np.argmax(~np.isfinite(arr)))
            raise TrackError(f"{where}: point {i}: {key} is NaN or infinite")
    for key, arr in (("width_right", wr), ("width_left", wl)):
        if np.any(arr <= 0):
            i = int(np.argmax(arr <= 0))
            raise TrackError(f"{where}: point {i}: {key} must be > 0, got {arr[i]:g} m")
        if np.any(arr > MAX_HALF_WIDTH):
            i = int(np.argmax(arr > MAX_HALF_WIDTH))
            raise TrackError(
                f"{where}: point {i}: {key} must be at most {MAX_HALF_WIDTH:g} m, got "
                f"{arr[i]:g} m: the unit looks wrong (mm instead of m?)"
            )
    far = np.maximum(np.abs(x), np.abs(y)) > MAX_COORDINATE
    if np.any(far):
        i = int(np.argmax(far))
        raise TrackError(
            f"{where}: point {i} ({x[i]:.6g}, {y[i]:.6g}) lies more than "
            f"{MAX_COORDINATE / 1e3:g} km from the origin: the unit looks wrong (mm or ft "
            "instead of m?)"
        )
    if not (smoothing >= 0 and math.isfinite(smoothing)):
        raise TrackError(f"{where}: smoothing must be >= 0 m, got {smoothing}", key="smoothing")
    if not step > 0:
        raise TrackError(f"{where}: step must be > 0, got {step}", key="step")
    if x.size < MIN_POINTS:
        raise TrackError(
            f"{where}: too few centreline points: {x.size} (at least {MIN_POINTS} needed)"
        )
    chord = np.hypot(np.diff(x), np.diff(y))
    scale = float(chord.sum())
    if closed and math.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-6 * scale:
        x, y, wr, wl = x[:-1], y[:-1], wr[:-1], wl[:-1]
        chord = chord[:-1]
    if np.any(chord <= 1e-9 * scale):
        i = int(np.argmax(chord <= 1e-9 * scale))
        raise TrackError(f"{where}: points {i} and {i + 1} coincide (a repeated row?)")
    if x.size < MIN_POINTS:
        raise TrackError(
            f"{where}: too few centreline points: {x.size} (at least {MIN_POINTS} needed)"
        )
    median = float(np.median(chord))
    if chord.max() > MAX_SPACING_RATIO * median:
        i = int(np.argmax(chord))
        raise TrackError(
            f"{where}: points {i} and {i + 1} are {chord[i]:.1f} m apart, "
            f"{chord[i] / median:.0f} times the median spacing {median:.3g} m: rows out of "
            "order or missing?"
        )
    perimeter = 2.0 * float(np.ptp(x) + np.ptp(y))
    if scale > MAX_LENGTH_TO_PERIMETER * perimeter:
        raise TrackError(
            f"{where}: the points zigzag: their polyline is {scale / perimeter:.0f} times as "
            f"long as the perimeter of their bounding box (a circuit: about 1, at most "
            f"{MAX_LENGTH_TO_PERIMETER:g}): rows out of order?"
        )
    if closed:
        gap = math.hypot(x[-1] - x[0], y[-1] - y[0])
        width = 0.5 * float(wr[0] + wl[0] + wr[-1] + wl[-1])
        allowed = max(CLOSED_GAP_SPACINGS * median, width)
        if gap > allowed:
            raise TrackError(
                f"{where}: closed: true, but the last point is {gap:.1f} m from the first (at "
                f"most {allowed:.1f} m is bridged: {CLOSED_GAP_SPACINGS:g} median point "
                f"spacings or one track width); an open line needs closed: false, a circuit "
                "its missing rows",
                key="closed",
            )
        _check_length(scale + gap, where, "lap")
    else:
        _check_length(scale, where)
    if closed:
        xc, yc = np.r_[x, x[0]], np.r_[y, y[0]]
        chord = np.hypot(np.diff(xc), np.diff(yc))
    u = np.r_[0.0, np.cumsum(chord)]
    u_end = float(u[-1])
    spacing = u_end / len(chord)

    # Smoothing (or interpolating) cubic splines x(u), y(u).
    if closed:
        # periodic by padding: a whole lap of copies on each side, then keep the middle lap
        up = np.r_[u[:-1] - u_end, u[:-1], u[:-1] + u_end, u_end * 2.0]
        xp, yp = np.r_[x, x, x, x[0]], np.r_[y, y, y, y[0]]
        if smoothing > 0:
            lam = _spline_lambda(smoothing, spacing)
            bx = interpolate.make_smoothing_spline(up, xp, lam=lam)
            by = interpolate.make_smoothing_spline(up, yp, lam=lam)
        else:
            bx = interpolate.make_interp_spline(u, xc, k=3, bc_type="periodic")
            by = interpolate.make_interp_spline(u, yc, k=3, bc_type="periodic")
    else:
        if smoothing > 0:
            lam = _spline_lambda(smoothing, spacing)
            bx = interpolate.make_smoothing_spline(u, x, lam=lam)
            by = interpolate.make_smoothing_spline(u, y, lam=lam)
        else:
            bx = interpolate.make_interp_spline(u, x, k=3, bc_type="natural")
            by = interpolate.make_interp_spline(u, y, k=3, bc_type="natural")
    dbx, dby = bx.derivative(1), by.derivative(1)
    if smoothing > 0:  # the smoothed line must stay on the road the points describe
        n_pts = x.size
        dev = np.hypot(bx(u[:n_pts]) - x, by(u[:n_pts]) - y)
        i = int(np.argmax(dev / (0.5 * (wr + wl))))
        if dev[i] > 0.5 * (wr[i] + wl[i]):
            raise TrackError(
                f"{where}: smoothing {smoothing:g} m moves the centreline {dev[i]:.1f} m off "
                f"point {i}, more than its mean half-width {0.5 * (wr[i] + wl[i]):.1f} m: the "
                "smoothed line leaves the road (a smaller smoothing)",
                key="smoothing",
            )

    # Arclength of the spline s(u): 3-point Gauss-Legendre on 8 sub-intervals per point gap.
    nfine = 8 * (u.size - 1)
    uf = np.linspace(0.0, u_end, nfine + 1)
    gx, gw = np.polynomial.legendre.leggauss(3)
    mid, half = 0.5 * (uf[1:] + uf[:-1]), 0.5 * np.diff(uf)
    uq = mid[:, None] + half[:, None] * gx[None, :]
    speed_q = np.hypot(dbx(uq), dby(uq))
    sf = np.r_[0.0, np.cumsum((speed_q * gw[None, :]).sum(axis=1) * half)]
    length = float(sf[-1])
    speed_f = np.hypot(dbx(uf), dby(uf))
    if not (np.all(np.isfinite(speed_f)) and math.isfinite(length)):
        raise TrackError(
            f"{where}: the smoothed centreline is not finite; reduce smoothing", key="smoothing"
        )
    if np.any(speed_f <= 1e-6):
        raise TrackError(
            f"{where}: the smoothed centreline has a cusp; reduce smoothing", key="smoothing"
        )
    _check_step(length, step, where)
    kf = np.abs(dbx(uf) * by.derivative(2)(uf) - dby(uf) * bx.derivative(2)(uf)) / speed_f**3
    _check_step_turn(float(np.max(kf)), step, where)

    s = _uniform_grid(length, step)
    # invert s(u) by cubic Hermite interpolation with du/ds = 1/|r'|
    us = interpolate.CubicHermiteSpline(sf, uf, 1.0 / speed_f)(s)
    us[0], us[-1] = 0.0, u_end
    dx, dy = dbx(us), dby(us)
    ddx, ddy = bx.derivative(2)(us), by.derivative(2)(us)
    sp = np.hypot(dx, dy)
    kappa = -(dx * ddy - dy * ddx) / sp**3
    heading = np.unwrap(-np.arctan2(dy, dx))
    xs, ys = bx(us), by(us)
    if closed:
        wr_c, wl_c = np.r_[wr, wr[0]], np.r_[wl, wl[0]]
        kappa[-1] = kappa[0]
        xs[-1], ys[-1] = xs[0], ys[0]
    else:
        wr_c, wl_c = wr, wl
    track = Track(
        name=name,
        s=s,
        kappa=kappa,
        x=xs,
        y=ys,
        heading=heading,
        width_left=np.interp(us, u, wl_c),
        width_right=np.interp(us, u, wr_c),
        closed=closed,
        length=length,
    )
    if not allow_self_crossing:
        _check_crossing(track, where)
    return track


def track_from_csv(
    path: str | Path,
    *,
    closed: bool = True,
    reverse: bool = False,
    smoothing: float = CSV_SMOOTHING,
    step: float = DEFAULT_STEP,
    name: str | None = None,
    allow_self_crossing: bool = False,
) -> Track:
    """Build a track from a TUMFTM-format centreline CSV (see :func:`track_from_centreline`).

    Parameters
    ----------
    path : str or Path
        The CSV file (``# x_m,y_m,w_tr_right_m,w_tr_left_m``; a closed loop stored open).
    closed : bool
        The file holds a closed loop (default).
    reverse : bool
        Drive the track the other way: the point order is reversed (keeping the first point
        first) and the left and right widths are swapped.
    smoothing : float
        Smoothing wavelength, m (default ``CSV_SMOOTHING``).
    step : float
        Output grid step, m.
    name : str, optional
        Track name (default: the file name without extension).
    allow_self_crossing : bool
        Accept a centreline that crosses itself.
    """
    path = Path(path)
    x, y, wr, wl = read_tumftm_csv(path)
    if reverse:
        order = np.r_[0, np.arange(x.size - 1, 0, -1)] if closed else np.arange(x.size)[::-1]
        x, y, wr, wl = x[order], y[order], wl[order], wr[order]
    return track_from_centreline(
        x,
        y,
        wr,
        wl,
        closed=closed,
        smoothing=smoothing,
        step=step,
        name=name or path.stem,
        source=_where(path),
        allow_self_crossing=allow_self_crossing,
    )


# ---------------------------------------------------------------------------------------------
# Logged speed and lateral acceleration (thesis Sec 4.2.1, Eq 4.51)
# ---------------------------------------------------------------------------------------------


def cheby2_lowpass(
    values: np.ndarray,
    spacing: float,
    *,
    order: int = LOGGED_FILTER_ORDER,
    attenuation_db: float = LOGGED_ATTENUATION_DB,
    stopband_wavelength: float = LOGGED_STOPBAND_WAVELENGTH,
    periodic: bool = False,
    source: str = "logged data",
) -> np.ndarray:
    """Zero-phase Chebyshev type II low-pass filter of a signal sampled every ``spacing`` m.

    ``scipy.signal.cheby2(order, attenuation_db, 1 / stopband_wavelength)`` (stopband edge as a
    spatial frequency, 1/m) applied forwards and backwards by ``sosfiltfilt``, so the
    attenuation beyond the edge is at least ``2 * attenuation_db`` and the phase lag is zero.
    A periodic signal (closed lap) is padded with its own wrapped copies.
    """
    nyquist = 0.5 / spacing
    edge = 1.0 / stopband_wavelength
    if edge >= nyquist:
        raise TrackError(
            f"{source}: stopband_wavelength {stopband_wavelength:g} m must exceed twice the "
            f"sample spacing ({2 * spacing:.3g} m)"
        )
    sos = signal.cheby2(order, attenuation_db, edge / nyquist, btype="low", output="sos")
    v = np.asarray(values, dtype=float)
    if periodic:
        core = v[:-1]
        reps = max(1, math.ceil(6 * stopband_wavelength / spacing / core.size))
        ext = np.concatenate([core] * (2 * reps + 1) + [core[:1]])
        out = signal.sosfiltfilt(sos, ext)
        start = reps * core.size
        return out[start : start + v.size]
    padlen = min(v.size - 1, 3 * (2 * len(sos) + 1), max(3, v.size // 2))
    return signal.sosfiltfilt(sos, v, padlen=padlen)


def read_logged_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read logged data: a header row naming the columns, then numbers.

    Lines starting with ``#`` are comments.  The columns are ``speed_m_s`` (U, m/s),
    ``ay_m_s2`` (lateral acceleration, m/s^2) and either ``time_s`` (s) or ``distance_m`` (m);
    other columns are ignored.  Returns a dict with the keys ``speed``, ``ay`` and ``time`` or
    ``distance``.
    """
    path = Path(path)
    where = _where(path)
    if not path.exists():
        raise TrackError(f"{where}: file not found")
    text_lines = _text_lines(path, where)
    lines = [
        (no, ln.strip())
        for no, ln in enumerate(text_lines, start=1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise TrackError(f"{where}: no header row and no data")
    header = [h.strip() for h in lines[0][1].split(",")]
    cols = {h: i for i, h in enumerate(header)}
    missing = [c for c in ("speed_m_s", "ay_m_s2") if c not in cols]
    have_t, have_d = "time_s" in cols, "distance_m" in cols
    if missing or have_t == have_d:
        need = "'speed_m_s', 'ay_m_s2' and one of 'time_s' or 'distance_m'"
        raise TrackError(
            f"{where}: line {lines[0][0]}: the header must name the columns {need}, "
            f"got {lines[0][1]!r}"
        )
    rows = []
    for no, text in lines[1:]:
        parts = text.split(",")
        if len(parts) != len(header):
            raise TrackError(
                f"{where}: line {no}: expected {len(header)} comma-separated values, "
                f"got {len(parts)}"
            )
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise TrackError(f"{where}: line {no}: not a number in '{text}'") from None
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    out = {"speed": data[:, cols["speed_m_s"]], "ay": data[:, cols["ay_m_s2"]]}
    if have_t:
        out["time"] = data[:, cols["time_s"]]
    else:
        out["distance"] = data[:, cols["distance_m"]]
    return out


def track_from_logged(
    *,
    speed: np.ndarray,
    ay: np.ndarray,
    time: np.ndarray | None = None,
    distance: np.ndarray | None = None,
    width_left: float,
    width_right: float,
    closed: bool = False,
    step: float = DEFAULT_STEP,
    ay_positive: Literal["right", "left"] = "right",
    filter_order: int = LOGGED_FILTER_ORDER,
    attenuation_db: float = LOGGED_ATTENUATION_DB,
    stopband_wavelength: float = LOGGED_STOPBAND_WAVELENGTH,
    name: str = "logged",
    source: str = "",
    allow_self_crossing: bool = False,
) -> Track:
    """Reconstruct a driven line from logged speed and lateral acceleration (thesis Sec 4.2.1).

    Steps: (1) distance d = cumulative trapezoid of U dt when only time is given; (2) U and a_y
    are linearly resampled onto a uniform distance grid at the log's median spacing; (3) both
    are low-pass filtered by :func:`cheby2_lowpass` (zero phase, distance domain); (4) kappa =
    a_y / U**2 (thesis Eq 4.51: a point mass without side slip); (5) kappa is resampled to
    ``step`` and integrated into a line by :func:`track_from_curvature` (a closed lap is closed
    as described there; it may miss by at most 5 % of its length and 30 deg).

    Parameters
    ----------
    speed : array_like
        U, m/s (> 0).
    ay : array_like
        Lateral acceleration, m/s^2, positive to the right (SAE) unless ``ay_positive='left'``.
    time, distance : array_like
        Exactly one: sample times (s) or distances (m), strictly increasing.
    width_left, width_right : float
        Constant half-widths, m.
    closed : bool
        The log covers exactly one lap.
    step : float
        Output grid step, m.
    ay_positive : {'right', 'left'}
        Sign convention of ``ay`` in the log.
    filter_order, attenuation_db, stopband_wavelength : int, float, float
        Chebyshev II order, stopband attenuation (dB) and stopband-edge wavelength (m).
    name, source : str
        Track name and what to name in error messages (the file).
    allow_self_crossing : bool
        Accept a reconstructed line that crosses itself.
    """
    where = source or name
    U = np.asarray(speed, dtype=float)
    a_y = np.asarray(ay, dtype=float)
    if (time is None) == (distance is None):
        raise TrackError(f"{where}: give exactly one of time or distance")
    ind = np.asarray(time if time is not None else distance, dtype=float)
    label = "time" if time is not None else "distance"
    if not (U.shape == a_y.shape == ind.shape) or U.ndim != 1:
        raise TrackError(f"{where}: speed, ay and {label} must be 1-D arrays of one length")
    if U.size < MIN_POINTS:
        raise TrackError(f"{where}: too few samples: {U.size} (at least {MIN_POINTS} needed)")
    for key, arr in (("speed", U), ("ay", a_y), (label, ind)):
        if not np.all(np.isfinite(arr)):
            i = int(np.argmax(~np.isfinite(arr)))
            raise TrackError(f"{where}: sample {i}: {key} is NaN or infinite")
    if np.any(U <= 0):
        i = int(np.argmax(U <= 0))
        raise TrackError(
            f"{where}: sample {i}: speed must be > 0 m/s (curvature a_y/U^2 needs motion), "
            f"got {U[i]:g}"
        )
    if np.any(np.diff(ind) <= 0):
        i = int(np.argmax(np.diff(ind) <= 0)) + 1
        raise TrackError(
            f"{where}: sample {i}: {label} must increase strictly, got {ind[i]:g} after "
            f"{ind[i - 1]:g}"
        )
    if ay_positive not in ("right", "left"):
        raise TrackError(f"{where}: ay_positive must be 'right' or 'left', got {ay_positive!r}")
    if not step > 0:
        raise TrackError(f"{where}: step must be > 0, got {step}", key="step")
    if time is not None:
        d = np.r_[0.0, np.cumsum(0.5 * (U[1:] + U[:-1]) * np.diff(ind))]
    else:
        d = ind - ind[0]
    total = float(d[-1])
    if not math.isfinite(total):
        raise TrackError(f"{where}: the logged distance is not finite")
    _check_length(total, where, "logged line")
    _check_step(total, step, where)
    h = float(np.median(np.diff(d)))
    nfine = max(MIN_POINTS, round(total / h))
    sf = np.linspace(0.0, total, nfine + 1)
    hf = total / nfine
    Uf = np.interp(sf, d, U)
    ayf = np.interp(sf, d, a_y)
    if closed:
        Uf[-1] = Uf[0] = 0.5 * (Uf[0] + Uf[-1])
        ayf[-1] = ayf[0] = 0.5 * (ayf[0] + ayf[-1])
    kw = dict(
        order=filter_order,
        attenuation_db=attenuation_db,
        stopband_wavelength=stopband_wavelength,
        periodic=closed,
        source=where,
    )
    U_filt = cheby2_lowpass(Uf, hf, **kw)
    ay_filt = cheby2_lowpass(ayf, hf, **kw)
    if np.any(U_filt <= 0):
        raise TrackError(f"{where}: the filtered speed is not positive everywhere")
    kappa_f = ay_filt / U_filt**2  # thesis Eq 4.51
    if ay_positive == "left":
        kappa_f = -kappa_f
    s = _uniform_grid(total, step)
    kappa = np.interp(s, sf, kappa_f)
    track = track_from_curvature(
        s,
        kappa,
        width_left=width_left,
        width_right=width_right,
        closed=closed,
        name=name,
        max_gap=_LOGGED_MAX_GAP_FRACTION * total if closed else None,
        max_turn_error=_LOGGED_MAX_TURN_ERROR if closed else None,
        source=where,
    )
    if not allow_self_crossing:
        _check_crossing(track, where)
    return track


def track_from_logged_csv(
    path: str | Path,
    *,
    width_left: float,
    width_right: float,
    closed: bool = False,
    step: float = DEFAULT_STEP,
    ay_positive: Literal["right", "left"] = "right",
    filter_order: int = LOGGED_FILTER_ORDER,
    attenuation_db: float = LOGGED_ATTENUATION_DB,
    stopband_wavelength: float = LOGGED_STOPBAND_WAVELENGTH,
    name: str | None = None,
    allow_self_crossing: bool = False,
) -> Track:
    """:func:`track_from_logged` on a file read by :func:`read_logged_csv`."""
    path = Path(path)
    data = read_logged_csv(path)
    return track_from_logged(
        **data,
        width_left=width_left,
        width_right=width_right,
        closed=closed,
        step=step,
        ay_positive=ay_positive,
        filter_order=filter_order,
        attenuation_db=attenuation_db,
        stopband_wavelength=stopband_wavelength,
        name=name or path.stem,
        source=_where(path),
        allow_self_crossing=allow_self_crossing,
    )
