"""Named parameter vectors of the transient OCP: which name lives in which slice.

The NLP's parameter vector ``p`` (``OcpProblem.p0``) and the parameter input ``params`` of the
OCP model Functions (``"ocp_rhs"``, ``"ocp_outputs"``, ``"ocp_load_residual"``) are laid out
by a :class:`ParameterLayout`: an ordered list of ``(name, size)`` entries.  Code reads and
writes parameters by name (``problem.parameter("friction")``,
``problem.set_parameters(friction=0.85)``), never by position, so new parameters can be
appended to a layout without changing its callers.

The model's layout (:data:`MODEL_PARAMETERS`) is the prefix of the NLP's
(:meth:`ParameterLayout.extended`); the NLP appends the mesh data:

==================  ======  ===========================================================
name                size    meaning
==================  ======  ===========================================================
``friction``        1       road friction scale λμ (Sec 7.3.1), -
``eps_dw``          1       width of the regularised Coulomb clutch law, rad/s
``h``               1       mesh step, m
``nominal_time``    1       time the objective is divided by, s
``kappa``           N d     track curvature at the collocation points, 1/m
``kappa_start``     1       track curvature at s = 0 (the open start's load residual), 1/m
==================  ======  ===========================================================
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["MODEL_PARAMETERS", "ParameterLayout"]


class ParameterLayout:
    """An ordered set of named slices of one parameter vector.

    Parameters
    ----------
    entries : iterable of (str, int)
        Names and sizes, in vector order.
    """

    def __init__(self, entries: Iterable[tuple[str, int]]) -> None:
        self._entries: tuple[tuple[str, int], ...] = tuple((str(n), int(k)) for n, k in entries)
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in self._entries:
            if name in self._slices:
                raise ValueError(f"parameter {name!r} appears twice in the layout")
            if size < 1:
                raise ValueError(f"parameter {name!r} must have a size >= 1, got {size}")
            self._slices[name] = slice(start, start + size)
            start += size
        self._size = start

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names, in vector order."""
        return tuple(n for n, _ in self._entries)

    @property
    def entries(self) -> tuple[tuple[str, int], ...]:
        """``(name, size)`` per parameter, in vector order."""
        return self._entries

    @property
    def size(self) -> int:
        """Length of the whole vector."""
        return self._size

    def __contains__(self, name: object) -> bool:
        return name in self._slices

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ParameterLayout) and other._entries == self._entries

    def __hash__(self) -> int:
        return hash(self._entries)

    def __repr__(self) -> str:
        return f"ParameterLayout({', '.join(f'{n}[{k}]' for n, k in self._entries)})"

    def slice(self, name: str) -> slice:
        """The slice of ``name`` in the vector."""
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"no parameter {name!r} (the layout has "
                           f"{', '.join(self.names)})") from None

    def extended(self, *entries: tuple[str, int]) -> ParameterLayout:
        """This layout followed by ``entries`` (this one stays the prefix of the result)."""
        return ParameterLayout((*self._entries, *entries))

    def prefix(self, layout: ParameterLayout) -> slice:
        """The slice that holds ``layout``'s vector: ``layout`` must be a prefix of this one."""
        if self._entries[:len(layout.entries)] != layout.entries:
            raise ValueError(f"{layout!r} is not the prefix of {self!r}")
        return slice(0, layout.size)

    def split(self, vector: Any) -> dict[str, Any]:
        """``{name: vector[slice]}`` (numeric or CasADi symbolic ``vector``)."""
        return {name: vector[s] for name, s in self._slices.items()}

    def pack(self, values: Mapping[str, Any] | None = None, **kw: Any) -> np.ndarray:
        """The numeric vector of ``values`` (every name of the layout, by name)."""
        given = {**(values or {}), **kw}
        unknown = [n for n in given if n not in self._slices]
        missing = [n for n in self.names if n not in given]
        if unknown or missing:
            raise KeyError(f"parameter values must name exactly {', '.join(self.names)}"
                           + (f"; unknown: {', '.join(unknown)}" if unknown else "")
                           + (f"; missing: {', '.join(missing)}" if missing else ""))
        out = np.zeros(self._size)
        for name, s in self._slices.items():
            out[s] = np.asarray(given[name], dtype=float).ravel()
        return out


#: Parameters of the OCP model Functions (input ``params``), the prefix of the NLP's layout.
MODEL_PARAMETERS = ParameterLayout((("friction", 1), ("eps_dw", 1)))
