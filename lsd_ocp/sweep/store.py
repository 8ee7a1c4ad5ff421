"""Resumable sweep results: one HDF5 file, rewritten atomically after every finished point.

Every time a point finishes, the whole file is written to a temporary file beside the target
and renamed over it (:func:`lsd_ocp.results.write`), so a sweep killed at any moment leaves
the file as it was after its last finished point, never half-written.  Rewriting costs a few
milliseconds for thousands of points, far below the cost of one point.

Layout (``kind = "sweep"``):

* root attributes: ``config_yaml`` (the resolved sweep), ``config_file``, ``name``,
  ``base_hash`` (see :meth:`lsd_ocp.sweep.spec.Sweep.base_hash`), ``parameters`` (the key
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
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.errors import InputError

__all__ = ["PointRecord", "SweepStore"]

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
    """The records of one sweep, backed by an HDF5 file.

    Parameters
    ----------
    path : Path
        The HDF5 file; read if it exists.
    base_hash : str
        Hash of the resolved base config; an existing file with another hash is refused.
    parameters : list of str
        The sweep's key paths; an existing file with other key paths is refused.
    attrs : dict
        Root attributes stored on every write (name, config, objective, ...).
    """

    def __init__(self, path: str | Path, *, base_hash: str, parameters: list[str],
                 attrs: dict[str, Any] | None = None):
        self.path = Path(path)
        self.base_hash = base_hash
        self.parameters = list(parameters)
        self.attrs = dict(attrs or {})
        self.records: dict[str, PointRecord] = {}
        if self.path.exists():
            self._load()

    # ---------------------------------------------------------------- reading
    def _load(self) -> None:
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
        g = rf.groups.get("points", {})
        if "key" not in g:
            return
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
        for i in range(n):
            sp = [] if speeds is None else [float(x) for x in speeds[i] if np.isfinite(x)]
            ar = [] if area is None else [float(x) for x in area[i][: len(sp)]]
            rec = PointRecord(
                key=str(keys[i]), values=json.loads(str(vals[i])), status=str(status[i]),
                reason=str(reason[i]), objective=float(obj[i]),
                outputs={k: float(g[f"out_{k}"].data[i]) for k in out_names
                         if np.isfinite(g[f"out_{k}"].data[i])},
                speeds=sp, gg_area=ar,
                info={k: str(g[f"info_{k}"].data[i]) for k in info_names
                      if str(g[f"info_{k}"].data[i])},
                wall_time=float(wall[i]), worker=str(worker[i]),
                finished=str(finished[i]))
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

    def write(self) -> Path:
        """Write every record to the file atomically (temporary file + rename)."""
        recs = list(self.records.values())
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
                           str(self.attrs.get("objective_units", "1")), dims,
                           str(self.attrs.get("objective", ""))),
            "wall_time": V(np.array([r.wall_time for r in recs], dtype=float), "s", dims,
                           "wall time of the point on its worker"),
            "worker": V(np.array([r.worker for r in recs], dtype=object), "1", dims),
            "finished": V(np.array([r.finished for r in recs], dtype=object), "1", dims),
        }
        for kp in self.parameters:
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
        rf = results.ResultFile(
            kind="sweep",
            groups={"points": g} if n else {},
            group_attrs={"points": {"outputs": json.dumps(out_names),
                                    "info": json.dumps(info_names), "count": n}} if n else {},
            attrs={**self.attrs, "base_hash": self.base_hash,
                   "parameters": json.dumps(self.parameters)},
        )
        return results.write(self.path, rf)
