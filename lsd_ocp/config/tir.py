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

A file is also checked as a tyre (:data:`RANGES`): a value that would divide by zero or is
absurd (``FNOMIN <= 0``, ``PCY1 = 0``, ``LMUX = 1e30``, ``nan``) is a :class:`TirError`
``FILE:LINE: [SECTION] KEY: expected ..., got ...``.  :func:`read_tir` also warns
(:class:`TirWarning`, see :func:`tir_warnings`) when force coefficients were defaulted in a way
that suggests a truncated file, or when the model family or units had to be assumed;
:func:`static_load_warning` compares a car's static wheel loads with the tyre's nominal load.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

from lsd_ocp.cache import CACHE
from lsd_ocp.config.loader import read_text
from lsd_ocp.errors import ConfigError, InputError, LsdOcpWarning

__all__ = [
    "COEFFICIENT_DEFAULTS",
    "ESSENTIAL",
    "FAMILIES",
    "RANGES",
    "SCALING_NAMES",
    "TirData",
    "TirError",
    "TirSection",
    "TirWarning",
    "parse_tir",
    "read_tir",
    "static_load_warning",
    "tir_from_coefficients",
    "tir_text",
    "tir_warnings",
    "write_tir",
]


class TirError(InputError, ValueError):
    """A ``.tir`` file cannot be used: malformed line, missing essential coefficient, ...

    ``located`` is True when the message starts with the file (and line) it is about, so that
    the config loader prints it as it is instead of prefixing the YAML key that named the file.
    """

    def __init__(self, message: str, *, located: bool = True):
        super().__init__(message)
        self.located = located


class TirWarning(LsdOcpWarning):
    """A ``.tir`` file loads, but something was assumed (defaults, family, units, loads)."""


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

#: Plausible ranges of the values the force equations divide by or scale with:
#: name -> (lowest, highest, lowest excluded, sign free (the range is of the magnitude), why).
#: Every other force coefficient must stay within +-COEFFICIENT_LIMIT.
RANGES: Mapping[str, tuple[float, float, bool, bool, str]] = MappingProxyType({
    "FNOMIN": (100.0, 1e6, False, False, "nominal load, N (as the simplified model's Fz0)"),
    "UNLOADED_RADIUS": (0.05, 5.0, False, False, "free tyre radius, m"),
    "PCX1": (0.0, 10.0, True, False, "longitudinal shape factor; Bx divides by it"),
    "PDX1": (0.0, 10.0, True, False, "longitudinal friction at FNOMIN"),
    "PKX1": (0.0, 1000.0, True, False, "longitudinal slip stiffness Kx/Fz at FNOMIN"),
    "PCY1": (0.0, 10.0, True, False, "lateral shape factor; By divides by it"),
    "PDY1": (0.0, 10.0, True, False, "lateral friction at FNOMIN"),
    "PKY1": (0.0, 1000.0, True, True, "cornering stiffness Ky/FNOMIN (either sign)"),
    "PKY2": (0.01, 1000.0, False, True,
               "load of the Ky maximum / FNOMIN; Kya divides by it"),
    "LFZO": (0.0, 100.0, True, False, "nominal-load scale"),
    "LCX": (0.0, 100.0, True, False, "shape-factor scale"),
    "LCY": (0.0, 100.0, True, False, "shape-factor scale"),
    "LMUX": (0.0, 100.0, True, False, "friction scale"),
    "LMUY": (0.0, 100.0, True, False, "friction scale"),
    "LKX": (0.0, 100.0, True, False, "slip-stiffness scale"),
    "LKY": (0.0, 100.0, True, True, "cornering-stiffness scale (either sign)"),
    # metadata (checked when present): pressures in Pa (0.1-100 bar), measurement speed m/s
    "NOMPRES": (1e4, 1e7, False, False, "nominal inflation pressure, Pa; dpi divides by it"),
    "INFLPRES": (1e4, 1e7, False, False, "inflation pressure, Pa"),
    "LONGVL": (0.0, 150.0, True, False, "measurement speed, m/s"),
})  # fmt: skip
#: Accepted ``TYRESIDE`` values (upper case).
TYRESIDES = ("LEFT", "RIGHT", "SYMMETRIC", "SYMMETRICAL")
COEFFICIENT_LIMIT = 1e4

