"""The models of one car: its vehicle model (Chapter 4) and its tyre Function (Appendix F).

:func:`build_models` is what the QSS maps (:mod:`lsd_ocp.qss`), the time simulation
(:mod:`lsd_ocp.sim`) and the jobs build from a validated car config.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from lsd_ocp.models.vehicle import VehicleModel

__all__ = ["build_models"]


def build_models(car: Any, *, dynamic_diff: bool = False) -> tuple[VehicleModel, ca.Function]:
    """(vehicle model, tyre Function) for ``car``; a locked diff gets the exact constraint
    (``bias="input"``: the problem adds ``omega_left = omega_right``) instead of a bias law."""
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.tyre import build_tyre_function
    from lsd_ocp.models.vehicle import build_vehicle

    tyre = build_tyre_function(car.tyre)
    diff = build_differential(car.differential, dynamic=dynamic_diff)
    bias = "input" if diff.is_locked else "model"
    return build_vehicle(car, tyre, diff, bias=bias), tyre
