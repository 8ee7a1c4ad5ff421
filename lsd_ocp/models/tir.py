"""Reader and writer for MF-Tyre ``.tir`` tyre property files (PAC2002 / MF 5.2 and MF 6.1).

A ``.tir`` file is a sequence of ``[SECTION]`` blocks holding ``NAME = value`` lines, with
comments introduced by ``$`` or ``!`` (at the start of a line or after a value) and optional
tables of numbers (e.g. ``[SHAPE]``, whose column header is written in braces).  Names are
case-insensitive (stored upper case); values are numbers or quoted strings.

:func:`read_tir` returns a :class:`TirData`: every entry as read (for :func:`write_tir`), the
metadata the tyre model needs (``FNOMIN``, ``UNLOADED_RADIUS``, ``LONGVL``, ``FITTYP``,
``TYRESIDE``, units) and the complete set of longitudinal/lateral force coefficients and
scaling factors, where every coefficient missing from the file takes its documented MF default
(0 for the coefficients, 1 for the scaling factors, 2 for ``PKY4``) and is listed in
:attr:`TirData.defaulted`.  A missing essential coefficient (:data:`ESSENTIAL`) or a malformed
line raises :class:`TirError` naming the file and the coefficient or line.

Only SI files are accepted for the force and angle units (the coefficients are dimensionless or
in N / rad); lengths in mm or cm are converted for the metadata.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

from lsd_ocp.errors import InputError

__all__ = [
    "COEFFICIENT_DEFAULTS",
    "ESSENTIAL",
    "FAMILIES",
    "SCALING_NAMES",
    "TirData",
    "TirError",
    "TirSection",
    "parse_tir",
    "read_tir",
    "tir_from_coefficients",
    "tir_text",
    "write_tir",
]


class TirError(InputError, ValueError):
    """A ``.tir`` file cannot be used: malformed line, missing essential coefficient, ..."""


#: Model families whose Fx/Fy equations :mod:`lsd_ocp.models.tyre` implements.
#: ``PAC2002`` also covers MF-Tyre 5.2 (FITTYP 6 or 21); ``MF61`` covers FITTYP 61 and 62.
FAMILIES = ("PAC2002", "MF61")

#: Scaling factors used by the longitudinal and lateral force equations (default 1).
#: LMUV, LKYC, LGAX, LGAY are family specific (see docs/tyre.md).
SCALING_NAMES = (
    "LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LGAX",
    "LCY", "LMUY", "LEY", "LKY", "LHY", "LVY", "LGAY", "LKYC",
    "LXAL", "LYKA", "LVYKA",
)  # fmt: skip

# Coefficients of the pure- and combined-slip force equations with their MF default values
# (MF-Tyre/MF-Swift equation manual convention: a coefficient that is absent is zero, except
# PKY4 whose neutral value is 2, which turns MF 6.1's Kya into the PAC2002 form).
_COEFF_ZERO = (
    # longitudinal, pure slip
    "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
    "PHX1", "PHX2", "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
    # longitudinal, combined slip
    "RBX1", "RBX2", "RBX3", "RCX1", "REX1", "REX2", "RHX1",
    # lateral, pure slip
    "PCY1", "PDY1", "PDY2", "PDY3", "PEY1", "PEY2", "PEY3", "PEY4", "PEY5",
    "PKY1", "PKY2", "PKY3", "PKY5", "PKY6", "PKY7", "PHY1", "PHY2", "PHY3",
    "PVY1", "PVY2", "PVY3", "PVY4", "PPY1", "PPY2", "PPY3", "PPY4", "PPY5",
    # lateral, combined slip
    "RBY1", "RBY2", "RBY3", "RBY4", "RCY1", "REY1", "REY2", "RHY1", "RHY2",
    "RVY1", "RVY2", "RVY3", "RVY4", "RVY5", "RVY6",
)  # fmt: skip

#: Default of every force coefficient and scaling factor the tyre model reads.
COEFFICIENT_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {**dict.fromkeys(_COEFF_ZERO, 0.0), "PKY4": 2.0, **dict.fromkeys(SCALING_NAMES, 1.0)}
)

# Names only one family uses (a missing one is listed as defaulted only for that family).
_ONLY = {
    "MF61": {"PPX1", "PPX2", "PPX3", "PPX4", "RBX3", "PEY5", "PKY4", "PKY5", "PKY6", "PKY7",
             "PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "RBY4", "LKYC"},
    "PAC2002": {"PHY3", "LGAX", "LGAY"},
}  # fmt: skip

#: Coefficients without which Fx/Fy cannot be evaluated (a missing one is an error).
ESSENTIAL = ("FNOMIN", "PCX1", "PDX1", "PKX1", "PCY1", "PDY1", "PKY1", "PKY2")

_WHY = {
    "FNOMIN": "nominal load",
    "PCX1": "longitudinal shape factor",
    "PDX1": "longitudinal friction",
    "PKX1": "longitudinal slip stiffness",
    "PCY1": "lateral shape factor",
    "PDY1": "lateral friction",
    "PKY1": "cornering stiffness",
    "PKY2": "load at the cornering-stiffness maximum",
}

_LENGTH_TO_M = {"meter": 1.0, "metre": 1.0, "m": 1.0, "millimeter": 1e-3, "millimetre": 1e-3,
                "mm": 1e-3, "centimeter": 1e-2, "centimetre": 1e-2, "cm": 1e-2}  # fmt: skip
_SI_UNITS = {"FORCE": ("newton", "n"), "ANGLE": ("radian", "radians", "rad")}

Value = float | int | str


@dataclass(frozen=True)
class TirSection:
    """One ``[SECTION]`` block: ``NAME = value`` items in file order, and an optional table."""

    name: str
    items: tuple[tuple[str, Value], ...] = ()
    table_header: str | None = None
    table: tuple[tuple[float, ...], ...] = ()


@dataclass(frozen=True)
class TirData:
    """A parsed ``.tir`` file.

    Attributes
    ----------
    path : Path or None
        The file read (None for data built in memory).
    sections : tuple of TirSection
        Every section and entry as read (used by :func:`write_tir`).
    coefficients : Mapping[str, float]
        Every Fx/Fy coefficient and scaling factor the tyre model uses, upper-case names, with
        the MF default for those missing from the file.
    defaulted : tuple of str
        Names in ``coefficients`` that the file did not give (relevant to its family only).
    family : {"PAC2002", "MF61"}
        Which MF equations apply (from ``FITTYP`` / ``PROPERTY_FILE_FORMAT``).
    fnomin : float
        Nominal load F_z0, N.
    unloaded_radius : float or None
        Free tyre radius R_0, m.
    longvl : float or None
        Measurement speed, m/s.
    fittyp : int or None
        ``FITTYP`` as given.
    property_file_format : str or None
        ``PROPERTY_FILE_FORMAT`` as given (upper case).
    tyreside : str
        ``TYRESIDE`` (``LEFT`` when absent).
    units : Mapping[str, str]
        The ``[UNITS]`` section (lower-case values).
    dpi : float
        Normalised inflation-pressure change (INFLPRES - NOMPRES) / NOMPRES, 0 when either is
        absent (MF 6.1 only).
    """

    path: Path | None
    sections: tuple[TirSection, ...]
    coefficients: Mapping[str, float]
    defaulted: tuple[str, ...]
    family: str
    fnomin: float
    unloaded_radius: float | None = None
    longvl: float | None = None
    fittyp: int | None = None
    property_file_format: str | None = None
    tyreside: str = "LEFT"
    units: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    dpi: float = 0.0

    @property
    def name(self) -> str:
        """File name (or ``<memory>``), for messages."""
        return self.path.name if self.path is not None else "<memory>"

    @property
    def lateral_sign(self) -> float:
        """+1 if the file's positive slip angle gives positive Fy, -1 for ISO/TYDEX-W (PKY1 < 0)."""
        return -1.0 if self.coefficients["PKY1"] * self.coefficients["LKY"] < 0.0 else 1.0

    def value(self, name: str) -> Value | None:
        """The raw value of ``name`` (any section, case-insensitive), None if absent."""
        key = name.upper()
        for sec in self.sections:
            for k, v in sec.items:
                if k == key:
                    return v
        return None

    def with_scaling(self, overrides: Mapping[str, float]) -> TirData:
        """A copy with scaling factors replaced (names from :data:`SCALING_NAMES`)."""
        bad = sorted(k for k in overrides if k.upper() not in SCALING_NAMES)
        if bad:
            raise TirError(
                f"unknown scaling factor(s) {', '.join(bad)}; valid names: "
                + ", ".join(SCALING_NAMES)
            )
        coeffs = dict(self.coefficients)
        coeffs.update({k.upper(): float(v) for k, v in overrides.items()})
        upper = {k.upper() for k in overrides}
        defaulted = tuple(n for n in self.defaulted if n not in upper)
        return replace(self, coefficients=MappingProxyType(coeffs), defaulted=defaulted)