#: Coefficients that multiply the inclination angle (zero in lsd-ocp's vehicle models) or the
#: inflation-pressure change (zero without INFLPRES and NOMPRES): a file may leave them out.
_CAMBER = {"PDX3", "PKY3", "PHY3", "PVY3", "PVY4", "PEY4", "PEY5", "PKY5", "PKY6", "PKY7",
           "PDY3", "RBY4", "RVY3", "LGAX", "LGAY", "LKYC"}  # fmt: skip
_PRESSURE = {"PPX1", "PPX2", "PPX3", "PPX4", "PPY1", "PPY2", "PPY3", "PPY4", "PPY5"}
#: Combined-slip groups: a file fitted to pure slip only leaves a whole group out.
_COMBINED = {
    "LONGITUDINAL_COEFFICIENTS": ("RBX1", "RBX2", "RBX3", "RCX1", "REX1", "REX2", "RHX1"),
    "LATERAL_COEFFICIENTS": ("RBY1", "RBY2", "RBY3", "RBY4", "RCY1", "REY1", "REY2", "RHY1",
                             "RHY2", "RVY1", "RVY2", "RVY3", "RVY4", "RVY5", "RVY6"),
}  # fmt: skip

_LENGTH_TO_M = {"meter": 1.0, "metre": 1.0, "m": 1.0, "millimeter": 1e-3, "millimetre": 1e-3,
                "mm": 1e-3, "centimeter": 1e-2, "centimetre": 1e-2, "cm": 1e-2}  # fmt: skip
_SI_UNITS = {"FORCE": ("newton", "n"), "ANGLE": ("radian", "radians", "rad")}

Value = float | int | str

#: Names the reader takes a value from: each may be given once in the whole file.  Any other
#: name may recur in different sections, as MF 6.1/6.2 files do (``MASS`` in ``[UNITS]`` and
#: ``[INERTIA]``); within one section every name is given once.
_USED = frozenset(
    {*COEFFICIENT_DEFAULTS, "FNOMIN", "UNLOADED_RADIUS", "LONGVL", "FITTYP", "TYRESIDE",
     "PROPERTY_FILE_FORMAT", "NOMPRES", "INFLPRES"}
)  # fmt: skip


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
    lines : Mapping[str, int]
        Line of every name in the file (empty for data built in memory).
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
    lines: Mapping[str, int] = field(default_factory=lambda: MappingProxyType({}))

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
        for k, v in overrides.items():
            problem = _out_of_range(k.upper(), float(v))
            if problem:
                raise TirError(f"scaling {k.upper()}: {problem}", located=False)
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
            value = int(token)
            return value if abs(value) <= 1e300 else None  # 400 digits: not a float (_huge)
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
    if path is None:
        return "<memory>"
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except (ValueError, OSError):
        return str(path)


_NONFINITE_RE = re.compile(r"^[+-]?(nan|inf|infinity)$", re.IGNORECASE)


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
    seen: dict[str, int] = {}  # name -> line of its first entry outside [UNITS] (else inside)
    in_section: dict[tuple[str, str], int] = {}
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
            number = raw.strip()
            if _NAME_RE.match(name) and (
                _NONFINITE_RE.match(number) or (value is None and _huge(number))
            ):
                sec = f"[{current['name']}] " if current is not None else ""
                raise TirError(
                    f"{where}:{lineno}: {sec}{name.upper()}: expected a finite number, got "
                    f"{number if len(number) <= 40 else number[:20] + '...'}"
                )
            if not _NAME_RE.match(name) or value is None:
                raise TirError(
                    f"{where}:{lineno}: malformed line {stripped!r} (expected NAME = value, "
                    "the value a number or a quoted string)"
                )
            if current is None:
                raise TirError(f"{where}:{lineno}: entry {name} appears before any [SECTION]")
            key = name.upper()
            sec_name = current["name"]
            first = in_section.get((sec_name, key))
            if first is None and sec_name != "UNITS" and key in _USED and key in seen:
                first = seen[key]  # a name the reader uses may appear in one section only
            if first is not None:
                raise TirError(f"{where}:{lineno}: {key} given twice (first on line {first})")
            in_section[(sec_name, key)] = lineno
            seen.setdefault(key, lineno)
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
    return _build(secs, path, seen)


