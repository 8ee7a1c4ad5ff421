"""Resumable sweep results: one HDF5 file, rewritten atomically after every finished point.

Every time a point finishes, the whole file is written to a temporary file beside the target
and renamed over it (:func:`lsd_ocp.results.write`), so a sweep killed at any moment leaves
the file as it was after its last finished point, never half-written.  Rewriting costs a few
milliseconds for thousands of points, far below the cost of one point.

Layout (``kind = "sweep"``):

* root attributes: ``config_yaml`` (the resolved sweep), ``config_file``, ``name``,
  ``base_hash`` (see :meth:`lsd_ocp.sweeps.spec.Sweep.base_hash`), ``parameters`` (the key
  paths, as JSON), ``metric``, ``objective``, ``objective_units``, ``objective_sense``;
* group ``points``, one row per recorded point (dimension ``point``, in the order they
  finished): ``key`` (canonical JSON of the point's values), ``values_json``, one numeric
  dataset per numeric parameter (named by its key path), ``status`` (``done`` / ``failed``),
  ``reason`` (why a point failed; empty when done), ``objective``, ``wall_time``, ``worker``,
  ``finished`` (ISO 8601 UTC), scalar outputs ``out_<name>`` (NaN where a point has none),
  text outputs ``info_<name>`` (empty where a point has none; e.g. ``info_ipopt_status`` of
  the transient metric) and, for the GG areas, ``speeds`` and ``gg_area`` (point x speed,
  NaN-padded).

A re-run refuses a file whose ``base_hash`` or parameter key paths differ from the sweep's, so
results of different base configs are never mixed.

Besides the store, this module holds what reads a sweep's records on its grid
(:class:`SweepGrid`, made from a loaded sweep or from a result file's ``config_yaml``):
:func:`best_point` (the optimum) and :func:`format_table` (the table ``lsd-ocp sweep``
prints), used by the plots (:mod:`lsd_ocp.sweeps.plots`) and the API's ``SweepResult``.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.errors import InputError

__all__ = ["DONE", "FAILED", "PointRecord", "SweepGrid", "SweepStore", "best_point",
           "format_table", "read_records", "records_file"]

DONE = "done"
FAILED = "failed"


@dataclass
class PointRecord:
    """The outcome of one point: its key and values, ``done`` or ``failed`` with the reason,
    the objective, named scalar outputs, named text outputs (``info``) and per-speed arrays
    (GG areas).  A failed point may carry outputs too (e.g. the iterations of an unconverged
    solve), never an objective."""

    key: str
    values: dict[str, Any]
    status: str
    reason: str = ""
    objective: float = math.nan
    outputs: dict[str, float] = field(default_factory=dict)
    speeds: list[float] = field(default_factory=list)
    gg_area: list[float] = field(default_factory=list)
    info: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0
    worker: str = ""
    finished: str = ""

    @property
    def ok(self) -> bool:
        return self.status == DONE


class SweepStore:
    """The records of one sweep, backed by an HDF5 file (or held in memory only).

    Parameters
    ----------
    path : Path or None
        The HDF5 file; read if it exists.  None keeps the records in memory only (nothing
        is ever written; the sweep cannot be resumed).
    base_hash : str
        Hash of the resolved base config; an existing file with another hash is refused.
    parameters : list of str
        The sweep's key paths; an existing file with other key paths is refused.
    attrs : dict
        Root attributes stored on every write (name, config, objective, ...).
    """

    def __init__(self, path: str | Path | None, *, base_hash: str, parameters: list[str],
                 attrs: dict[str, Any] | None = None):
        self.path = None if path is None else Path(path)
        self.base_hash = base_hash
        self.parameters = list(parameters)
        self.attrs = dict(attrs or {})
        self.records: dict[str, PointRecord] = {}
        if self.path is not None and self.path.exists():
            self._load()

    # ---------------------------------------------------------------- reading
    def _load(self) -> None:
        assert self.path is not None
        try:
            rf = results.read(self.path)
        except OSError as exc:
            raise InputError(f"{self.path}: not a readable sweep file ({exc})") from None
        if rf.kind != "sweep":
            raise InputError(f"{self.path}: holds a {rf.kind or 'non-lsd-ocp'} result, not a "
                             "sweep; choose another output file")
        old_hash = str(rf.attrs.get("base_hash", ""))
        if old_hash != self.base_hash:
            raise InputError(
                f"{self.path}: was written by a sweep with a different base config "
                f"(base hash {old_hash[:12]} here, {self.base_hash[:12]} now); refusing to mix "
                "results -- choose another output file (-o) or delete this one")
        old_params = json.loads(str(rf.attrs.get("parameters", "[]")))
        if old_params != self.parameters:
            raise InputError(
                f"{self.path}: was written by a sweep over {', '.join(old_params)}; this sweep "
                f"varies {', '.join(self.parameters)}; choose another output file (-o)")
        for rec in read_records(rf):
            self.records[rec.key] = rec

    # ---------------------------------------------------------------- queries
    def get(self, key: str) -> PointRecord | None:
        return self.records.get(key)

    def finished(self, key: str, *, retry_failed: bool = False) -> bool:
        """Whether ``key`` needs no run: it is done, or failed and ``retry_failed`` is off."""
        rec = self.records.get(key)
        if rec is None:
            return False
        return rec.ok or not retry_failed

    # ---------------------------------------------------------------- writing
    def add(self, record: PointRecord, *, write: bool = True) -> None:
        """Record a point (replacing an earlier record of it) and rewrite the file."""
        self.records.pop(record.key, None)  # a retried point moves to the end
        self.records[record.key] = record
        if write:
            self.write()

    def result_file(self) -> results.ResultFile:
        """The records as the in-memory result file (the layout of the module docstring)."""
        return records_file(list(self.records.values()), parameters=self.parameters,
                            base_hash=self.base_hash, attrs=self.attrs)

    def write(self) -> Path | None:
        """Write every record to the file atomically (temporary file + rename); nothing for
        a store held in memory."""
        if self.path is None:
            return None
        return results.write(self.path, self.result_file())


def read_records(rf: results.ResultFile) -> list[PointRecord]:
    """The point records of a sweep result file, in the order they finished."""
    g = rf.groups.get("points", {})
    if "key" not in g:
        return []
    n = len(g["key"].data)

    def col(name: str, default: Any) -> list[Any]:
        return list(g[name].data) if name in g else [default] * n

    keys, vals = col("key", ""), col("values_json", "{}")
    status, reason = col("status", FAILED), col("reason", "")
    obj, wall = col("objective", math.nan), col("wall_time", 0.0)
    worker, finished = col("worker", ""), col("finished", "")
    gattrs = rf.group_attrs.get("points", {})
    out_names = json.loads(str(gattrs.get("outputs", "[]")))
    info_names = json.loads(str(gattrs.get("info", "[]")))
    speeds = g["speeds"].data if "speeds" in g else None
    area = g["gg_area"].data if "gg_area" in g else None
    out = []
    for i in range(n):
        sp = [] if speeds is None else [float(x) for x in speeds[i] if np.isfinite(x)]
        ar = [] if area is None else [float(x) for x in area[i][: len(sp)]]
        out.append(PointRecord(
            key=str(keys[i]), values=json.loads(str(vals[i])), status=str(status[i]),
            reason=str(reason[i]), objective=float(obj[i]),
            outputs={k: float(g[f"out_{k}"].data[i]) for k in out_names
                     if np.isfinite(g[f"out_{k}"].data[i])},
            speeds=sp, gg_area=ar,
            info={k: str(g[f"info_{k}"].data[i]) for k in info_names
                  if str(g[f"info_{k}"].data[i])},
            wall_time=float(wall[i]), worker=str(worker[i]),
            finished=str(finished[i])))
    return out


def records_file(records: list[PointRecord], *, parameters: list[str], base_hash: str,
                 attrs: dict[str, Any]) -> results.ResultFile:
    """The result file of ``records`` (in the order given): the layout of the module
    docstring, with the root attributes ``attrs``, ``base_hash`` and ``parameters``."""
    recs = list(records)
    n = len(recs)
    V = results.Var
    dims = ("point",)
    g: dict[str, results.Var] = {
        "key": V(np.array([r.key for r in recs], dtype=object), "1", dims),
        "values_json": V(np.array([json.dumps(r.values) for r in recs], dtype=object),
                         "1", dims),
        "status": V(np.array([r.status for r in recs], dtype=object), "1", dims),
        "reason": V(np.array([r.reason for r in recs], dtype=object), "1", dims),
        "objective": V(np.array([r.objective for r in recs], dtype=float),
                       str(attrs.get("objective_units", "1")), dims,
                       str(attrs.get("objective", ""))),
        "wall_time": V(np.array([r.wall_time for r in recs], dtype=float), "s", dims,
                       "wall time of the point on its worker"),
        "worker": V(np.array([r.worker for r in recs], dtype=object), "1", dims),
        "finished": V(np.array([r.finished for r in recs], dtype=object), "1", dims),
    }
    for kp in parameters:
        col = [r.values.get(kp) for r in recs]
        if n and all(isinstance(v, int | float) and not isinstance(v, bool) for v in col):
            g[kp] = V(np.array(col, dtype=float), "1", dims, f"parameter {kp}")
    out_names = sorted({k for r in recs for k in r.outputs})
    for k in out_names:
        g[f"out_{k}"] = V(np.array([r.outputs.get(k, math.nan) for r in recs], dtype=float),
                          "1", dims, f"output {k}")
    info_names = sorted({k for r in recs for k in r.info})
    for k in info_names:
        g[f"info_{k}"] = V(np.array([r.info.get(k, "") for r in recs], dtype=object), "1",
                           dims, f"text output {k}")
    m = max((len(r.speeds) for r in recs), default=0)
    if m:
        sp = np.full((n, m), math.nan)
        ar = np.full((n, m), math.nan)
        for i, r in enumerate(recs):
            sp[i, : len(r.speeds)] = r.speeds
            ar[i, : len(r.gg_area)] = r.gg_area
        g["speeds"] = V(sp, "m/s", ("point", "speed_index"))
        g["gg_area"] = V(ar, "(m/s^2)^2", ("point", "speed_index"), "GG envelope area")
    return results.ResultFile(
        kind="sweep",
        groups={"points": g} if n else {},
        group_attrs={"points": {"outputs": json.dumps(out_names),
                                "info": json.dumps(info_names), "count": n}} if n else {},
        attrs={**attrs, "base_hash": base_hash, "parameters": json.dumps(list(parameters))},
    )


# ------------------------------------------------------------------------------------------
# the grid of a sweep: its optimum and its table
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepGrid:
    """What the table, the optimum and the plots of a sweep need of it: its name, the values
    of each parameter (key path -> values, in grid order; the grid is their product, the
    last parameter varying fastest), their labels, the objective and the metric.

    Made from a loaded sweep (:meth:`of`) or from a result file's root attributes
    (:meth:`from_attrs`).
    """

    name: str
    values: dict[str, list[Any]]
    labels: dict[str, list[str]]
    objective: tuple[str, str, str]
    metric: str

    @classmethod
    def of(cls, sweep: Any) -> SweepGrid:
        """The grid of a :class:`lsd_ocp.sweeps.spec.Sweep`."""
        spec = sweep.spec
        return cls(name=spec.name, values={k: list(v) for k, v in spec.parameters.items()},
                   labels={k: list(v) for k, v in sweep.labels.items()},
                   objective=tuple(spec.objective), metric=spec.metric.type)

    @classmethod
    def from_attrs(cls, attrs: dict[str, Any], path: str | Path = "<sweep>") -> SweepGrid:
        """The grid of a sweep result file from its root attributes (the resolved sweep in
        ``config_yaml``).  A parameter whose values were files is labelled by each value's
        ``name`` (the sweep labels it by the file's stem).  Raises InputError naming
        ``path`` when the attributes hold no sweep."""
        import yaml

        from lsd_ocp.sweeps.spec import _label

        try:
            data = yaml.safe_load(str(attrs["config_yaml"]))
            values = {str(k): list(v) for k, v in data["parameters"].items()}
        except (KeyError, TypeError, AttributeError, yaml.YAMLError) as exc:
            raise InputError(f"{path}: config_yaml: expected the resolved sweep with its "
                             f"parameters ({type(exc).__name__}: {exc})") from None
        order = json.loads(str(attrs.get("parameters", "[]")))
        if sorted(order) == sorted(values):
            values = {k: values[k] for k in order}
        metric = data.get("metric") if isinstance(data.get("metric"), dict) else {}
        return cls(name=str(attrs.get("name", data.get("name", "sweep"))), values=values,
                   labels={k: [_label(None, v) for v in vals] for k, vals in values.items()},
                   objective=(str(attrs.get("objective", "")),
                              str(attrs.get("objective_units", "1")),
                              str(attrs.get("objective_sense", "min"))),
                   metric=str(attrs.get("metric", metric.get("type", ""))))

    @property
    def parameters(self) -> list[str]:
        """The key paths, in order."""
        return list(self.values)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values.values())

    @functools.cached_property
    def points(self) -> list[Any]:
        """The points in grid order (:class:`lsd_ocp.sweeps.spec.Point`)."""
        from lsd_ocp.sweeps.spec import Point, point_key

        names = self.parameters
        out = []
        for i, combo in enumerate(itertools.product(*self.values.values())):
            vals = dict(zip(names, combo, strict=True))
            out.append(Point(i, vals, point_key(vals)))
        return out

    def label(self, kp: str, value: Any) -> str:
        """The label of ``value`` of parameter ``kp`` (its text when it is not on the grid)."""
        vals = self.values[kp]
        return self.labels[kp][vals.index(value)] if value in vals else str(value)


def best_point(grid: SweepGrid, records: list[PointRecord | None]) -> dict[str, Any] | None:
    """The optimum among the finished points (``records`` in grid order): ``{index, values,
    objective, name, units, sense, labels}``, or None when no point finished."""
    name, units, sense = grid.objective
    cand = [(i, r) for i, r in enumerate(records)
            if r is not None and r.ok and math.isfinite(r.objective)]
    if not cand:
        return None
    sign = 1.0 if sense == "min" else -1.0
    i, r = min(cand, key=lambda ir: (sign * ir[1].objective, ir[0]))
    return {"index": i, "values": dict(r.values), "objective": r.objective, "name": name,
            "units": units, "sense": sense,
            "labels": {k: grid.label(k, v) for k, v in r.values.items()}}


def format_table(grid: SweepGrid, records: list[PointRecord | None],
                 best: dict[str, Any] | None) -> str:
    """A text table: one row per point in grid order, the optimum marked with ``*``."""
    name, units, sense = grid.objective
    heads = [*grid.parameters, f"{name} [{units}]", "status"]
    rows = []
    for i, (p, r) in enumerate(zip(grid.points, records, strict=True)):
        cells = [grid.labels[k][grid.values[k].index(v)] for k, v in p.values.items()]
        if r is None:
            cells += ["", "not run"]
        elif r.ok:
            cells += [f"{r.objective:.4f}", "done" + (" *" if best and best["index"] == i else "")]
        else:
            cells += ["", f"failed: {r.reason}"]
        rows.append(cells)
    widths = [max(len(h), *(len(row[j]) for row in rows)) for j, h in enumerate(heads[:-1])]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads[:-1], widths, strict=True)) + "  status"]
    for row in rows:
        lines.append("  ".join(c.rjust(w) for c, w in zip(row[:-1], widths, strict=True))
                     + "  " + row[-1])
    if best is not None:
        where = ", ".join(f"{k} = {v}" for k, v in best["labels"].items())
        word = "minimum" if sense == "min" else "maximum"
        lines.append(f"optimum ({word} {name}): {best['objective']:.4f} {units} at {where}")
    else:
        lines.append("optimum: none (no point finished)")
    return "\n".join(lines)
