"""Shared pieces of the configuration schema.

Every config section is a :class:`StrictModel`: unknown keys are errors (``extra='forbid'``),
values are validated once, and the validated objects are immutable.  Models receive these
objects (never raw dicts).

Numbers are strict and finite: a YAML ``true`` or a quoted ``"1200"`` is not a number, NaN and
``.inf`` are rejected everywhere, and every numeric field has a plausible range that is finite
on both sides (:func:`Bounded`, :func:`BoundedInt`); an integer is accepted for a float field.
The ranges and their units are listed in ``docs/parameters.md`` (a test checks that the table
and the schema agree).

Units: every value is SI unless the key name carries a unit suffix (``_deg``, ``_rpm``,
``_bar``, ``_degC``, ``_mm``, ``_kSt``); the suffixed values are converted to SI by properties
of the same name without the suffix (for example ``ramp_angle_drive_deg`` -> ``ramp_angle_drive``
in rad).  ``lsd-ocp check`` prints the resolved SI values with their units.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

#: Strings with these endings, anywhere in a YAML file, are paths relative to that file.
PATH_SUFFIXES = (".yaml", ".yml", ".tir", ".csv")


class StrictModel(BaseModel):
    """Base of every config section: unknown keys are errors, objects are frozen, numbers and
    booleans are strict (no ``true`` for 1, no ``"1200"`` for 1200) and finite."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, strict=True, allow_inf_nan=False
    )


@dataclass(frozen=True)
class Bounds:
    """The plausible range of a numeric field: ``lo`` .. ``hi`` in ``unit``.

    ``lo_open`` / ``hi_open`` exclude the limit itself.  Attached as metadata to the
    annotated types of :func:`Bounded` and :func:`BoundedInt`, so that the docs table and the
    fuzz test can read the ranges off the schema.
    """

    lo: float
    hi: float
    unit: str
    lo_open: bool = False
    hi_open: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo < self.hi):
            raise ValueError(f"bad bounds {self.lo}..{self.hi}")

    def contains(self, v: float) -> bool:
        """Whether ``v`` is inside the range."""
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return bool(math.isfinite(v) and above and below)

    def text(self) -> str:
        """The range as an interval, e.g. ``[50, 50000]`` or ``(0, 1]``."""
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        return f"{left}{self.lo:g}, {self.hi:g}{right}"

    def finite(self, v: Any) -> Any:
        """Before-validator: a NaN or infinite float is an error that states the range (the
        float type alone would only say 'expected a number'); ``"1.0e5"`` becomes a number
        (see :data:`_YAML12_EXP_FLOAT`)."""
        v = _yaml12_float(v)
        if isinstance(v, float) and not math.isfinite(v):
            unit = f" {self.unit}" if self.unit not in ("", "1", "-") else ""
            raise PydanticCustomError(
                "not_finite",
                "must be a finite number, got {value} (plausible range {range}{unit})",
                {"value": repr(v), "range": self.text(), "unit": unit},
            )
        return v

    def check(self, v: Any) -> Any:
        """Validator: ``v`` unchanged if it is inside the range, else an error naming the limit
        that is violated and the whole range, e.g. ``must be <= 50000.0, got 1e+30 (plausible
        range [50, 50000] kg)``.  A value <= 0 of a quantity whose range is positive is told
        ``must be > 0`` first (the physical law before the plausibility limit)."""
        try:
            x = float(v)
        except OverflowError:  # an integer of hundreds of digits
            x = math.inf if v > 0 else -math.inf
        if self.contains(x):
            return v
        below = x <= self.lo if self.lo_open else x < self.lo
        if below and self.lo > 0.0 and x <= 0.0:
            op, limit = ">", 0.0
        elif below:
            op, limit = (">" if self.lo_open else ">="), self.lo
        else:
            op, limit = ("<" if self.hi_open else "<="), self.hi
        unit = f" {self.unit}" if self.unit not in ("", "1", "-") else ""
        raise PydanticCustomError(
            "out_of_range",
            "must be {op} {limit}, got {value} (plausible range {range}{unit})",
            {
                "op": op,
                "limit": repr(limit),
                "value": _short(repr(v)),
                "range": self.text(),
                "unit": unit,
            },
        )