def _huge(token: str) -> bool:
    """A number that overflows a float (1e999, or an integer of 400 digits)."""
    try:
        return not math.isfinite(float(token))
    except OverflowError:
        return True
    except ValueError:
        return False


def read_tir(path: str | Path) -> TirData:
    """Read and parse a ``.tir`` file (see :func:`parse_tir`); warns (:class:`TirWarning`,
    one per problem of :func:`tir_warnings`) about what was assumed.

    The file must be text (UTF-8, or Latin-1 as Windows tools write it) of at most 10 MiB.
    """
    p = Path(path)
    try:
        text = read_text(p, what=".tir", latin1=True)
    except ConfigError as exc:
        raise TirError(str(exc)) from None
    data, messages = CACHE.get_or_build("tir", (str(p.resolve()), text),
                                        lambda: _parsed(text, p))
    for message in messages:
        warnings.warn(message, TirWarning, stacklevel=2)
    return data


def _parsed(text: str, path: Path) -> tuple[TirData, tuple[str, ...]]:
    """A parsed file and its warnings, the value :func:`read_tir` keeps in the ``tir``
    namespace of :data:`~lsd_ocp.cache.CACHE` by (absolute path, text): a config validates
    its tyre twice, a sweep once more for every point, and an unchanged file is parsed once."""
    data = parse_tir(text, path)
    return data, tuple(tir_warnings(data))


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
        raise TirError(f"{where}: expected a number, got '{v}'")
    return float(v)


def _out_of_range(name: str, value: float) -> str | None:
    """What is wrong with ``value`` for ``name`` (see :data:`RANGES`), None if plausible."""
    if not math.isfinite(value):
        return f"expected a finite number, got {value}"
    if name in RANGES:
        lo, hi, open_lo, signed, why = RANGES[name]
        mag = abs(value) if signed else value
        if (mag <= lo if open_lo else mag < lo) or mag > hi:
            low = f"{'>' if open_lo else '>='} {lo:g} and"
            rng = f"{'nonzero with magnitude' if signed else low} <= {hi:g}"
            return f"expected {rng} ({why}), got {value:g}"
    elif abs(value) > COEFFICIENT_LIMIT:
        return f"expected a magnitude <= {COEFFICIENT_LIMIT:g}, got {value:g}"
    return None