# ---------------------------------------------------------------------------------------------
# parsing

_SECTION_RE = re.compile(r"^\[\s*([A-Za-z0-9_]+)\s*\]$")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_BARE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


def _strip_comment(text: str) -> str:
    """Remove a trailing ``$``/``!`` comment that is outside quotes."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in "$!":
            return text[:i]
    return text


def _number(token: str) -> float | int | None:
    try:
        if re.fullmatch(r"[+-]?\d+", token):
            return int(token)
        value = float(token)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _parse_value(raw: str) -> Value | None:
    raw = raw.strip()
    if len(raw) >= 2 and raw[0] == raw[-1] and raw[0] in "'\"":
        return raw[1:-1].strip()
    num = _number(raw)
    if num is not None:
        return num
    if _BARE_RE.match(raw):  # unquoted word, e.g. TYRESIDE = LEFT
        return raw
    return None


def _where(path: Path | None) -> str:
    return str(path) if path is not None else "<memory>"


def parse_tir(text: str, path: Path | None = None) -> TirData:
    """Parse the text of a ``.tir`` file (``path`` is used in messages only).

    Raises
    ------
    TirError
        For a malformed line (message ``file:line: ...``), a duplicated name, an unsupported
        format or unit system, or a missing essential coefficient.
    """
    where = _where(path)
    sections: list[dict] = []
    current: dict | None = None
    seen: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped[0] in "$!":
            continue
        m = _SECTION_RE.match(stripped)
        if m:
            current = {"name": m.group(1).upper(), "items": [], "header": None, "table": []}
            sections.append(current)
            continue
        if stripped.startswith("["):
            raise TirError(f"{where}:{lineno}: malformed section header {stripped!r}")
        if stripped.startswith("{"):
            if current is None or not stripped.endswith("}"):
                raise TirError(f"{where}:{lineno}: malformed table header {stripped!r}")
            current["header"] = stripped
            continue
        body = _strip_comment(stripped).strip()
        if not body:
            continue
        if "=" in body:
            name, _, raw = body.partition("=")
            name = name.strip()
            value = _parse_value(raw)
            if not _NAME_RE.match(name) or value is None:
                raise TirError(
                    f"{where}:{lineno}: malformed line {stripped!r} (expected NAME = value, "
                    "the value a number or a quoted string)"
                )
            if current is None:
                raise TirError(f"{where}:{lineno}: entry {name} appears before any [SECTION]")
            key = name.upper()
            if key in seen:
                raise TirError(f"{where}:{lineno}: {key} given twice (first on line {seen[key]})")
            seen[key] = lineno
            current["items"].append((key, value))
            continue
        row = [_number(tok) for tok in body.split()]
        if current is not None and row and all(v is not None for v in row):
            current["table"].append(tuple(float(v) for v in row))  # type: ignore[arg-type]
            continue
        raise TirError(
            f"{where}:{lineno}: malformed line {stripped!r} (expected NAME = value, [SECTION], "
            "a comment starting with $ or !, or a row of numbers)"
        )
    secs = tuple(
        TirSection(s["name"], tuple(s["items"]), s["header"], tuple(s["table"])) for s in sections
    )
    return _build(secs, path)


def read_tir(path: str | Path) -> TirData:
    """Read and parse a ``.tir`` file (see :func:`parse_tir`)."""
    p = Path(path)
    if not p.is_file():
        raise TirError(f"file not found: {p}")
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TirError(f"{p}: cannot read: {exc}") from None
    return parse_tir(text, p)


def _family(fmt: str | None, fittyp: int | None, where: str) -> str:
    if fittyp is not None:
        if fittyp in (61, 62):
            return "MF61"
        if fittyp in (5, 6, 21):
            return "PAC2002"
        raise TirError(
            f"{where}: FITTYP = {fittyp} is not supported (supported: 6 or 21 = MF 5.2, "
            "61 = MF 6.1, 62 = MF 6.2, or PROPERTY_FILE_FORMAT = 'PAC2002')"
        )
    if fmt is None or fmt.startswith(("PAC2002", "PAC2006", "MF_05", "MF_52", "MF5")):
        return "PAC2002"
    if fmt.startswith(("MF_61", "MF_62", "MF61", "MF62", "MF6")):
        return "MF61"
    raise TirError(
        f"{where}: PROPERTY_FILE_FORMAT = '{fmt}' is not supported (supported: PAC2002, "
        "MF_05/MF 5.2, MF_61/MF 6.1, MF_62; older PAC89/PAC94 files use other coefficients)"
    )


def _float(data: dict[str, Value], name: str, where: str) -> float | None:
    if name not in data:
        return None
    v = data[name]
    if isinstance(v, str):
        raise TirError(f"{where}: {name} must be a number, got '{v}'")
    return float(v)


def _build(sections: tuple[TirSection, ...], path: Path | None) -> TirData:
    where = _where(path)
    flat: dict[str, Value] = {}
    for sec in sections:
        flat.update(dict(sec.items))
    units = {k: str(v).lower() for sec in sections if sec.name == "UNITS" for k, v in sec.items}
    for key, accepted in _SI_UNITS.items():
        if key in units and units[key] not in accepted:
            raise TirError(
                f"{where}: [UNITS] {key} = '{units[key]}' is not supported; lsd-ocp reads SI "
                f".tir files only ({key} = '{accepted[0]}')"
            )
    length = units.get("LENGTH", "meter")
    if length not in _LENGTH_TO_M:
        raise TirError(
            f"{where}: [UNITS] LENGTH = '{length}' is not supported (use meter or millimeter)"
        )
    to_m = _LENGTH_TO_M[length]

    fmt_raw = flat.get("PROPERTY_FILE_FORMAT")
    fmt = str(fmt_raw).upper() if fmt_raw is not None else None
    fittyp_raw = flat.get("FITTYP")
    if fittyp_raw is not None and (isinstance(fittyp_raw, str) or fittyp_raw != int(fittyp_raw)):
        raise TirError(f"{where}: FITTYP must be an integer, got {fittyp_raw!r}")
    fittyp = int(fittyp_raw) if fittyp_raw is not None else None
    family = _family(fmt, fittyp, where)

    for name in ESSENTIAL:
        if name not in flat:
            raise TirError(
                f"{where}: missing essential coefficient {name} ({_WHY[name]}); the "
                "longitudinal and lateral forces cannot be evaluated without it"
            )
    coeffs: dict[str, float] = {}
    defaulted = []
    other = {f for fam, names in _ONLY.items() if fam != family for f in names}
    for name, default in COEFFICIENT_DEFAULTS.items():
        value = _float(flat, name, where)
        if value is None:
            coeffs[name] = default
            if name not in other:
                defaulted.append(name)
        else:
            coeffs[name] = value
    fnomin = _float(flat, "FNOMIN", where)
    assert fnomin is not None  # essential, checked above
    if not fnomin > 0.0:
        raise TirError(f"{where}: FNOMIN must be positive, got {fnomin}")
    if coeffs["PKY2"] == 0.0:
        raise TirError(f"{where}: PKY2 must be nonzero (it divides the load in Kya)")
    r0 = _float(flat, "UNLOADED_RADIUS", where)
    nompres = _float(flat, "NOMPRES", where)
    inflpres = _float(flat, "INFLPRES", where)
    dpi = (inflpres - nompres) / nompres if nompres and inflpres is not None else 0.0
    side = str(flat.get("TYRESIDE", "LEFT")).upper()
    return TirData(
        path=path,
        sections=sections,
        coefficients=MappingProxyType(coeffs),
        defaulted=tuple(defaulted),
        family=family,
        fnomin=fnomin,
        unloaded_radius=r0 * to_m if r0 is not None else None,
        longvl=_float(flat, "LONGVL", where),
        fittyp=fittyp,
        property_file_format=fmt,
        tyreside=side,
        units=MappingProxyType(units),
        dpi=dpi if family == "MF61" else 0.0,
    )


# ---------------------------------------------------------------------------------------------
# writing


def _fmt_value(v: Value) -> str:
    if isinstance(v, str):
        return f"'{v}'"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def tir_text(data: TirData) -> str:
    """The text of a ``.tir`` file holding every section and entry of ``data``.

    Values are written with ``repr`` (shortest round-trip form), so reading the text back gives
    identical numbers.  Scaling factors changed with :meth:`TirData.with_scaling` are written
    into ``[SCALING_COEFFICIENTS]``.
    """
    lines = ["$ written by lsd-ocp (lsd_ocp.models.tir.write_tir)"]
    written: set[str] = set()
    sections = list(data.sections)
    # scaling overrides not present in the file go to the scaling section
    scaled = {n: data.coefficients[n] for n in SCALING_NAMES if data.coefficients[n] != 1.0}
    for sec in sections:
        lines.append(f"[{sec.name}]")
        for k, v in sec.items:
            if k in data.coefficients and not isinstance(v, str) and v != data.coefficients[k]:
                v = data.coefficients[k]  # changed in memory, e.g. by with_scaling
            lines.append(f"{k:<24} = {_fmt_value(v)}")
            written.add(k)
        if sec.name == "SCALING_COEFFICIENTS":
            for k, v in scaled.items():
                if k not in written:
                    lines.append(f"{k:<24} = {_fmt_value(v)}")
                    written.add(k)
        if sec.table_header:
            lines.append(sec.table_header)
        for row in sec.table:
            lines.append(" ".join(repr(x) for x in row))
    missing = {k: v for k, v in scaled.items() if k not in written}
    if missing:
        lines.append("[SCALING_COEFFICIENTS]")
        lines.extend(f"{k:<24} = {_fmt_value(v)}" for k, v in missing.items())
    return "\n".join(lines) + "\n"


def write_tir(data: TirData, path: str | Path) -> Path:
    """Write ``data`` as a ``.tir`` file (see :func:`tir_text`); returns the path."""
    p = Path(path)
    p.write_text(tir_text(data), encoding="utf-8")
    return p


def tir_from_coefficients(
    coefficients: Mapping[str, float],
    *,
    fnomin: float,
    family: str = "PAC2002",
    unloaded_radius: float | None = None,
    longvl: float | None = None,
) -> TirData:
    """Build :class:`TirData` in memory from coefficient values (others take MF defaults).

    ``family`` selects the equations: ``"PAC2002"`` (written as PROPERTY_FILE_FORMAT) or
    ``"MF61"`` (written as FITTYP = 61).  Useful for tests and for writing a ``.tir``.
    """
    if family not in FAMILIES:
        raise TirError(f"unknown family {family!r}; valid: {', '.join(FAMILIES)}")
    unknown = sorted(k for k in coefficients if k.upper() not in COEFFICIENT_DEFAULTS)
    if unknown:
        raise TirError(f"unknown coefficient(s) {', '.join(unknown)}")
    model: list[tuple[str, Value]] = [
        ("PROPERTY_FILE_FORMAT", "PAC2002" if family == "PAC2002" else "MF_61")
    ]
    if family == "MF61":
        model.append(("FITTYP", 61))
    if longvl is not None:
        model.append(("LONGVL", float(longvl)))
    dims: list[tuple[str, Value]] = []
    if unloaded_radius is not None:
        dims.append(("UNLOADED_RADIUS", float(unloaded_radius)))
    groups: dict[str, list[tuple[str, Value]]] = {
        "SCALING_COEFFICIENTS": [],
        "LONGITUDINAL_COEFFICIENTS": [],
        "LATERAL_COEFFICIENTS": [],
    }
    for k, v in coefficients.items():
        key = k.upper()
        if key in SCALING_NAMES:
            groups["SCALING_COEFFICIENTS"].append((key, float(v)))
        elif "X" in key[1:3]:
            groups["LONGITUDINAL_COEFFICIENTS"].append((key, float(v)))
        else:
            groups["LATERAL_COEFFICIENTS"].append((key, float(v)))
    secs = [
        TirSection(
            "UNITS",
            (
                ("LENGTH", "meter"),
                ("FORCE", "newton"),
                ("ANGLE", "radian"),
                ("MASS", "kg"),
                ("TIME", "second"),
            ),
        ),
        TirSection("MODEL", tuple(model)),
        TirSection("DIMENSION", tuple(dims)),
        TirSection("VERTICAL", (("FNOMIN", float(fnomin)),)),
    ] + [TirSection(name, tuple(items)) for name, items in groups.items()]
    return _build(tuple(secs), None)
