"""Shared job steps: checking output paths against the files a run reads
(:func:`check_outputs`) and default output names (cars load with
:meth:`lsd_ocp.api.car.Car.load`, ``diff=`` for ``--diff``)."""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def _data_files(data: Any) -> Iterable[Path]:
    """The data files (``.tir``, ``.csv``, ...) a loaded tree names (absolute after loading)."""
    from lsd_ocp.config.loader import PATH_SUFFIXES

    if isinstance(data, dict):
        for v in data.values():
            yield from _data_files(v)
    elif isinstance(data, list):
        for v in data:
            yield from _data_files(v)
    elif isinstance(data, str) and data.lower().endswith(PATH_SUFFIXES) and "\n" not in data:
        p = Path(data)
        if p.is_absolute() and p.is_file():
            yield p


def input_files(*paths: str | Path | None) -> list[Path]:
    """Every file a run reads from ``paths``: the files themselves, the section YAMLs they
    embed and the ``.tir`` / ``.csv`` files these name (``None`` entries and words such as
    ``open`` that are not files are skipped; a file that does not load adds only itself)."""
    from lsd_ocp.config.loader import load_data

    out: list[Path] = []
    for p in paths:
        if p is None or not Path(p).is_file():
            continue
        p = Path(p)
        out.append(p.resolve())
        if p.suffix.lower() not in (".yaml", ".yml"):
            continue
        try:
            data, src = load_data(p)
        except Exception:  # the run's own load reports what is wrong with it
            continue
        out += [f for f in src.files.values() if Path(f).is_file()]
        out += list(_data_files(data))
    return list(dict.fromkeys(out))


def check_outputs(
    output: str | Path,
    derived: Iterable[str | Path] = (),
    *,
    inputs: Iterable[str | Path | None] = (),
    option: str = "-o/--output",
    suffixes: tuple[str, ...] | None = (".h5",),
) -> Path:
    """Check, before any work, that a run may write ``output`` and ``derived`` (its PNGs, ...).

    ``inputs`` are the files named on the command line; the files they embed or reference
    are added (:func:`input_files`).  Raises :class:`~lsd_ocp.errors.InputError` naming
    ``option`` and the path (see :func:`lsd_ocp.results.check_output`).
    """
    from lsd_ocp.results import check_output

    return check_output(output, derived, option=option, inputs=input_files(*inputs),
                        suffixes=suffixes)


#: Longest file stem derived from a config's ``name`` (the suffixes such as ``_qss_speed.png``
#: must still fit the 255-byte file-name limit of common file systems).
MAX_STEM = 80


def safe_stem(name: str, fallback: str = "result") -> str:
    """A file-name stem from a config's free-text ``name``: characters other than letters,
    digits, ``.``, ``_``, ``+`` and ``-`` become ``_`` (so a name can never hold a path
    separator, ``..`` or a newline), leading dots are dropped and the stem is cut to
    :data:`MAX_STEM` characters; an empty result is ``fallback``."""
    stem = re.sub(r"[^A-Za-z0-9._+-]", "_", str(name)).lstrip(".")[:MAX_STEM]
    return stem or fallback


def default_output(name: str, tail: str, fallback: str = "result") -> Path:
    """``results/<safe name><tail>``: the default output of a run of the config ``name``."""
    return Path("results") / f"{safe_stem(name, fallback)}{tail}"