def _build(
    sections: tuple[TirSection, ...], path: Path | None, lines: Mapping[str, int] | None = None
) -> TirData:
    where = _where(path)
    lines = dict(lines or {})
    flat: dict[str, Value] = {}
    section_of: dict[str, str] = {}
    for sec in sections:
        flat.update(dict(sec.items))
        section_of.update(dict.fromkeys((k for k, _ in sec.items), sec.name))

    def at(name: str) -> str:
        line = f":{lines[name]}" if name in lines else ""
        sec = f" [{section_of[name]}]" if name in section_of else ""
        return f"{where}{line}:{sec} {name}"

    units = {k: str(v).lower() for sec in sections if sec.name == "UNITS" for k, v in sec.items}
    for key, accepted in _SI_UNITS.items():
        if key in units and units[key] not in accepted:
            raise TirError(
                f"{at(key)}: expected '{accepted[0]}', got '{units[key]}' (not supported: "
                "lsd-ocp reads SI .tir files only)"
            )
    length = units.get("LENGTH", "meter")
    if length not in _LENGTH_TO_M:
        raise TirError(f"{at('LENGTH')}: expected 'meter' or 'millimeter', got '{length}'")
    to_m = _LENGTH_TO_M[length]

    fmt_raw = flat.get("PROPERTY_FILE_FORMAT")
    fmt = str(fmt_raw).upper() if fmt_raw is not None else None
    fittyp_raw = flat.get("FITTYP")
    if fittyp_raw is not None and (isinstance(fittyp_raw, str) or fittyp_raw != int(fittyp_raw)):
        raise TirError(f"{at('FITTYP')}: expected an integer, got {fittyp_raw!r}")
    fittyp = int(fittyp_raw) if fittyp_raw is not None else None
    family = _family(fmt, fittyp, at("FITTYP" if fittyp is not None else "PROPERTY_FILE_FORMAT"))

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
        value = _float(flat, name, at(name))
        if value is None:
            coeffs[name] = default
            if name not in other:
                defaulted.append(name)
        else:
            coeffs[name] = value
    fnomin = _float(flat, "FNOMIN", at("FNOMIN"))
    assert fnomin is not None  # essential, checked above
    r0 = _float(flat, "UNLOADED_RADIUS", at("UNLOADED_RADIUS"))
    checked = {"FNOMIN": fnomin, **coeffs}
    if r0 is not None:
        checked["UNLOADED_RADIUS"] = r0 * to_m
    for name, value in checked.items():
        problem = _out_of_range(name, value)
        if problem:
            raise TirError(f"{at(name)}: {problem}")
    for d1, d2 in (("PDX1", "PDX2"), ("PDY1", "PDY2")):  # 4.E13 / 4.E23 at zero camber
        worst = min((-1.0, 2.0), key=lambda dfz: coeffs[d1] + coeffs[d2] * dfz)
        mu = coeffs[d1] + coeffs[d2] * worst
        if mu <= 0.0:
            raise TirError(
                f"{at(d2 if d2 in flat else d1)}: {d1} + {d2}*dfz (the peak friction) must stay "
                f"positive for loads from 0 to 3*FNOMIN (dfz from -1 to 2), got {mu:g} at "
                f"dfz = {worst:g}"
            )
    nompres = _float(flat, "NOMPRES", at("NOMPRES"))
    inflpres = _float(flat, "INFLPRES", at("INFLPRES"))
    longvl = _float(flat, "LONGVL", at("LONGVL"))
    for name, value in (("NOMPRES", nompres), ("INFLPRES", inflpres), ("LONGVL", longvl)):
        problem = None if value is None else _out_of_range(name, value)
        if problem:
            raise TirError(f"{at(name)}: {problem}")
    dpi = (inflpres - nompres) / nompres if nompres and inflpres is not None else 0.0
    side = str(flat.get("TYRESIDE", "LEFT")).upper()
    if side not in TYRESIDES:
        raise TirError(
            f"{at('TYRESIDE')}: expected one of {', '.join(TYRESIDES)}, got {flat['TYRESIDE']!r}"
        )
    return TirData(
        path=path,
        sections=sections,
        coefficients=MappingProxyType(coeffs),
        defaulted=tuple(defaulted),
        family=family,
        fnomin=fnomin,
        unloaded_radius=r0 * to_m if r0 is not None else None,
        longvl=longvl,
        fittyp=fittyp,
        property_file_format=fmt,
        tyreside=side,
        units=MappingProxyType(units),
        dpi=dpi if family == "MF61" else 0.0,
        lines=MappingProxyType(lines),
    )


# ---------------------------------------------------------------------------------------------
# warnings


