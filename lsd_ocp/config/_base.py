"""Shared pieces of the configuration schema.

Every config section is a :class:`StrictModel`: unknown keys are errors (``extra='forbid'``),
values are validated once, and the validated objects are immutable.  Models receive these
objects (never raw dicts).

Units: every value is SI unless the key name carries a unit suffix (``_deg``, ``_rpm``,
``_bar``, ``_degC``, ``_mm``, ``_kSt``); the suffixed values are converted to SI by properties
of the same name without the suffix (for example ``ramp_angle_drive_deg`` -> ``ramp_angle_drive``
in rad).  ``lsd-ocp check`` prints the resolved SI values with their units.
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

#: Strings with these endings, anywhere in a YAML file, are paths relative to that file.
PATH_SUFFIXES = (".yaml", ".yml", ".tir", ".csv")


class StrictModel(BaseModel):
    """Base of every config section: unknown keys are errors and objects are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


# Common constrained number types (SI units are stated where the field is declared).
PositiveFloat = Annotated[float, Field(gt=0.0)]
NonNegativeFloat = Annotated[float, Field(ge=0.0)]
Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
#: An existing file, already resolved to an absolute path by the loader.
FilePath = Path


def _strictly_increasing(values: list[float]) -> list[float]:
    if any(b <= a for a, b in pairwise(values)):
        raise ValueError("must be strictly increasing")
    return values


#: A list of positive speeds (m/s) in strictly increasing order (GG-V map speeds).
IncreasingSpeeds = Annotated[list[PositiveFloat], AfterValidator(_strictly_increasing)]
