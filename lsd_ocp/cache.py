"""The one in-process cache of lsd-ocp: built models, compiled solvers and reusable solutions.

Everything that is expensive to build and safe to reuse within a process lives in
:data:`CACHE`, one :class:`Cache` split into named *namespaces*.  Each namespace has a size
budget and drops its least recently used *groups* first once the groups it holds would exceed
that budget.  A group is the unit of eviction: usually one key, but the NLP-structure
namespaces store several entries (the NLP graph, the cold and the warm IPOPT solver) under
one structure and weigh the structure by its decision variables.

The namespaces, their budgets and what they hold (see ``docs/architecture.md``):

=====================  ==========  =========================================================
namespace              budget      holds
=====================  ==========  =========================================================
``tir``                32 files    parsed ``.tir`` files and their warnings, by path and text
``gg_solver``          8 solvers   GG-V solvers (vehicle model + IPOPT NLP) per car
``ggv_map``            8 maps      GG-V maps used as QSS lap / transient guess inputs
``ocp_model``          8 models    Chapter 7 OCP models per (car, mode, settings); the car
                                   without its named NLP parameters (issue 17)
``ocp_nlp``            50 000 var  transcribed NLP graphs per mesh structure (by variables)
``ocp_solver``         50 000 var  IPOPT solvers per mesh structure (cold / warm starts)
``locked_solution``    1 solution  the last converged locked lap (the optimal warm start)
``fit_model``          4 models    passive plate-fit residual models per clutch friction law
``sweep``              8 objects   per-worker tracks of a sweep (its solvers: ``gg_solver``...)
``track_source``       32 files    where each key of a loaded track file is (error lines)
=====================  ==========  =========================================================

The two ``ocp_*`` namespaces keep, per problem structure (mesh, mode, collocation; the
structure is the group), the MX graph of the transcribed NLP (:mod:`lsd_ocp.ocp.problem`) and
the IPOPT solvers built on it (cold and warm-start options, :mod:`lsd_ocp.ocp.solve`).
Keeping the meshes of a manoeuvre's mesh sequence means a re-solve (sweep point, friction)
rebuilds nothing; keeping them on a circuit costs memory (~4 kB per variable and structure:
Brands Hatch's 24/12/6/3 m chain peaked at 1.27 GiB with all kept, 1.03 GiB with a
100 000-variable budget, 0.91 GiB with one structure at a time).  So the least recently used
structures are dropped, all their entries together, once the structures held would total more
than 50 000 decision variables.

A second run of the same car therefore reuses its solver, and each sweep worker process
builds its solver once.  The ``ocp_model`` key leaves out the car's named NLP parameters
(mass, CG height, yaw inertia, weight and roll distribution, brake and drive split, power,
and in the passive mode the differential's: :mod:`lsd_ocp.ocp.car_parameters`), so a car
that differs only in them re-solves the same model, graph and solver with its values.
:func:`clear` (also ``lsd_ocp.clear_cache()``) forgets everything, or one namespace;
:meth:`Cache.stats` reports entries, sizes, budgets, hits and misses.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["BUDGETS", "CACHE", "Cache", "NamespaceStats", "clear"]

T = TypeVar("T")

#: Size budget per namespace (entries, or decision variables for the ``ocp_*`` namespaces).
BUDGETS: dict[str, int] = {
    "tir": 32,
    "gg_solver": 8,
    "ggv_map": 8,
    "ocp_model": 8,
    "ocp_nlp": 50_000,
    "ocp_solver": 50_000,
    "locked_solution": 1,
    "fit_model": 4,
    "sweep": 8,
    "track_source": 32,
}


@dataclass(frozen=True)
class NamespaceStats:
    """What one namespace holds: entries, groups, summed group size, budget, hits, misses."""

    entries: int
    groups: int
    size: int
    budget: int
    hits: int
    misses: int


class _Namespace:
    def __init__(self, budget: int) -> None:
        self.budget = int(budget)
        # group -> {entry key -> value}; OrderedDict order = recency of the group
        self.groups: OrderedDict[Hashable, dict[Hashable, Any]] = OrderedDict()
        self.sizes: dict[Hashable, int] = {}
        self.hits = 0
        self.misses = 0

    def get(self, group: Hashable, key: Hashable) -> Any:
        entries = self.groups.get(group)
        if entries is None or key not in entries:
            self.misses += 1
            return None
        self.groups.move_to_end(group)
        self.hits += 1
        return entries[key]

    def put(self, group: Hashable, key: Hashable, value: Any, size: int) -> None:
        self.sizes[group] = max(int(size), 1)
        while True:
            others = [g for g in self.groups if g != group]
            if not others or sum(self.sizes[g] for g in others) + self.sizes[group] <= self.budget:
                break
            oldest = others[0]
            del self.groups[oldest]
            del self.sizes[oldest]
        self.groups.setdefault(group, {})[key] = value
        self.groups.move_to_end(group)

    def stats(self) -> NamespaceStats:
        return NamespaceStats(
            entries=sum(len(e) for e in self.groups.values()), groups=len(self.groups),
            size=sum(self.sizes[g] for g in self.groups), budget=self.budget,
            hits=self.hits, misses=self.misses)


class Cache:
    """Named, size-bounded LRU stores (see the module docstring for the namespaces)."""

    def __init__(self, budgets: dict[str, int] | None = None) -> None:
        self._budgets = dict(BUDGETS if budgets is None else budgets)
        self._spaces: dict[str, _Namespace] = {}

    def _space(self, namespace: str) -> _Namespace:
        space = self._spaces.get(namespace)
        if space is None:
            if namespace not in self._budgets:
                raise KeyError(f"unknown cache namespace {namespace!r} "
                               f"(known: {', '.join(sorted(self._budgets))})")
            space = self._spaces[namespace] = _Namespace(self._budgets[namespace])
        return space

    def get(self, namespace: str, key: Hashable, *, group: Hashable = None) -> Any:
        """The value stored under ``key`` (in ``group``, default: the key itself), or None.
        A hit marks the group most recently used."""
        return self._space(namespace).get(key if group is None else group, key)

    def put(self, namespace: str, key: Hashable, value: Any, *, group: Hashable = None,
            size: int = 1) -> Any:
        """Store ``value`` (not None) and return it.  ``size`` weighs its group against the
        namespace budget; least recently used other groups are dropped until it fits (a
        group larger than the budget on its own is still kept, alone)."""
        if value is None:
            raise ValueError("the cache does not store None")
        self._space(namespace).put(key if group is None else group, key, value, size)
        return value

    def get_or_build(self, namespace: str, key: Hashable, build: Callable[[], T], *,
                     group: Hashable = None, size: int | Callable[[T], int] = 1) -> T:
        """The cached value of ``key``, or ``build()`` stored under it (``size`` may be a
        function of the built value)."""
        hit = self.get(namespace, key, group=group)
        if hit is not None:
            return hit
        value = build()
        self.put(namespace, key, value, group=group,
                 size=size(value) if callable(size) else size)
        return value

    def groups(self, namespace: str) -> list[Hashable]:
        """The groups of ``namespace``, least recently used first."""
        return list(self._space(namespace).groups)

    def set_budget(self, namespace: str, budget: int) -> None:
        """Change a namespace's budget (applies from its next store)."""
        self._budgets[namespace] = int(budget)
        self._space(namespace).budget = int(budget)

    def clear(self, namespace: str | None = None) -> None:
        """Forget every stored object, or those of one namespace (statistics are kept)."""
        spaces = self._spaces.values() if namespace is None else [self._space(namespace)]
        for space in spaces:
            space.groups.clear()
            space.sizes.clear()

    def stats(self) -> dict[str, NamespaceStats]:
        """Entries, groups, sizes, budgets, hits and misses of every namespace."""
        return {name: self._space(name).stats() for name in sorted(self._budgets)}


#: The process-wide cache.  Sweep workers are separate processes, each with its own.
CACHE = Cache()


def clear(namespace: str | None = None) -> None:
    """Forget what :data:`CACHE` holds (everything, or one namespace)."""
    CACHE.clear(namespace)
