"""QSS lap time from a GG-V map along a fixed line (thesis Sec 5.3, Sec 1.3.1).

The speed limit of every point is the highest speed whose peak lateral acceleration can hold
the local curvature (``U^2 |kappa| <= ay_peak(U)``); the profile is the minimum of that limit,
a forward pass that accelerates as hard as the envelope allows at the local lateral
acceleration, and a backward pass that brakes as hard as it allows.  On a closed circuit the
passes start at the slowest apex so that the profile is periodic; on an open track the start
speed is given (or left at the limit) and the finish is free.

A road friction profile λ(s) relative to the map's friction scales the map about its origin at
each point: the limits there are ``λ ax(U, ay / λ)`` and ``λ ay_peak(U)`` (so a wet sector
lowers the cornering, braking and traction limits only there; where the power limit or the
drag bounds the dry map this is the tyre-limited approximation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lsd_ocp.qss.envelope import GGVMap

#: Most secant iterations of the implicit backward (braking) step.
_BACKWARD_ITERATIONS = 12


@dataclass(frozen=True)
class QSSLap:
    """A QSS speed profile: arrays over distance ``s`` (m)."""

    s: np.ndarray
    t: np.ndarray  # s
    U: np.ndarray  # m/s
    ax: np.ndarray  # m/s^2, tangential
    ay: np.ndarray  # m/s^2, U^2 kappa (positive in right-hand turns, SAE)
    kappa: np.ndarray  # 1/m
    U_limit: np.ndarray  # m/s, the cornering speed limit
    lap_time: float  # s
    closed: bool
    outside_map: int  # points whose speed lies outside the map's speed range


def cornering_limit(ggv: GGVMap, kappa: np.ndarray, n_grid: int = 400) -> np.ndarray:
    """Largest speed with ``U^2 |kappa| <= ay_peak(U)`` at each point (m/s).

    Found on a fine speed grid spanning the map, refined linearly between grid points; where
    even the map's top speed is feasible (straights) the top speed is returned.
    """
    v = np.linspace(ggv.speeds[0], ggv.speeds[-1], n_grid)
    ayp = ggv.ay_peak(v)
    k = np.abs(np.asarray(kappa, dtype=float))[:, None]
    g = ayp[None, :] - v[None, :] ** 2 * k  # >= 0 where feasible; decreasing in v for k > 0
    feasible = g >= 0
    out = np.full(k.shape[0], v[-1])
    infeasible_top = ~feasible[:, -1]
    if np.any(infeasible_top):
        idx = np.where(infeasible_top)[0]
        # last feasible grid speed; if none, the curve is too tight even at the lowest speed
        last = feasible.shape[1] - 1 - np.argmax(feasible[idx, ::-1], axis=1)
        none = ~feasible[idx].any(axis=1)
        last = np.clip(last, 0, len(v) - 2)
        g0, g1 = g[idx, last], g[idx, last + 1]
        frac = np.clip(g0 / np.where(g0 - g1 == 0, 1.0, g0 - g1), 0.0, 1.0)
        lim = v[last] + frac * (v[last + 1] - v[last])
        # tighter than the lowest-speed envelope allows: extrapolate with its peak
        lim[none] = np.sqrt(ayp[0] / k[idx[none], 0])
        out[idx] = lim
    return out


def _passes(
    ggv: GGVMap, ds: np.ndarray, kappa: np.ndarray, vlim: np.ndarray, v_start: float | None,
    lam: np.ndarray,
) -> np.ndarray:
    n = len(kappa)
    table = ggv.table().limits
    lam = lam.tolist()
    kappa = (np.asarray(kappa) / np.asarray(lam)).tolist()  # the map's ay / λ: kappa / λ

    def limits(v: float, ay_map: float, k: int) -> tuple[float, float]:
        hi, lo = table(v, ay_map)
        return lam[k] * hi, lam[k] * lo

    ds = ds.tolist()
    vlim = vlim.tolist()
    fwd = list(vlim)
    if v_start is not None:
        fwd[0] = min(v_start, vlim[0])
    for k in range(n - 1):
        hi, _ = limits(fwd[k], fwd[k] ** 2 * kappa[k], k)
        fwd[k + 1] = min(vlim[k + 1], math.sqrt(max(fwd[k] ** 2 + 2.0 * hi * ds[k], 0.0)))
    bwd = list(vlim)
    for k in range(n - 1, 0, -1):
        # Implicit in the unknown start speed, so that the segment's deceleration is one the
        # envelope allows at the point where the segment starts (as in the forward pass).
        def step(v: float, k: int = k) -> float:
            _, lo = limits(v, v**2 * kappa[k - 1], k - 1)
            return min(vlim[k - 1], math.sqrt(max(bwd[k] ** 2 - 2.0 * lo * ds[k - 1], 0.0)))

        v0, v1 = bwd[k], step(bwd[k])
        g0, g1 = v0 - v1, v1 - step(v1)
        for _ in range(_BACKWARD_ITERATIONS):  # secant iterations on g(v) = v - step(v)
            if abs(g1) < 1e-9 or g1 == g0:
                break
            v0, v1 = v1, max(v1 - g1 * (v1 - v0) / (g1 - g0), 0.0)
            g0, g1 = g1, v1 - step(v1)
        v = v1
        bwd[k - 1] = v
    return np.minimum(np.asarray(fwd), np.asarray(bwd))


def qss_lap(
    ggv: GGVMap, s: np.ndarray, kappa: np.ndarray, *, closed: bool, v_start: float | None = None,
    friction: np.ndarray | None = None,
) -> QSSLap:
    """Speed profile and lap time along ``s`` with curvature ``kappa``.

    Parameters
    ----------
    ggv : the GG-V map.
    s, kappa : distance (m, increasing) and curvature (1/m) of the line, sampled.
    closed : a closed circuit (periodic profile) or an open point-to-point track.
    v_start : open tracks only: the speed at ``s[0]`` (m/s); ``None`` starts at the limit.
    friction : road friction scale at each point relative to the map's (positive, [-]);
        ``None``: 1 everywhere (the map as it is).
    """
    s = np.asarray(s, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    if s.ndim != 1 or len(s) < 3 or len(kappa) != len(s) or np.any(np.diff(s) <= 0):
        raise ValueError("s must be increasing with at least 3 points, kappa of the same length")
    lam = np.ones_like(s) if friction is None else np.asarray(friction, dtype=float)
    if lam.shape != s.shape or not np.all(np.isfinite(lam) & (lam > 0)):
        raise ValueError("friction must be positive and finite, one value per point of s")
    ds = np.diff(s)
    vlim = cornering_limit(ggv, kappa / lam)  # U^2 |kappa| <= λ ay_peak(U)
    if closed:
        # start at the slowest apex: its speed is known, so one forward/backward sweep over the
        # rotated lap (plus the closing segment) is periodic.
        k0 = int(np.argmin(vlim))
        order = np.r_[np.arange(k0, len(s)), np.arange(0, k0 + 1)]
        ds_closed = np.r_[ds, ds.mean()]  # closing segment from the last point to the first
        ds_rot = ds_closed[order[:-1]]
        v_rot = _passes(ggv, ds_rot, kappa[order], vlim[order], v_start=float(vlim[k0]),
                        lam=lam[order])
        U = np.empty_like(s)
        U[order[:-1]] = v_rot[:-1]
        seg = ds_closed
        U_next = np.r_[U[1:], U[0]]
    else:
        U = _passes(ggv, ds, kappa, vlim, v_start, lam)
        seg = ds
        U_next = U[1:]
    U_here = U if closed else U[:-1]
    dt = 2.0 * seg / (U_here + U_next)
    ax_seg = (U_next**2 - U_here**2) / (2.0 * seg)
    ax = np.r_[ax_seg, ax_seg[-1]] if not closed else ax_seg
    t = np.r_[0.0, np.cumsum(dt)[: len(s) - 1]]
    outside = int(np.sum((U < ggv.speeds[0] - 1e-9) | (U > ggv.speeds[-1] + 1e-9)))
    return QSSLap(
        s=s,
        t=t,
        U=U,
        ax=ax,
        ay=U**2 * kappa,
        kappa=kappa,
        U_limit=vlim,
        lap_time=float(np.sum(dt)),
        closed=closed,
        outside_map=outside,
    )
