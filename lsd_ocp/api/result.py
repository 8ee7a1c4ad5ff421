"""The common shape of the study API's result objects, and :func:`load` for any result file.

Every result (:class:`Result` subclass) holds its arrays with units (:meth:`Result.arrays`,
each a :class:`lsd_ocp.results.Var`), says whether its solves converged
(:attr:`Result.converged`) and carries the solver statistics (:attr:`Result.stats`).
:meth:`Result.to_hdf5` writes the same file the CLI writes; :meth:`Result.plot` returns
matplotlib figures and writes nothing; :meth:`Result.save_plots` writes them as PNGs.
:func:`load` reads any file lsd-ocp writes back into its result class.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

from lsd_ocp import results
from lsd_ocp.errors import InputError

__all__ = ["Result", "load", "register"]

#: Result classes by the order they were registered; :func:`load` asks each in turn.
_KINDS: list[type[Result]] = []


class Result(ABC):
    """Base of the API's results (see the module docstring)."""

    #: The ``kind`` attribute of the result file this class writes and reads.
    kind: ClassVar[str]
    #: ``savefig`` options of :meth:`save_plots` (the CLI's resolution and crop of this kind,
    #: e.g. :data:`lsd_ocp.plots.SAVEFIG`).
    savefig: ClassVar[dict[str, Any]] = {}

    @property
    @abstractmethod
    def converged(self) -> bool:
        """True when every solve behind this result converged."""

    @property
    def stats(self) -> dict[str, Any]:
        """Solver statistics (iterations, wall times, status, problem size, ...)."""
        return {}

    @abstractmethod
    def arrays(self) -> dict[str, results.Var]:
        """The result's arrays by name, each with its units, dimensions and description."""

    @abstractmethod
    def to_result_file(self) -> results.ResultFile:
        """The in-memory result file (what :meth:`to_hdf5` writes)."""

    @classmethod
    @abstractmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> Result:
        """The result held by ``rf`` (read from ``path``); raises InputError naming the file
        and what is missing when the file does not hold one."""

    @classmethod
    def matches(cls, rf: results.ResultFile) -> bool:
        """Whether ``rf`` holds a result of this class (default: its ``kind`` attribute)."""
        return rf.kind == cls.kind

    @abstractmethod
    def plot(self, **options: Any) -> dict[str, Any]:
        """Matplotlib figures by name (the suffix of their PNG); nothing is written."""

    def to_hdf5(self, path: str | Path) -> Path:
        """Write the result file (atomically, as the CLI does); returns its path."""
        return results.write(path, self.to_result_file())

    def save_plots(self, stem: str | Path, **options: Any) -> list[Path]:
        """Write :meth:`plot`'s figures as ``<stem>_<name>.png`` (``<stem>.png`` for the
        figure named ``""``) and close them; returns the paths."""
        import matplotlib.pyplot as plt

        out = []
        for name, fig in self.plot(**options).items():
            png = Path(f"{stem}_{name}.png" if name else f"{stem}.png")
            try:
                out.append(results.save_figure(fig, png, **self.savefig))
            finally:
                plt.close(fig)
        return out


def register(cls: type[Result]) -> type[Result]:
    """Class decorator: make :func:`load` read files of ``cls.kind`` into ``cls``."""
    _KINDS.append(cls)
    return cls


def load(path: str | Path) -> Result:
    """Read any result file lsd-ocp writes (``gg``, ``lap``, ``fit``, ``phases``, ``sim``,
    ``diff-map``, ``sweep``) back into its result object.

    Raises
    ------
    InputError
        The file is missing, is not an HDF5 result file of lsd-ocp, or holds no known kind.
    """
    path = Path(path)
    rf = results.read_checked(path)
    for cls in _KINDS:
        if cls.matches(rf):
            return cls.from_result_file(rf, path)
    known = ", ".join(dict.fromkeys(c.kind for c in _KINDS))
    raise InputError(f"{path}: kind: expected a result file of lsd-ocp ({known}), "
                     f"got kind {rf.kind!r}")
