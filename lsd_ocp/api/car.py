"""A car of the study API: a validated car config with the file and YAML tree it came from.

:class:`Car` is immutable; :meth:`Car.with_diff` and :meth:`Car.with_values` return new cars.
Overrides use the key paths of sweep files (``vehicle.mass``,
``differential.ramp_angle_drive_deg``, ``tyre.lmux``, list items by number) and raise the same
one-line :class:`~lsd_ocp.errors.ConfigError` that ``lsd-ocp check`` prints for the file.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from lsd_ocp.config.car import CarConfig
from lsd_ocp.config.loader import Source, dump_resolved, expect_kind, load_data, validate
from lsd_ocp.config.overrides import set_path
from lsd_ocp.errors import ConfigError

__all__ = ["Car"]

#: The differential words :meth:`Car.with_diff` takes besides files and configs.
DIFF_WORDS = ("open", "locked")


@dataclass(frozen=True, eq=False)
class Car:
    """A validated car (:class:`~lsd_ocp.config.car.CarConfig`, SI units after loading).

    Attributes
    ----------
    config : CarConfig
        The validated parameters.
    data : dict
        The resolved YAML tree (embedded files read, relative paths made absolute).
    source : Source
        The file and line of every key of ``data`` (for error messages).
    path : Path or None
        The car file, or None for a car built in memory.
    """

    config: CarConfig
    data: dict[str, Any]
    source: Source
    path: Path | None = None

    @classmethod
    def load(cls, path: str | Path, *, diff: str | Path | None = None) -> Car:
        """Read and validate a car file; raises ConfigError with one line per problem.

        ``diff`` (``"open"``, ``"locked"`` or a differential file, the CLI's ``--diff``)
        replaces the car's differential *before* validation, so a car whose own differential
        does not validate loads with another one; errors in the differential name ``diff``'s
        file, and a file of another kind is the CLI's ``--diff`` error.
        """
        data, src = load_data(path)
        if diff is None:
            expect_kind(data, path, "car")
        else:
            data = _put_diff(data, src, diff)
        return cls(validate(data, CarConfig, src), data, src, Path(path))

    @classmethod
    def from_config(cls, config: CarConfig, *, path: str | Path | None = None,
                    data: Mapping[str, Any] | None = None, source: Source | None = None) -> Car:
        """A car from an already validated config (for example a track file's vehicle)."""
        tree = copy.deepcopy(dict(data)) if data is not None else config.model_dump(mode="json")
        where = Path(path) if path is not None else Path("<car>")
        return cls(config, tree, source or Source(files={(): where}), None if path is None
                   else Path(path))

    @property
    def name(self) -> str:
        """The car's ``name``."""
        return self.config.name

    @property
    def yaml_text(self) -> str:
        """The resolved YAML text of the car (what result files store as ``config_yaml``)."""
        return dump_resolved(self.data)

    def __repr__(self) -> str:
        where = f" from {self.path}" if self.path is not None else ""
        return f"Car({self.name!r}, {self.config.differential.type} differential{where})"

    def with_diff(self, diff: str | Path | BaseModel | Mapping[str, Any]) -> Car:
        """This car with another differential: ``"open"``, ``"locked"``, a differential YAML
        file, a :class:`~lsd_ocp.config.differential.DiffConfig` or a mapping of its keys."""
        src = Source(files=dict(self.source.files), lines=dict(self.source.lines))
        data = _put_diff(copy.deepcopy(self.data), src, diff)
        return Car(validate(data, CarConfig, src), data, src, self.path)

    def with_values(self, values: Mapping[str, Any]) -> Car:
        """This car with the values at ``values``' key paths replaced (sweep-file key paths).

        Raises
        ------
        ConfigError
            One line per bad value, ``<car file>: key.path: what was expected (set by
            with_values)``, or a key path that runs into a value rather than a section.
        """
        data = copy.deepcopy(self.data)
        src = Source(files=dict(self.source.files), lines=dict(self.source.lines))
        where = _display(self.source.locate(())[0])
        problems = []
        for key, value in values.items():
            try:
                set_path(data, str(key), value)
            except ValueError as exc:
                problems.append(f"{where}: {key}: {exc} (set by with_values)")
                continue
            _drop(src, tuple(int(p) if p.lstrip("-").isdigit() else p
                             for p in str(key).split(".")))
        if problems:
            raise ConfigError(problems)
        try:
            config = validate(data, CarConfig, src)
        except ConfigError as exc:
            raise ConfigError([_mark(m, values) for m in exc.messages]) from None
        return Car(config, data, src, self.path)

    def save(self, path: str | Path) -> Path:
        """Write the resolved car YAML to ``path`` (atomically); returns the path."""
        from lsd_ocp.results import write_text

        return write_text(path, self.yaml_text)

    @classmethod
    def from_yaml_text(cls, text: str, *, path: str | Path | None = None) -> Car:
        """A car from resolved YAML text (a result file's ``config_yaml``: embedded files
        already read, data-file paths absolute); ``path`` is the file it came from, named in
        error messages (default ``<config_yaml>``).  Raises ConfigError as :meth:`load`."""
        import yaml

        where = Path(path) if path is not None else Path("<config_yaml>")
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{where}: config_yaml: not YAML text: "
                              f"{' '.join(str(exc).split())}") from None
        src = Source(files={(): where})
        return cls(validate(data, CarConfig, src), data, src,
                   None if path is None else Path(path))


def _put_diff(data: Any, src: Source,
              diff: str | Path | BaseModel | Mapping[str, Any]) -> Any:
    """``data`` (a car's YAML tree) with its ``differential`` replaced by ``diff`` (a word of
    :data:`DIFF_WORDS`, a differential file, a config or a mapping of its keys); ``src`` is
    updated in place to locate the new keys (in ``diff``'s file).  A differential file of
    another kind raises the CLI's ``--diff`` error; ``data`` that is not a mapping is returned
    unchanged (its validation reports it)."""
    dsrc = None
    if isinstance(diff, BaseModel):
        ddata = diff.model_dump(mode="json")
    elif isinstance(diff, Mapping):
        ddata = copy.deepcopy(dict(diff))
    elif str(diff) in DIFF_WORDS:
        ddata = {"type": str(diff)}
    else:
        ddata, dsrc = load_data(diff)
        expect_kind(ddata, diff, "differential", "--diff")  # the CLI's message
    if not isinstance(data, dict):
        return data
    _drop(src, ("differential",))
    if dsrc is not None:
        src.files[("differential",)] = Path(diff).resolve()
        for k, line in dsrc.lines.items():
            src.lines[("differential", *k)] = line
    return {**data, "differential": ddata}


def _drop(src: Source, key: tuple[Any, ...]) -> None:
    """Forget the lines of ``key`` and below (their values no longer come from the file)."""
    for k in [k for k in src.lines if k[: len(key)] == key]:
        del src.lines[k]


def _display(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _mark(message: str, values: Mapping[str, Any]) -> str:
    """Mark a validation message about an overridden key as set by ``with_values`` (without
    the file's line, which holds the value replaced)."""
    parts = message.split(": ", 2)
    if len(parts) == 3 and any(parts[1] == k or parts[1].startswith(f"{k}.")
                               or parts[1].startswith(f"{k}[") for k in values):
        where = re.sub(r":\d+$", "", parts[0])
        return f"{where}: {parts[1]}: {parts[2]} (set by with_values)"
    return message
