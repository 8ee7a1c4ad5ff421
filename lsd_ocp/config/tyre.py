"""Schema of the ``tyre:`` config section (a discriminated union on ``model``).

``model: simplified``
    The 13-coefficient Magic Formula of thesis Appendix F (Eq F.1-F.14) plus the friction
    scales ``lambda_mu_x``, ``lambda_mu_y`` (F.7, F.12).  The shipped default is
    ``configs/tyres/racing_slick.yaml``.
``model: mf``
    A PAC2002 / MF 5.2 / MF 6.1 ``.tir`` property file (``tir:``, an absolute path after
    loading) with optional ``scaling:`` overrides of its scaling factors (``LMUX: 0.95``...),
    and ``symmetric: true`` to average the tyre with its mirror image (removes the conicity /
    ply-steer offsets, so that a left/right-symmetric car stays symmetric).

A section may also be just the path of a ``.tir`` file (``tyre: tyres/sample.tir``), which
means ``{model: mf, tir: <path>}``.

All values are SI.  See docs/tyre.md for the equations, sign conventions and parameter sources.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, PrivateAttr, field_validator, model_validator

from lsd_ocp.config._base import Bounded, FilePath, StrictModel, field_error, is_file
from lsd_ocp.config.tir import SCALING_NAMES, TirData, read_tir

__all__ = ["MFTyreConfig", "SimplifiedTyreConfig", "TyreConfig", "describe_tyre"]

Row = tuple[str, Any, str]

#: Loads over which the simplified model's friction (F.7, F.12) must stay positive, as dfz.
_DFZ_CHECK = (-1.0, 2.0)


class SimplifiedTyreConfig(StrictModel):
    """Simplified 13-coefficient Magic Formula (thesis App. F, Table F.1, Eq F.1-F.14).

    Sign convention (lsd-ocp): positive ``alpha`` gives positive ``Fy``, so the cornering
    stiffness coefficient ``pKy1`` is positive.
    """

    model: Literal["simplified"]
    Fz0: Bounded(100.0, 1.0e5, "N") = Field(
        description="reference load F_z0 where dfz = 0 (F.4), N"
    )
    pKx1: Bounded(0.0, 1000.0, "1", lo_open=True) = Field(
        description="longitudinal slip stiffness Kx/Fz at Fz0 (F.5), -"
    )
    pKx3: Bounded(-10.0, 10.0, "1") = Field(description="exponent of Kx/Fz with dfz (F.5), -")
    pKy1: Bounded(0.0, 1000.0, "1/rad", lo_open=True) = Field(
        description="maximum cornering stiffness Ky/Fz0 (F.10), 1/rad"
    )
    pKy2: Bounded(0.0, 100.0, "1", lo_open=True) = Field(
        description="load, in units of Fz0, of maximum Ky (F.10), -"
    )
    pCx1: Bounded(0.0, 2.0, "1", lo_open=True) = Field(
        description="longitudinal shape factor C_x (F.8), -"
    )
    pCy1: Bounded(0.0, 2.0, "1", lo_open=True) = Field(
        description="lateral shape factor C_y (F.13), -"
    )
    pDx1: Bounded(0.0, 5.0, "1", lo_open=True) = Field(
        description="longitudinal peak friction at Fz0 (F.7), -"
    )
    pDy1: Bounded(0.0, 5.0, "1", lo_open=True) = Field(
        description="lateral peak friction at Fz0 (F.12), -"
    )
    pDx2: Bounded(-5.0, 5.0, "1") = Field(
        description="change of longitudinal peak friction with dfz (F.7), -"
    )
    pDy2: Bounded(-5.0, 5.0, "1") = Field(
        description="change of lateral peak friction with dfz (F.12), -"
    )
    pEx1: Bounded(-10.0, 1.0, "1") = Field(description="longitudinal curvature factor E_x (F.6), -")
    pEy1: Bounded(-10.0, 1.0, "1") = Field(description="lateral curvature factor E_y (F.11), -")
    lambda_mu_x: Bounded(0.0, 10.0, "1", lo_open=True) = Field(
        1.0, description="longitudinal friction scale (F.7), -"
    )
    lambda_mu_y: Bounded(0.0, 10.0, "1", lo_open=True) = Field(
        1.0, description="lateral friction scale (F.12), -"
    )

    @model_validator(mode="after")
    def _friction_stays_positive(self) -> SimplifiedTyreConfig:
        for axis, d1, d2 in (("x", self.pDx1, self.pDx2), ("y", self.pDy1, self.pDy2)):
            for dfz in _DFZ_CHECK:
                mu = d1 + d2 * dfz
                if mu <= 0.0:
                    raise field_error(
                        f"pD{axis}2",
                        f"pD{axis}1 + pD{axis}2*dfz must stay positive for loads from 0 to "
                        f"3*Fz0 (dfz from -1 to 2), got {mu:.3g} at dfz = {dfz:g}",
                        d2,
                    )
        return self

    def describe(self) -> list[Row]:
        """(name, value, unit) rows for ``lsd-ocp check``; see :func:`describe_tyre`."""
        return describe_tyre(self)


def _valid_scaling_names() -> str:
    return ", ".join(SCALING_NAMES)


class MFTyreConfig(StrictModel):
    """Full Magic Formula from a ``.tir`` file (PAC2002 / MF 5.2 / MF 6.1 / MF 6.2)."""

    model: Literal["mf"]
    tir: FilePath = Field(description="the .tir property file (absolute after loading)")
    scaling: dict[str, Bounded(0.0, 10.0, "1")] = Field(
        default_factory=dict,
        max_length=len(SCALING_NAMES),
        description="scaling-factor overrides, e.g. {LMUX: 0.95}; each in [0, 10] (LFZO, LMUX, "
        "LMUY, LKX, LKY, LCX, LCY above 0)",
    )
    symmetric: bool = Field(
        False, description="average the tyre with its mirror image (no lateral offsets)"
    )

    _tir_data: TirData | None = PrivateAttr(default=None)

    @field_validator("tir")
    @classmethod
    def _tir_readable(cls, v: Path) -> Path:
        v = Path(v).expanduser()
        if not is_file(v):
            raise ValueError(f"file not found: {v}")
        read_tir(v)  # a TirError (a ValueError) names the .tir file, section and key
        return v.resolve()

    @field_validator("scaling")
    @classmethod
    def _known_scaling(cls, v: dict[str, float]) -> dict[str, float]:
        out = {}
        for name, value in v.items():
            key = str(name).upper()
            if key not in SCALING_NAMES:
                raise ValueError(
                    f"unknown scaling factor {name!r}; valid names: {_valid_scaling_names()}"
                )
            if key in ("LFZO", "LMUX", "LMUY", "LKX", "LKY", "LCX", "LCY") and value == 0.0:
                raise field_error(name, f"{key} must be > 0, got {value}", value)
            if key in out:
                raise field_error(name, f"{key} given twice", value)
            out[key] = float(value)
        return out

    @model_validator(mode="after")
    def _load(self) -> MFTyreConfig:
        self._tir_data = read_tir(self.tir).with_scaling(self.scaling)
        return self

    @property
    def tir_data(self) -> TirData:
        """The parsed ``.tir`` file with the ``scaling`` overrides applied."""
        if self._tir_data is None:  # pragma: no cover - set by the validator
            self._tir_data = read_tir(self.tir).with_scaling(self.scaling)
        return self._tir_data

    def describe(self) -> list[Row]:
        """(name, value, unit) rows for ``lsd-ocp check``; see :func:`describe_tyre`."""
        return describe_tyre(self)


def _tir_shorthand(v: Any) -> Any:
    """``tyre: some.tir`` (a path string) means ``{model: mf, tir: some.tir}``."""
    if isinstance(v, str | Path) and str(v).lower().endswith(".tir"):
        return {"model": "mf", "tir": v}
    return v


#: The ``tyre:`` section: one of the two models, chosen by its ``model`` key.
TyreConfig = Annotated[
    SimplifiedTyreConfig | MFTyreConfig,
    Field(discriminator="model"),
    BeforeValidator(_tir_shorthand),
]

_UNITS_SIMPLIFIED = {"Fz0": "N", "pKy1": "1/rad"}


def describe_tyre(cfg: SimplifiedTyreConfig | MFTyreConfig) -> list[Row]:
    """Rows ``(name, value, unit)`` describing a tyre config, for ``lsd-ocp check``.

    ``check`` appends the pure-slip peak friction and its slip at 0.5, 1 and 2 times the
    nominal load, values of the tyre model (:func:`lsd_ocp.models.tyre.peak_rows`).
    """
    rows: list[Row] = []
    if isinstance(cfg, SimplifiedTyreConfig):
        rows.append(("tyre.model", "simplified (thesis App. F)", ""))
        for name in type(cfg).model_fields:
            if name != "model":
                rows.append((f"tyre.{name}", getattr(cfg, name), _UNITS_SIMPLIFIED.get(name, "-")))
    else:
        data = cfg.tir_data
        rows += [
            ("tyre.model", f"mf ({data.family} equations)", ""),
            ("tyre.tir", str(cfg.tir), ""),
            ("tyre.FITTYP", data.fittyp if data.fittyp is not None else "-", ""),
            ("tyre.PROPERTY_FILE_FORMAT", data.property_file_format or "-", ""),
            ("tyre.FNOMIN", data.fnomin, "N"),
            ("tyre.UNLOADED_RADIUS", data.unloaded_radius if data.unloaded_radius else "-", "m"),
            ("tyre.LONGVL", data.longvl if data.longvl is not None else "-", "m/s"),
            ("tyre.TYRESIDE", data.tyreside, ""),
            (
                "tyre.lateral convention",
                "ISO/TYDEX-W (PKY1 < 0): Fy mirrored" if data.lateral_sign < 0 else "PKY1 > 0",
                "",
            ),
            ("tyre.symmetric", cfg.symmetric, ""),
            ("tyre.defaulted coefficients", len(data.defaulted), ""),
        ]
        for name, value in cfg.scaling.items():
            rows.append((f"tyre.scaling.{name}", value, "-"))
    return rows