def tir_warnings(data: TirData) -> list[str]:
    """What :func:`read_tir` warns about (one line each, naming the file); empty if nothing.

    * Force coefficients the file leaves out (taken as their MF defaults), when that looks like
      a truncated file: a pure-slip coefficient, part of a combined-slip group, or a whole
      combined-slip group of the last section of the file.  Camber terms (the vehicle models
      run at zero inclination) and pressure terms (without INFLPRES/NOMPRES) may be absent, as
      may a whole combined-slip group of a file fitted to pure slip only (Sedan_Pac02Tire).
    * Neither ``FITTYP`` nor ``PROPERTY_FILE_FORMAT`` given (PAC2002 is assumed), or the two
      naming different families (``FITTYP`` wins).
    * No ``[UNITS]`` section, or one without ``LENGTH``/``FORCE``/``ANGLE`` (SI is assumed).
    """
    name = data.name if data.path is None else _where(data.path)
    out: list[str] = []
    present = {k for sec in data.sections for k, _ in sec.items}
    defaulted = set(data.defaulted) - set(SCALING_NAMES) - _CAMBER - {"PKY4"}  # 2: neutral
    if data.dpi == 0.0:
        defaulted -= _PRESSURE
    last = next((s.name for s in reversed(data.sections) if s.items), None)
    missing: list[str] = []
    combined = {n for group in _COMBINED.values() for n in group}
    for sec, group in _COMBINED.items():
        relevant = [n for n in group if n in COEFFICIENT_DEFAULTS and n not in _CAMBER]
        relevant = [n for n in relevant if n in defaulted or n in present]
        gone = [n for n in relevant if n in defaulted]
        if gone and (len(gone) < len(relevant) or sec == last):
            missing += gone
    missing = [n for n in COEFFICIENT_DEFAULTS if n in defaulted and n not in combined] + [
        n for n in COEFFICIENT_DEFAULTS if n in missing
    ]
    if missing:
        out.append(
            f"{name}: {len(missing)} Fx/Fy coefficient(s) missing, taken as their MF defaults "
            f"(a truncated file?): {', '.join(missing)}"
        )
    fittyp, fmt = data.fittyp, data.property_file_format
    if fittyp is None and fmt is None:
        out.append(f"{name}: neither FITTYP nor PROPERTY_FILE_FORMAT is given; PAC2002 assumed")
    elif fittyp is not None and fmt is not None:
        try:
            by_format = _family(fmt, None, name)
        except TirError:
            by_format = None
        if by_format is not None and by_format != data.family:
            out.append(
                f"{name}: [MODEL] FITTYP = {fittyp} ({data.family}) and PROPERTY_FILE_FORMAT = "
                f"'{fmt}' ({by_format}) disagree; the {data.family} equations of FITTYP are used"
            )
    has_units = any(sec.name == "UNITS" for sec in data.sections)
    if not has_units:
        out.append(f"{name}: no [UNITS] section; SI units assumed (meter, newton, radian)")
    else:
        assumed = [
            f"{k} = '{v}'"
            for k, v in (("LENGTH", "meter"), ("FORCE", "newton"), ("ANGLE", "radian"))
            if k not in data.units
        ]
        if assumed:
            out.append(f"{name}: [UNITS] does not give {', '.join(assumed)}; assumed")
    return out


#: Static wheel loads outside this range of the nominal load are warned about.
LOAD_RATIO_RANGE = (0.25, 4.0)


def static_load_warning(car) -> str | None:
    """A warning when the car's static wheel loads are far from the tyre's nominal load.

    The static loads are m g b / (2 l) per front wheel and m g a / (2 l) per rear wheel; the
    nominal load is FNOMIN * LFZO of a ``.tir`` tyre (or ``Fz0`` of the simplified model).
    Outside :data:`LOAD_RATIO_RANGE` times the nominal load the Magic Formula's load terms
    (dfz, Eq 4.E2a) are extrapolated far beyond the fit: a 35 kN truck tyre on a 1,200 kg car.
    """
    v, tyre = car.vehicle, car.tyre
    g = 9.81
    loads = (v.mass * g * v.b / v.l / 2.0, v.mass * g * v.a / v.l / 2.0)
    tir = getattr(tyre, "tir_data", None)
    if tir is not None:
        nominal = tir.fnomin * tir.coefficients["LFZO"]
        what = f"{_where(tir.path) if tir.path else tir.name}: FNOMIN"
        if tir.coefficients["LFZO"] != 1.0:
            what += " * LFZO"
    else:
        nominal, what = float(tyre.Fz0), "tyre.Fz0"
    lo, hi = LOAD_RATIO_RANGE
    if all(lo * nominal <= fz <= hi * nominal for fz in loads):
        return None
    return (
        f"{what} = {nominal:.0f} N is far from the static wheel loads of {car.name} "
        f"({min(loads):.0f}-{max(loads):.0f} N, outside {lo:g}-{hi:g} x the nominal load); "
        "is this the right tyre?"
    )


def warn_static_loads(car) -> None:
    """Issue :func:`static_load_warning` as a :class:`TirWarning`, if any."""
    message = static_load_warning(car)
    if message:
        warnings.warn(message, TirWarning, stacklevel=2)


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
    lines = ["$ written by lsd-ocp (lsd_ocp.config.tir.write_tir)"]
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
