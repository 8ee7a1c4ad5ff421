"""The driver model of thesis Sec 4.1.11 (Eq 4.47-4.50): preview steer, PI speed control with
slip saturation.  It runs at a fixed sample time on numbers (a zero-order-hold controller), not
inside the integrated model.

Frames: the path and the car's position are in the track frame of :class:`lsd_ocp.track.Track`
(x, y with z up; heading psi clockwise from +x, so the car's forward unit vector is
(cos psi, -sin psi) and its right (SAE +y) unit vector is (-sin psi, -cos psi)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def slip_saturation(kappa, slip_limit: float, gain: float):
    """Eq 4.49: ``S = 0.5 sin(atan(gain (kappa_nl - |kappa|))) + 0.5`` for each wheel [-].

    S is 1 below the usable slip ``kappa_nl`` and falls to 0 beyond it.  The thesis prints
    ``kappa - kappa_nl``, which would switch the speed error *on* only beyond the limit; the
    sign is read as the text describes (back off when the slip exceeds the optimum).  ``sin(atan
    y) = y / sqrt(1 + y^2)``.
    """
    y = gain * (slip_limit - np.abs(np.asarray(kappa, dtype=float)))
    return 0.5 * y / np.sqrt(1.0 + y * y) + 0.5


class PathFollower:
    """Nearest-point queries on a track centreline (local search around the last match)."""

    def __init__(self, track):
        self.track = track
        self.s, self.x, self.y = track.s, track.x, track.y
        self.psi = track.heading
        self.closed = bool(track.closed)
        self.L = float(track.length)
        self.ds = float(track.s[1] - track.s[0])

    def project(self, px: float, py: float, s_guess: float, window: float = 60.0) -> float:
        """Arclength of the centreline point nearest to (px, py), searched within
        ``s_guess -/+ window``, refined on the segment."""
        n = len(self.s)
        k0 = round(s_guess / self.ds)
        half = int(window / self.ds) + 1
        ks = np.arange(k0 - half, k0 + half + 1)
        if self.closed:
            ks = np.mod(ks, n - 1)
        else:
            ks = np.clip(ks, 0, n - 1)
        d2 = (self.x[ks] - px) ** 2 + (self.y[ks] - py) ** 2
        k = int(ks[int(np.argmin(d2))])
        k_next = (k + 1) % (n - 1) if self.closed else min(k + 1, n - 1)
        ex, ey = self.x[k_next] - self.x[k], self.y[k_next] - self.y[k]
        seg2 = ex * ex + ey * ey
        t = 0.0 if seg2 == 0 else float(np.clip(((px - self.x[k]) * ex + (py - self.y[k]) * ey)
                                                / seg2, -1.0, 1.0))
        s = self.s[k] + t * self.ds
        # unwrap towards the guess (laps on a closed track)
        if self.closed:
            s += self.L * np.round((s_guess - s) / self.L)
        return float(s)

    def point(self, s: float) -> tuple[float, float, float]:
        """(x, y, heading) of the centreline at arclength ``s`` (periodic when closed)."""
        sw = np.mod(s, self.L) if self.closed else float(np.clip(s, 0.0, self.L))
        return (float(np.interp(sw, self.s, self.x)), float(np.interp(sw, self.s, self.y)),
                float(self.track.heading_at(sw)))


@dataclass
class Driver:
    """Preview steer (Eq 4.47) and PI speed control with slip saturation (Eq 4.48-4.50).

    ``settings`` is a :class:`~lsd_ocp.config.manoeuvre.DriverSettings`; ``wheelbase`` [m] and
    ``max_steer`` [rad] come from the car.
    """

    settings: object
    path: PathFollower
    wheelbase: float
    max_steer: float
    integral: float = 0.0
    s_car: float = 0.0
    preview_s: list[float] = field(default_factory=list)

    def steer(self, X: float, Y: float, psi: float, U: float) -> tuple[float, dict]:
        """Road-wheel steer [rad] and the errors it used."""
        st = self.settings
        fwd = np.array([np.cos(psi), -np.sin(psi)])
        right = np.array([-np.sin(psi), -np.cos(psi)])
        self.s_car = self.path.project(X, Y, self.s_car)
        x_p, y_p, psi_p = self.path.point(self.s_car)
        offset = float((X - x_p) * -np.sin(psi_p) + (Y - y_p) * -np.cos(psi_p))
        e_psi = float(np.angle(np.exp(1j * (psi_p - psi))))
        if not self.preview_s:
            self.preview_s = [self.s_car] * len(st.preview_times)
        delta = st.heading_gain * e_psi
        errors = []
        for i, (t, w) in enumerate(zip(st.preview_times, st.preview_weights, strict=True)):
            d = max(U * t, st.min_preview)
            P = np.array([X, Y]) + d * fwd
            s_i = self.path.project(P[0], P[1], max(self.preview_s[i], self.s_car + 0.5 * d))
            self.preview_s[i] = s_i
            qx, qy, _ = self.path.point(s_i)
            e_i = float(np.dot(np.array([qx, qy]) - P, right))
            errors.append(e_i)
            delta += w * 2.0 * self.wheelbase / (d * d) * e_i
        delta = float(np.clip(delta, -self.max_steer, self.max_steer))
        return delta, {"e_psi": e_psi, "e_lat": errors[0], "s": self.s_car, "offset": offset}

    def throttle_brake(self, U_target: float, U: float, kappa, dt: float) -> tuple[float, float]:
        """(u_tb in [-1, 1], speed error e_v) of Eq 4.48-4.50; the integral stops while the
        output saturates (anti-windup)."""
        st = self.settings
        e_v = (U_target - U) * float(np.prod(slip_saturation(kappa, st.slip_limit,
                                                             st.slip_gain)))
        u = st.speed_kp * e_v + st.speed_ki * (self.integral + e_v * dt)
        if -1.0 < u < 1.0:
            self.integral += e_v * dt
        return float(np.clip(u, -1.0, 1.0)), e_v
