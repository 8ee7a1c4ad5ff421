"""Smooth, twice-differentiable replacements for sign, abs, max, min and steps.

Optimisers (IPOPT) need C2 functions.  Each approximation here takes its smoothing width
``eps`` explicitly, in the units of its argument, so every use site names its epsilon.  All
functions work on CasADi SX/MX symbols and on plain floats, and converge to the exact function
as ``eps -> 0`` (checked in ``tests/test_smooth.py``).

The named default widths used across the models are collected here so that they can be
documented (``docs/conventions.md``) and changed in one place.
"""

from __future__ import annotations

import casadi as ca

#: Differential-speed width of the Coulomb-style clutch law T = T_cap * tanh(dw / EPS_DW), rad/s.
#: Locked behaviour then appears as |dw| well below the thesis' 0.1 rad/s lock threshold.
EPS_DW = 0.05
#: Width used to smooth throttle/brake and other dimensionless [0, 1] switches, -.
EPS_UNIT = 1e-3
#: Width used for smooth wheel-lift floors on normal load, N.
EPS_FZ = 10.0
#: Width used in smooth |x| of speeds (e.g. |U| in slip definitions), m/s.
EPS_SPEED = 0.1


def smooth_sign(x, eps: float):
    """Smooth sign: ``tanh(x / eps)``; exact sign as ``eps -> 0``."""
    return ca.tanh(x / eps)


def smooth_abs(x, eps: float):
    """Smooth absolute value: ``sqrt(x**2 + eps**2) - eps`` (exactly 0 at x = 0, error <= eps)."""
    return ca.sqrt(x * x + eps * eps) - eps


def smooth_max(a, b, eps: float):
    """Smooth maximum ``0.5 * (a + b + sqrt((a - b)**2 + eps**2))``; over-estimates by <= eps/2."""
    return 0.5 * (a + b + ca.sqrt((a - b) ** 2 + eps * eps))


def smooth_min(a, b, eps: float):
    """Smooth minimum ``0.5 * (a + b - sqrt((a - b)**2 + eps**2))``; under-estimates by <= eps/2."""
    return 0.5 * (a + b - ca.sqrt((a - b) ** 2 + eps * eps))


def smooth_relu(x, eps: float):
    """Smooth ``max(x, 0)``."""
    return smooth_max(x, 0.0, eps)


def smooth_step(x, eps: float):
    """Smooth Heaviside step ``0.5 * (1 + tanh(x / eps))``."""
    return 0.5 * (1.0 + ca.tanh(x / eps))


def atan_step(x, gain: float):
    """The thesis' step ``0.5 * (1 + sin(atan(gain * x)))`` (Eq 3.13, 4.14, 4.49).

    ``sin(atan(y)) = y / sqrt(1 + y**2)``, which is the form used here (no trig on symbols).
    """
    y = gain * x
    return 0.5 * (1.0 + y / ca.sqrt(1.0 + y * y))