def _short(text: str, n: int = 40) -> str:
    """``text``, cut to ``n`` characters (a 400-digit integer in a message)."""
    return text if len(text) <= n else f"{text[: n - 20]}... ({len(text)} characters)"


#: A float in exponent notation without a decimal point or exponent sign (``1e5``, ``1.0e5``):
#: a number in YAML 1.2, but PyYAML's YAML 1.1 rules leave it a string.
_YAML12_EXP_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)[eE][-+]?[0-9]+$")


def _yaml12_float(v: Any) -> Any:
    """``"1.0e5"`` -> 100000.0 (see :data:`_YAML12_EXP_FLOAT`); anything else unchanged, so a
    quoted ``"1200"`` or ``"heavy"`` is still not a number."""
    if isinstance(v, str) and _YAML12_EXP_FLOAT.match(v.strip()):
        return float(v)
    return v


def Bounded(
    lo: float, hi: float, unit: str, *, lo_open: bool = False, hi_open: bool = False
) -> Any:
    """A finite float in ``lo`` .. ``hi`` (``unit``), e.g. ``Bounded(50, 5e4, "kg")``.

    The limits are the plausible range of the quantity (docs/parameters.md); ``lo_open`` /
    ``hi_open`` make a limit exclusive (``Bounded(0, 1, "1", lo_open=True)`` is (0, 1]).
    """
    b = Bounds(float(lo), float(hi), unit, lo_open, hi_open)
    return Annotated[float, BeforeValidator(b.finite), b, AfterValidator(b.check)]


def BoundedInt(lo: int, hi: int, unit: str = "1") -> Any:
    """A strict integer in ``lo`` .. ``hi`` (inclusive)."""
    b = Bounds(float(lo), float(hi), unit)
    return Annotated[int, b, AfterValidator(b.check)]


def bounds_of(metadata: list[Any]) -> Bounds | None:
    """The :class:`Bounds` in a field's (or an annotated type's) metadata, if any."""
    return next((m for m in metadata if isinstance(m, Bounds)), None)


def field_error(
    field: str | tuple[str | int, ...], message: str, value: Any = None
) -> ValidationError:
    """An error of a cross-field (model) validator located at ``field`` instead of the section.

    Raise it from a ``model_validator(mode="after")`` so that the loader's one-line message
    names the key that is wrong (``vehicle.roll_centre_height_rear``), not its section.
    """
    loc = (field,) if isinstance(field, str) else tuple(field)
    return ValidationError.from_exception_data(
        "config",
        [
            InitErrorDetails(
                type=PydanticCustomError("inconsistent", "{message}", {"message": message}),
                loc=loc,
                input=value,
            )
        ],
    )


# Common constrained number types (SI units are stated where the field is declared).
#: A fraction of a whole [1].
Fraction = Bounded(0.0, 1.0, "1")
#: An existing file, already resolved to an absolute path by the loader (strings accepted).
FilePath = Annotated[Path, Field(strict=False)]


def is_file(path: str | Path) -> bool:
    """Whether ``path`` is an existing regular file; False (not an OSError) for a name the
    system cannot look up at all (too long, a NUL byte, a loop of links)."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def _strictly_increasing(values: list[float]) -> list[float]:
    if any(b <= a for a, b in pairwise(values)):
        raise ValueError("must be strictly increasing")
    return values


#: Speed of a vehicle [m/s]: above 0, at most 150 m/s (540 km/h).
Speed = Bounded(0.0, 150.0, "m/s", lo_open=True)

#: A list of positive speeds (m/s) in strictly increasing order (GG-V map speeds).
IncreasingSpeeds = Annotated[list[Speed], AfterValidator(_strictly_increasing)]
