"""An in-process cache of objects per NLP structure, bounded by the structures' size.

The transient job keeps, per problem structure (mesh, mode, collocation), the MX graph of the
NLP (:mod:`lsd_ocp.ocp.problem`) and the IPOPT solvers built on it (cold and warm-start
options, :mod:`lsd_ocp.ocp.solve`).  Keeping the meshes of a manoeuvre's mesh sequence means a
re-solve (sweep point, friction) rebuilds nothing; keeping them on a circuit costs memory
(~4 kB per variable and structure: Brands Hatch's 24/12/6/3 m chain peaked at 1.27 GiB with all
kept, 1.03 GiB with a 100 000-variable budget, 0.91 GiB with one structure at a time).  So the
least recently used structures are dropped, all their entries together, once the structures
held would total more than :data:`MAX_CACHED_VARIABLES` decision variables.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

__all__ = ["MAX_CACHED_VARIABLES", "StructureCache"]

#: Budget of decision variables summed over the structures a cache holds.
MAX_CACHED_VARIABLES = 50_000


class StructureCache:
    """LRU cache of ``(structure, entry)`` -> value with a size (variables) per structure."""

    def __init__(self) -> None:
        self._items: dict[tuple[Hashable, Hashable], Any] = {}  # insertion order = recency
        self._sizes: dict[Hashable, int] = {}

    def get(self, structure: Hashable, entry: Hashable = None) -> Any:
        """The value stored for ``(structure, entry)`` (marked most recently used) or None."""
        value = self._items.pop((structure, entry), None)
        if value is not None:
            self._items[(structure, entry)] = value
        return value

    def put(self, structure: Hashable, size: int, value: Any, entry: Hashable = None) -> None:
        """Store ``value``; first drop the least recently used other structures until the ones
        left plus this one (``size`` variables) fit in :data:`MAX_CACHED_VARIABLES`."""
        self._sizes[structure] = int(size)
        while True:
            others = [s for s in dict.fromkeys(k[0] for k in self._items) if s != structure]
            if not others or sum(self._sizes[s] for s in others) + size <= MAX_CACHED_VARIABLES:
                break
            oldest = others[0]
            for k in [k for k in self._items if k[0] == oldest]:
                del self._items[k]
            del self._sizes[oldest]
        self._items[(structure, entry)] = value

    def structures(self) -> list[Hashable]:
        """The structures held, least recently used first."""
        return list(dict.fromkeys(k[0] for k in self._items))

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        """Forget everything."""
        self._items.clear()
        self._sizes.clear()
