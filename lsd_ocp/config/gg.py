"""Schema of the ``gg:`` section: GG-V envelope settings (thesis Sec 5.1, Eq 5.1-5.12)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from lsd_ocp.config._base import Bounded, BoundedInt, IncreasingSpeeds, StrictModel


class SolverSettings(StrictModel):
    """Options of the small QSS NLPs."""

    method: Literal["ipopt", "sqpmethod"] = Field(
        "ipopt", description="IPOPT (interior point) or CasADi's SQP with qpOASES"
    )
    tol: Bounded(1e-14, 0.1, "1") = Field(
        1e-7, description="convergence tolerance [-] (1e-7: fewest iterations, same areas)"
    )
    max_iter: BoundedInt(1, 100_000) = Field(300, description="iteration limit per point")


class GGSettings(StrictModel):
    """How the GG-V map is computed."""

    speeds: IncreasingSpeeds = Field(
        default_factory=lambda: [20.0, 30.0, 40.0, 50.0, 60.0],
        min_length=1,
        max_length=200,
        description="speeds of the envelopes [m/s] (thesis Table 5.2: 20-60 m/s)",
    )
    points: BoundedInt(9, 1441) = Field(
        73, description="boundary points per envelope, from full traction to full braking"
    )
    form: Literal["polar", "slice"] = Field(
        "polar",
        description="polar: maximise the radius along directions about the envelope centre; "
        "slice: the thesis form, maximise ay at fixed ax (Eq 5.7-5.8)",
    )
    max_sideslip_deg: Bounded(0.0, 45.0, "deg", lo_open=True, hi_open=True) = Field(
        8.0, description="beta_max of Eq 5.9 [deg] (lsd-ocp default)"
    )
    min_inside_load: Bounded(0.0, 1.0e5, "N", lo_open=True) = Field(
        100.0, description="F_zmin of Eq 5.9, inside-wheel load floor [N] (lsd-ocp default)"
    )
    solver: SolverSettings = Field(default_factory=SolverSettings)

    @property
    def max_sideslip(self) -> float:
        """[rad]"""
        return math.radians(self.max_sideslip_deg)
