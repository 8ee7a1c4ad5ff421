"""Named parameter vectors: which name lives in which slice of one vector.

A :class:`ParameterLayout` is an ordered list of ``(name, size)`` entries.  It lays out the
parameter vector ``p`` of the NLPs built on the models, the QSS problems
(:data:`lsd_ocp.qss.gg_problem.GG_PARAMETERS`, :data:`lsd_ocp.qss.grid.FEASIBILITY_PARAMETERS`)
and the transient OCP, and the parameter input of the OCP's model Functions
(:mod:`lsd_ocp.ocp.parameters`).  Code reads parameters by name
(``layout.get(p, "friction")``, numeric or symbolic ``p``) and builds vectors by name
(``layout.pack(U=20.0, ...)`` numeric, ``layout.stack(U=U, ...)`` symbolic), never by position,
so new parameters can be appended to a layout without changing its callers.

A layout may carry *defaults*: a mapping (read when a vector is packed, so its owner may update
it in place) of values used for the names a :meth:`~ParameterLayout.pack` call leaves out.  The
transient OCP's car parameters (:mod:`lsd_ocp.ocp.car_parameters`) use it: the model's layout
defaults to the values of the car the model is bound to.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["ParameterLayout"]


class ParameterLayout:
    """An ordered set of named slices of one parameter vector.

    Parameters
    ----------
    entries : iterable of (str, int)
        Names and sizes, in vector order.
    defaults : mapping, optional
        Values of some names, used by :meth:`pack` and :meth:`stack` where a call does not
        give them.  The mapping is kept (not copied): its owner may change it in place.
        Layouts compare and hash by their entries only.
    """

    def __init__(self, entries: Iterable[tuple[str, int]],
                 defaults: Mapping[str, Any] | None = None) -> None:
        self._defaults: Mapping[str, Any] = defaults if defaults is not None else {}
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

    @property
    def defaults(self) -> Mapping[str, Any]:
        """The default values (see the class docstring); may be empty."""
        return self._defaults

    def extended(self, *entries: tuple[str, int],
                 defaults: Mapping[str, Any] | None = None) -> ParameterLayout:
        """This layout followed by ``entries`` (this one stays the prefix of the result).

        The result keeps this layout's defaults mapping (the same object) unless ``defaults``
        is given; then it has those (this layout's must be empty)."""
        if defaults is not None and self._defaults:
            raise ValueError("the layout already has defaults")
        return ParameterLayout((*self._entries, *entries),
                               self._defaults if defaults is None else defaults)

    def prefix(self, layout: ParameterLayout) -> slice:
        """The slice that holds ``layout``'s vector: ``layout`` must be a prefix of this one."""
        if self._entries[:len(layout.entries)] != layout.entries:
            raise ValueError(f"{layout!r} is not the prefix of {self!r}")
        return slice(0, layout.size)

    def get(self, vector: Any, name: str) -> Any:
        """The entry ``name`` of ``vector`` (numeric or CasADi symbolic): its element for a
        size-1 parameter, its slice otherwise."""
        s = self.slice(name)
        return vector[s.start] if s.stop - s.start == 1 else vector[s]

    def split(self, vector: Any) -> dict[str, Any]:
        """``{name: vector[slice]}`` (numeric or CasADi symbolic ``vector``)."""
        return {name: vector[s] for name, s in self._slices.items()}

    def pack(self, values: Mapping[str, Any] | None = None, **kw: Any) -> np.ndarray:
        """The numeric vector of ``values`` (every name of the layout, by name)."""
        given = self._check(values, kw)
        out = np.zeros(self._size)
        for name, s in self._slices.items():
            out[s] = np.asarray(given[name], dtype=float).ravel()
        return out

    def stack(self, values: Mapping[str, Any] | None = None, **kw: Any) -> Any:
        """The CasADi column of ``values`` (every name of the layout, by name; symbols or
        numbers), in vector order: the symbolic counterpart of :meth:`pack`."""
        given = self._check(values, kw)
        return ca.vertcat(*(given[name] for name in self.names))

    def _check(self, values: Mapping[str, Any] | None, kw: Mapping[str, Any]) -> dict[str, Any]:
        """``values`` and ``kw`` merged over the defaults; KeyError unless they name exactly
        the layout's names."""
        given = {**{n: v for n, v in self._defaults.items() if n in self._slices},
                 **(values or {}), **kw}
        unknown = [n for n in given if n not in self._slices]
        missing = [n for n in self.names if n not in given]
        if unknown or missing:
            raise KeyError(f"parameter values must name exactly {', '.join(self.names)}"
                           + (f"; unknown: {', '.join(unknown)}" if unknown else "")
                           + (f"; missing: {', '.join(missing)}" if missing else ""))
        return given
