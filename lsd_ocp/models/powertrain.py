"""Powertrain models: engine torque map, smooth gearbox, brakes and the differential input torque.

Thesis Sec 3.1 (Eq 3.1-3.4), Sec 4.1.3-4.1.6 and 4.1.8 (Eq 4.12-4.33).  Every model is a pure
function of CasADi symbols (SX, MX or floats) with numeric parameters; :func:`build_powertrain`
wraps them once in a named :class:`casadi.Function`.  Where a model is smoothed for the
optimiser, the exact piecewise form sits beside it (``*_exact``, plain numpy) so that tests can
compare the two.

Sign conventions (SAE, see ``docs/vehicle.md``): wheel speeds ``omega_n`` [rad/s] are positive
when rolling forward; drive torques are positive forward; brake torques ``T_b,n`` [Nm] are
reported as non-negative magnitudes that *oppose* the wheel's rotation; the differential input
torque ``T_in`` [Nm] is positive on drive (engine torque x overall ratio) and negative on coast
(minus the driven-axle brake torque).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

from lsd_ocp.smooth import atan_step, smooth_max, smooth_min, smooth_sign

#: Width of the smooth clamp of the engine speed into the torque table's range, rad/s
#: (10 rad/s is about 95 rpm, small against the 1000-7500 rpm table).
EPS_OMEGA_E = 10.0
#: Wheel-speed width of the smooth direction factor tanh(omega / EPS_OMEGA_BRAKE) that makes
#: each brake torque oppose its wheel's rotation, rad/s (0.5 rad/s is 0.15 m/s at R = 0.3 m,
#: so the factor is 1 to machine precision at any rolling speed above 6 m/s).
EPS_OMEGA_BRAKE = 0.5

__all__ = [
    "EPS_OMEGA_BRAKE",
    "EPS_OMEGA_E",
    "Powertrain",
    "TorqueSpline",
    "brake_torques",
    "brake_torques_exact",
    "build_powertrain",
    "diff_input_torque",
    "driven_axle_accelerations",
    "engine_speed",
    "engine_torque",
    "gear_ratio",
    "gear_ratio_exact",
    "powertrain_params",
    "smooth_clamp",
]


# --------------------------------------------------------------------------------------------
# Engine
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TorqueSpline:
    """Natural cubic spline through a full-load torque table, written with CasADi operations.

    The spline is C2.  It is stored in truncated-power form,
    ``T(w) = p_0(w - w_0) + sum_k c_k * max(w - w_k, 0)**3`` over the interior knots, which is an
    exact re-writing of the piecewise cubic (the segments differ only in their cubic term) and
    needs no branch: ``fmax(., 0)**3`` is twice continuously differentiable.

    Attributes
    ----------
    knots : tuple of float
        Engine speeds w_k of the table [rad/s], strictly increasing.
    values : tuple of float
        Full-load torques at the knots [Nm].
    """

    knots: tuple[float, ...]
    values: tuple[float, ...]

    @classmethod
    def from_table(cls, speed: Sequence[float], torque: Sequence[float]) -> TorqueSpline:
        """Build from engine speeds [rad/s] and full-load torques [Nm]."""
        return cls(tuple(float(w) for w in speed), tuple(float(t) for t in torque))

    def _scipy(self) -> CubicSpline:
        return CubicSpline(np.asarray(self.knots), np.asarray(self.values), bc_type="natural")

    def __call__(self, omega):
        """Full-load torque T_full(omega) [Nm] at engine speed ``omega`` [rad/s] (symbolic)."""
        cs = self._scipy()
        coef = cs.c  # shape (4, n_segments): cubic, quadratic, linear, constant per segment
        w0 = self.knots[0]
        dw = omega - w0
        out = coef[3, 0] + dw * (coef[2, 0] + dw * (coef[1, 0] + dw * coef[0, 0]))
        for k in range(1, len(self.knots) - 1):
            jump = float(coef[0, k] - coef[0, k - 1])
            out = out + jump * ca.fmax(omega - self.knots[k], 0.0) ** 3
        return out

    def exact(self, omega: np.ndarray | float) -> np.ndarray:
        """The same spline evaluated piecewise by scipy (for tests) [Nm]."""
        return self._scipy()(np.asarray(omega, dtype=float))


def smooth_clamp(x, lo: float, hi: float, eps: float):
    """Smooth clamp of ``x`` into ``[lo, hi]``: ``smooth_min(smooth_max(x, lo), hi)``.

    Exact clamp as ``eps -> 0``; the error is at most ``eps / 2`` near the bounds.
    """
    return smooth_min(smooth_max(x, lo, eps), hi, eps)


def engine_speed(omega_left, omega_right, G_r):
    """Engine speed from the driven wheels, Eq 4.13.

    ``omega_e = G_r (omega_left + omega_right) / 2`` [rad/s], with ``omega_left``,
    ``omega_right`` the driven wheels' speeds [rad/s] and ``G_r`` the overall ratio [-].
    """
    return G_r * (omega_left + omega_right) / 2.0


def engine_torque(throttle, omega_e, curve: TorqueSpline, omega_lo: float, omega_hi: float,
                  eps: float = EPS_OMEGA_E):
    """Engine crank torque ``T_e = throttle * T_full(omega_e)`` [Nm] (Sec 4.1.3).

    Parameters
    ----------
    throttle : symbol
        Throttle position in [0, 1] [-].
    omega_e : symbol
        Engine speed [rad/s]; smoothly clamped into ``[omega_lo, omega_hi]`` before the table
        look-up, so the torque is held at the end values outside the modelled range.
    curve : TorqueSpline
        Full-load torque curve.
    omega_lo, omega_hi : float
        Modelled engine-speed range [rad/s].
    eps : float
        Width of the smooth clamp [rad/s].

    Notes
    -----
    No overrun (engine braking) torque is modelled: with the throttle closed the engine gives
    zero torque, and on coast the differential's input is the driven-axle brake torque
    (Eq 3.3-3.4), see :func:`diff_input_torque`.
    """
    w = smooth_clamp(omega_e, omega_lo, omega_hi, eps)
    return throttle * curve(w)


# --------------------------------------------------------------------------------------------
# Gearbox
# --------------------------------------------------------------------------------------------
def gear_ratio(U, ratios: Sequence[float], shift_speeds: Sequence[float], shift_gain: float):
    """Smooth speed-scheduled overall gear ratio, Eq 4.14.

    ``G_r = G_1 + sum_m (G_{m+1} - G_m) * 0.5 (1 + sin(atan(k (U - U_{g,m}))))`` [-], with ``U``
    the vehicle speed [m/s], ``G_m`` the overall ratios (gearbox x final drive) [-],
    ``U_{g,m}`` the shift speeds [m/s] and ``k`` = ``shift_gain`` [s/m] (10 in the thesis).
    """
    out = ratios[0]
    for m, u_g in enumerate(shift_speeds):
        out = out + (ratios[m + 1] - ratios[m]) * atan_step(U - u_g, shift_gain)
    return out


def gear_ratio_exact(U: np.ndarray | float, ratios: Sequence[float],
                     shift_speeds: Sequence[float]) -> np.ndarray:
    """Piecewise-constant gear ratio that Eq 4.14 smooths: gear m for U_{g,m-1} <= U < U_{g,m}."""
    idx = np.searchsorted(np.asarray(shift_speeds, dtype=float), np.asarray(U, dtype=float),
                          side="right")
    return np.asarray(ratios, dtype=float)[idx]


# --------------------------------------------------------------------------------------------
# Brakes
# --------------------------------------------------------------------------------------------
def brake_torques(brake, omega, T_bmax: float, front_bias: float, eps: float = EPS_OMEGA_BRAKE):
    """Brake torque at each wheel, Eq 4.15-4.17, opposing the wheel's rotation.

    ``T_brake = brake * T_bmax``; ``T_bf = B_f T_brake`` and ``T_br = (1 - B_f) T_brake``, each
    split equally left/right.  Each torque is multiplied by ``tanh(omega_n / eps)`` so that it
    opposes the rotation smoothly (regularised Coulomb friction; a locked wheel settles at a tiny
    speed where the brake balances the tyre).

    Parameters
    ----------
    brake : symbol
        Brake pedal in [0, 1] [-] (the thesis' ``-u_tb`` when ``u_tb < 0``).
    omega : sequence of 4 symbols
        Wheel speeds omega_1..omega_4 [rad/s] (FL, FR, RL, RR).
    T_bmax : float
        Total maximum brake torque [Nm].
    front_bias : float
        Front brake balance B_f [-].
    eps : float
        Wheel-speed width of the direction factor [rad/s].

    Returns
    -------
    list of 4 symbols
        Signed brake torques T_b,n [Nm] in the sense that opposes forward rotation
        (positive for a forward-rolling wheel; they enter ``J_w omega_dot = ... - T_b,n``).
    """
    T_brake = brake * T_bmax
    per_wheel = [front_bias * T_brake / 2.0] * 2 + [(1.0 - front_bias) * T_brake / 2.0] * 2
    return [tb * smooth_sign(w, eps) for tb, w in zip(per_wheel, omega, strict=True)]


def brake_torques_exact(brake: float, omega: Sequence[float], T_bmax: float,
                        front_bias: float) -> np.ndarray:
    """Exact form of :func:`brake_torques`: ``T_b,n * sign(omega_n)`` [Nm]."""
    T_brake = brake * T_bmax
    per_wheel = np.array([front_bias / 2.0] * 2 + [(1.0 - front_bias) / 2.0] * 2) * T_brake
    return per_wheel * np.sign(np.asarray(omega, dtype=float))


# --------------------------------------------------------------------------------------------
# Differential input and driven-axle dynamics
# --------------------------------------------------------------------------------------------
def diff_input_torque(T_e, G_r, T_b_left, T_b_right):
    """Signed differential input torque for the locking law, Sec 3.1 Eq 3.1-3.4 [Nm].

    ``T_in = T_e G_r - (T_b,left + T_b,right)``: the engine torque through the overall ratio on
    drive (Eq 3.2), minus the driven-axle brake torque on coast (Eq 3.4, with lsd-ocp's sign:
    negative on coast so that the differential selects its coast ramps).
    """
    return T_e * G_r - (T_b_left + T_b_right)


def driven_axle_accelerations(T_e, G_r, T_bias, Fx_left, Fx_right, T_b_left, T_b_right,
                              R: float, J_w: float, J_e: float):
    """Exact solution of the driven wheels' coupled equations, Eq 4.18-4.30.

    With ``T_d = T_e G_r - J_e G_r^2 (omega_dot_L + omega_dot_R) / 2`` (Eq 4.20),
    ``T_L = T_d / 2 + T_bias / 2`` and ``T_R = T_d / 2 - T_bias / 2`` (Eq 4.22-4.23 written with
    lsd-ocp's ``T_bias = T_L - T_R``), and ``J_w omega_dot_n = T_n - F_xn R - T_bn``
    (Eq 4.25-4.26), the sum and difference of the two wheel equations decouple:

    ``omega_dot_L + omega_dot_R = (T_e G_r - (F_xL + F_xR) R - T_bL - T_bR) / (J_w + J_e G_r^2/2)``

    ``omega_dot_L - omega_dot_R = (T_bias - (F_xL - F_xR) R - (T_bL - T_bR)) / J_w``

    which is Eq 4.29-4.30 in closed form.

    Parameters
    ----------
    T_e : symbol
        Engine torque [Nm].
    G_r : symbol
        Overall gear ratio [-].
    T_bias : symbol
        Bias torque ``T_L - T_R`` [Nm].
    Fx_left, Fx_right : symbol
        Longitudinal tyre forces of the driven wheels [N].
    T_b_left, T_b_right : symbol
        Brake torques of the driven wheels (opposing rotation) [Nm].
    R : float
        Rolling radius of the driven wheels [m].
    J_w, J_e : float
        Wheel and engine inertias [kg m^2].

    Returns
    -------
    tuple
        ``(omega_dot_L, omega_dot_R, T_L, T_R, T_d)``: wheel accelerations [rad/s^2], wheel drive
        torques [Nm] and the torque through the differential [Nm].
    """
    J_eq = J_e * G_r * G_r
    s = (T_e * G_r - (Fx_left + Fx_right) * R - T_b_left - T_b_right) / (J_w + J_eq / 2.0)
    d = (T_bias - (Fx_left - Fx_right) * R - (T_b_left - T_b_right)) / J_w
    T_d = T_e * G_r - J_eq * s / 2.0
    return (s + d) / 2.0, (s - d) / 2.0, T_d / 2.0 + T_bias / 2.0, T_d / 2.0 - T_bias / 2.0, T_d


# --------------------------------------------------------------------------------------------
# Parameters and factory
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Powertrain:
    """Numeric powertrain parameters (SI) taken from a car config.

    Attributes
    ----------
    layout : str
        ``"rwd"`` or ``"fwd"``.
    curve : TorqueSpline
        Full-load torque curve [rad/s -> Nm].
    omega_lo, omega_hi : float
        Modelled engine-speed range [rad/s]: the table range intersected with idle..rev limit.
    ratios, shift_speeds : tuple of float
        Overall ratios [-] and shift speeds [m/s] (Eq 4.14).
    shift_gain : float
        Eq 4.14 step gain [s/m].
    J_e : float
        Engine inertia [kg m^2].
    T_bmax : float
        Total maximum brake torque [Nm].
    front_bias : float
        Brake balance B_f [-].
    """

    layout: str
    curve: TorqueSpline
    omega_lo: float
    omega_hi: float
    ratios: tuple[float, ...]
    shift_speeds: tuple[float, ...]
    shift_gain: float
    J_e: float
    T_bmax: float
    front_bias: float

    @property
    def driven(self) -> tuple[int, int]:
        """Zero-based indices (left, right) of the driven wheels."""
        return (2, 3) if self.layout == "rwd" else (0, 1)


def powertrain_params(car) -> Powertrain:
    """Collect the SI powertrain parameters of a :class:`~lsd_ocp.config.car.CarConfig`."""
    dt = car.drivetrain
    eng = dt.engine
    rpm = 2.0 * np.pi / 60.0
    speed = [w * rpm for w in eng.torque_curve.speed_rpm]
    lo = max(speed[0], eng.idle_speed)
    hi = min(speed[-1], eng.max_speed)
    if hi <= lo:
        raise ValueError(
            f"engine speed range is empty: torque table {speed[0]:.1f}-{speed[-1]:.1f} rad/s, "
            f"idle {eng.idle_speed:.1f} rad/s, rev limit {eng.max_speed:.1f} rad/s"
        )
    return Powertrain(
        layout=dt.layout,
        curve=TorqueSpline.from_table(speed, eng.torque_curve.torque),
        omega_lo=lo,
        omega_hi=hi,
        ratios=tuple(dt.gearbox.ratios),
        shift_speeds=tuple(dt.gearbox.shift_speeds),
        shift_gain=dt.gearbox.shift_gain,
        J_e=eng.inertia,
        T_bmax=car.brakes.max_torque,
        front_bias=car.brakes.front_bias,
    )


def build_powertrain(car) -> ca.Function:
    """Wrap the powertrain models in one ``casadi.Function`` named ``"powertrain"``.

    Inputs
    ------
    U : vehicle speed [m/s]; throttle [0..1]; brake [0..1]; omega (4) wheel speeds [rad/s].

    Outputs
    -------
    G_r [-]; omega_e engine speed (Eq 4.13, unclamped) [rad/s]; T_e engine torque [Nm];
    T_brake (4) brake torques opposing rotation [Nm]; T_in differential input torque [Nm].
    """
    pt = powertrain_params(car)
    U = ca.SX.sym("U")
    thr = ca.SX.sym("throttle")
    brk = ca.SX.sym("brake")
    om = ca.SX.sym("omega", 4)
    G_r = gear_ratio(U, pt.ratios, pt.shift_speeds, pt.shift_gain)
    il, ir = pt.driven
    w_e = engine_speed(om[il], om[ir], G_r)
    T_e = engine_torque(thr, w_e, pt.curve, pt.omega_lo, pt.omega_hi)
    T_b = brake_torques(brk, [om[i] for i in range(4)], pt.T_bmax, pt.front_bias)
    T_in = diff_input_torque(T_e, G_r, T_b[il], T_b[ir])
    f = ca.Function(
        "powertrain",
        [U, thr, brk, om],
        [G_r, w_e, T_e, ca.vertcat(*T_b), T_in],
        ["U", "throttle", "brake", "omega"],
        ["G_r", "omega_e", "T_e", "T_brake", "T_in"],
    )
    if f.has_free():
        raise RuntimeError(f"powertrain Function has free symbols: {f.get_free()}")
    return f
