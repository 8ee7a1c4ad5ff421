"""Parameter sweeps of the study API (thesis Sec 5.4-5.6): :func:`sweep` and
:class:`SweepResult`, and the evaluation of one sweep point (:func:`evaluate_point`).

A sweep file (:mod:`lsd_ocp.sweeps.spec`) names a base car, the parameters to vary and a
metric; :func:`sweep` runs its points on the sweep engine (:mod:`lsd_ocp.sweeps.run`: in
process, on local processes or on a Dask cluster), which calls :func:`evaluate_point` on each
point in a worker.  The evaluation builds the point's :class:`~lsd_ocp.api.car.Car` (and
:class:`~lsd_ocp.api.track.Track`) in memory and calls the API:

* ``gg_area``: :func:`lsd_ocp.api.gg.ggv`; the objective is the mean GG envelope area over
  the metric's speeds (Sec 5.2, Table 5.2), maximised;
* ``qss_lap``: :func:`lsd_ocp.api.lap.qss_lap` (Sec 5.3), the lap time, minimised;
* ``transient``: :func:`lsd_ocp.api.lap.min_time_lap` (the Ch. 7 OCP), the lap time,
  minimised; a solve that stops unconverged is a failed point with IPOPT's status.

Nothing is written for a point and no plot is made: the solvers are built once per worker
and kept in the worker's :data:`lsd_ocp.cache.CACHE` (GG solvers in ``gg_solver``, track
geometries in ``sweep``, the OCP's models and solvers in ``ocp_*``), so the points of one
car structure that differ in the road friction or the track reuse one solver.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.result import Result, register
from lsd_ocp.api.track import Track
from lsd_ocp.plots import SAVEFIG
from lsd_ocp.sweeps.run import NotConverged, execute
from lsd_ocp.sweeps.spec import Sweep, load_sweep
from lsd_ocp.sweeps.store import (
    PointRecord,
    SweepGrid,
    SweepStore,
    best_point,
    format_table,
    read_records,
    records_file,
)

__all__ = ["SweepResult", "evaluate_point", "sweep"]

#: Root attributes every result file gets when written (:func:`lsd_ocp.results.provenance`);
#: a loaded result drops them, so that writing it again stamps the new ones.
_PROVENANCE = ("lsd_ocp_version", "casadi_version", "ipopt_version", "created")

#: Units of the metrics' scalar outputs (``out_<name>`` in the file, stored there as "1").
OUTPUT_UNITS = {
    "gg_unconverged": "1", "map_time": "s", "points_outside_map": "1", "max_speed": "m/s",
    "min_speed": "m/s", "converged": "1", "iterations": "1", "solve_time": "s",
    "build_time": "s", "solver_build_time": "s", "n_variables": "1", "mesh_step": "m",
    "unconverged_time": "s",
}


# ------------------------------------------------------------------------------------------
# one point (runs in a worker)
# ------------------------------------------------------------------------------------------
def _hash(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def _geometry(cfg: Any) -> Any:
    """The track geometry of ``cfg`` (a ``LapConfig``), built once per worker (namespace
    ``sweep`` of :data:`lsd_ocp.cache.CACHE`, keyed by the track's name and source)."""
    from lsd_ocp.cache import CACHE

    key = ("track", _hash([cfg.name, cfg.source.model_dump(mode="json")]))
    return CACHE.get_or_build("sweep", key, lambda: cfg.source.build(cfg.name))


def _gg_outputs(ggv: Any) -> tuple[list[float], list[float], dict[str, float]]:
    rows = ggv.summary()
    speeds = [float(r["speed"]) for r in rows]
    areas = [float(r["area"]) for r in rows]
    return speeds, areas, {"gg_unconverged": float(ggv.n_failed)}


def _track(track_data: dict[str, Any], **overrides: Any) -> tuple[Track, Car]:
    """The point's :class:`~lsd_ocp.api.track.Track` in memory (``track_data`` with the
    top-level sections ``overrides`` merged in, validated, on its geometry, built once per
    worker: :func:`_geometry`) and its :class:`~lsd_ocp.api.car.Car` (the track's
    ``vehicle``; passed to the lap functions, as the track has no file to read it from)."""
    from lsd_ocp.config.lap import LapConfig
    from lsd_ocp.config.loader import dump_resolved

    data = dict(track_data)
    for key, value in overrides.items():
        data[key] = {**(data.get(key) or {}), **value} if isinstance(value, dict) else value
    cfg = LapConfig.model_validate(data)
    track = Track(cfg, _geometry(cfg), dump_resolved(data), Path(f"<sweep point of {cfg.name}>"))
    return track, Car.from_config(cfg.vehicle, data=data["vehicle"])


def _transient(track: Track, car: Car) -> dict[str, Any]:
    """The transient metric: :func:`lsd_ocp.api.lap.min_time_lap` of the Ch. 7 OCP on the
    point's ``track`` with its ``car`` and the settings of its ``transient:`` section (the sweep's
    ``metric.settings`` folded in, see :func:`lsd_ocp.sweeps.spec.load_sweep`), the mode
    from its ``diff`` setting.

    The OCP model, the built IPOPT solver (one structure at a time) and the guess's GG-V map
    stay in the worker (:data:`lsd_ocp.cache.CACHE`), so the points that differ only in NLP
    parameters (the road ``friction``) or in the track's curvature reuse one solver.  Raises
    :class:`~lsd_ocp.sweeps.run.NotConverged` when IPOPT stops without converging.
    """
    from lsd_ocp.api.lap import min_time_lap

    lap = min_time_lap(track, car=car, check=False)
    result = lap.result
    attrs = getattr(result, "attrs", {}) or {}
    speed = np.asarray(result["speed"], dtype=float)
    outputs = {
        "converged": float(bool(lap.converged)),
        "iterations": float(lap.iterations),
        "solve_time": float(lap.solve_time),
        "build_time": float(lap.build_time),
        "solver_build_time": float(attrs.get("solver_build_time", math.nan)),
        "n_variables": float(lap.n_variables),
        "mesh_step": float(attrs.get("mesh_step", math.nan)),
        "min_speed": float(np.min(speed)),
        "max_speed": float(np.max(speed)),
    }
    mode = lap.mode
    info = {"ipopt_status": lap.ipopt_status, "mode": mode}
    if attrs.get("derivatives"):  # the evaluation back end (jit / virtual / expand)
        info["derivatives"] = str(attrs["derivatives"])
    if not lap.converged:
        outputs["unconverged_time"] = float(lap.lap_time)
        raise NotConverged(f"IPOPT did not converge ({lap.ipopt_status}, "
                           f"{lap.iterations} iterations, {mode} mode)", outputs, info)
    return {"objective": float(lap.lap_time), "outputs": outputs, "info": info,
            "speeds": [], "gg_area": []}


def evaluate_point(metric: dict[str, Any], car_data: dict[str, Any],
                   track_data: dict[str, Any] | None) -> dict[str, Any]:
    """Evaluate one sweep point: validate its car (and track) and compute the metric.

    Parameters
    ----------
    metric : dict
        The sweep's ``metric:`` section (:class:`lsd_ocp.config.sweep.SweepSpec`, as JSON).
    car_data : dict
        The point's car (the base with the point's values set).
    track_data : dict or None
        The point's track file data with its ``vehicle``, for the lap metrics.

    Returns
    -------
    dict
        ``{"objective", "outputs", "speeds", "gg_area"}`` (and ``"info"``, text outputs, for
        the transient metric): the fields of a :class:`~lsd_ocp.sweeps.store.PointRecord`.

    Raises
    ------
    pydantic.ValidationError
        The point's car or track is invalid.
    NotConverged
        The transient solve stopped without converging (its outputs are kept).
    RuntimeError
        A GG envelope did not converge (``gg_area``).
    """
    from lsd_ocp.api.gg import ggv
    from lsd_ocp.api.lap import qss_lap
    from lsd_ocp.config.car import CarConfig

    kind = metric["type"]
    if kind == "gg_area":
        # the metric's envelope points are the car's gg.points (same NLP as gg_settings)
        data = {**car_data, "gg": {**(car_data.get("gg") or {}), "points": int(metric["points"])}}
        car = Car.from_config(CarConfig.model_validate(data), data=data)
        speeds = metric.get("speeds") or list(car.config.gg.speeds)
        res = ggv(car, speeds, friction=float(metric["friction"]), check=False)
        sp, areas, out = _gg_outputs(res.envelopes)
        if not all(math.isfinite(a) for a in areas):
            bad = [f"{s:g}" for s, a in zip(sp, areas, strict=True) if not math.isfinite(a)]
            raise RuntimeError(f"GG envelope unconverged at {', '.join(bad)} m/s")
        return {"objective": sum(areas) / len(areas), "outputs": out, "speeds": sp,
                "gg_area": areas}

    if kind == "qss_lap":
        # the metric's map speeds (default: the track file's) and points are the track
        # file's qss section (what qss_lap maps)
        qss: dict[str, Any] = {"points": int(metric["points"])}
        if metric.get("speeds"):
            qss["speeds"] = list(metric["speeds"])
        track, car = _track(track_data, method="qss", qss=qss)
        lap = qss_lap(track, car=car, check=False)
        sp, areas, out = _gg_outputs(lap.ggv)
        out.update({"map_time": float(lap.map_wall_time),
                    "points_outside_map": float(lap.points_outside_map),
                    "max_speed": float(max(lap.U))})
        return {"objective": float(lap.lap_time), "outputs": out, "speeds": sp,
                "gg_area": areas}
    if kind == "transient":
        return _transient(*_track(track_data))
    raise ValueError(f"unknown metric {kind!r}")


# ------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------
@register
@dataclass(eq=False)
class SweepResult(Result):
    """A sweep: its grid, every point's record and the file attributes that describe it.

    Attributes
    ----------
    grid : SweepGrid
        The parameters (key path -> values; the grid is their product), their labels, the
        objective ``(name, units, "min" | "max")`` and the metric.
    point_records : list of PointRecord
        Every recorded point, in the order they finished (the order of the result file; a
        resumed file may also hold points of an earlier grid).
    base_hash : str
        The hash of the base config (:meth:`lsd_ocp.sweeps.spec.Sweep.base_hash`).
    attrs : dict
        The result file's root attributes (``config_yaml``: the resolved sweep,
        ``config_file``, ``name``, ``metric``, ``objective``, ... ``shape``).
    sweep : Sweep or None
        The loaded sweep file (None for a result read from a file).
    path : Path or None
        The result file the sweep wrote as it ran, or was read from.
    run : dict
        What this run did: ``run`` (points computed now), ``skipped`` (points already in the
        file), ``elapsed`` (wall time [s]); empty for a result read from a file.
    """

    kind: ClassVar[str] = "sweep"
    #: The CLI's PNGs: 120 dpi, tight bounding box (:data:`lsd_ocp.plots.SAVEFIG`).
    savefig: ClassVar[dict[str, Any]] = SAVEFIG

    grid: SweepGrid
    point_records: list[PointRecord]
    base_hash: str
    attrs: dict[str, Any]
    sweep: Sweep | None = None
    path: Path | None = None
    run: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ views
    @property
    def records(self) -> list[PointRecord | None]:
        """The record of every grid point in grid order (None: not run)."""
        by_key = {r.key: r for r in self.point_records}
        return [by_key.get(p.key) for p in self.grid.points]

    @property
    def name(self) -> str:
        return self.grid.name

    @property
    def converged(self) -> bool:
        """True when every point of the grid finished with a result."""
        return all(r is not None and r.ok for r in self.records)

    @property
    def stats(self) -> dict[str, Any]:
        """``points`` on the grid, ``done``, ``failed``, ``not_run``, ``wall_time`` (summed
        over the points on their workers [s]) and, after a run, ``run``, ``skipped`` and
        ``elapsed`` [s]."""
        recs = self.records
        done = sum(1 for r in recs if r is not None and r.ok)
        failed = sum(1 for r in recs if r is not None and not r.ok)
        return {"points": len(recs), "done": done, "failed": failed,
                "not_run": len(recs) - done - failed,
                "wall_time": float(sum(r.wall_time for r in recs if r is not None)),
                **self.run}

    def best(self) -> dict[str, Any] | None:
        """The optimum among the finished points (the minimum lap time, or the maximum mean
        GG area): ``{index, values, objective, name, units, sense, labels}``; None when no
        point finished."""
        return best_point(self.grid, self.records)

    @property
    def table(self) -> str:
        """The text table ``lsd-ocp sweep`` prints (the optimum marked ``*``)."""
        recs = self.records
        return format_table(self.grid, recs, best_point(self.grid, recs))

    def arrays(self) -> dict[str, results.Var]:
        """The grid's arrays, dimensions the parameters' key paths: each parameter's values
        (labels for non-numeric ones), ``objective``, ``status`` (``done`` / ``failed`` /
        empty: not run), ``wall_time``, the scalar outputs ``out_<name>``, the text outputs
        ``info_<name>`` and, for GG areas, ``speeds`` and ``gg_area`` (grid x speed)."""
        V = results.Var
        g = self.grid
        dims = tuple(g.parameters)
        shape = g.shape
        recs = self.records
        out: dict[str, V] = {}
        for kp, vals in g.values.items():
            numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)
            data = np.array(vals, dtype=float) if numeric else np.array(g.labels[kp],
                                                                        dtype=object)
            out[kp] = V(data, "1", (kp,), f"parameter {kp}")

        def grid_of(get: Callable[[PointRecord], Any], fill: Any, dtype: Any) -> np.ndarray:
            return np.array([fill if r is None else get(r) for r in recs],
                            dtype=dtype).reshape(shape)

        name, units, sense = g.objective
        out["objective"] = V(grid_of(lambda r: r.objective, math.nan, float), units, dims,
                             f"{name} ({sense}imised)")
        out["status"] = V(grid_of(lambda r: r.status, "", object), "1", dims)
        out["wall_time"] = V(grid_of(lambda r: r.wall_time, math.nan, float), "s", dims,
                             "wall time of the point on its worker")
        for k in sorted({k for r in recs if r is not None for k in r.outputs}):
            out[f"out_{k}"] = V(grid_of(lambda r, k=k: r.outputs.get(k, math.nan), math.nan,
                                        float), OUTPUT_UNITS.get(k, "1"), dims, f"output {k}")
        for k in sorted({k for r in recs if r is not None for k in r.info}):
            out[f"info_{k}"] = V(grid_of(lambda r, k=k: r.info.get(k, ""), "", object), "1",
                                 dims, f"text output {k}")
        m = max((len(r.speeds) for r in recs if r is not None), default=0)
        if m:
            sp = np.full((len(recs), m), math.nan)
            ar = np.full((len(recs), m), math.nan)
            for i, r in enumerate(recs):
                if r is not None:
                    sp[i, : len(r.speeds)] = r.speeds
                    ar[i, : len(r.gg_area)] = r.gg_area
            out["speeds"] = V(sp.reshape((*shape, m)), "m/s", (*dims, "speed_index"))
            out["gg_area"] = V(ar.reshape((*shape, m)), "(m/s^2)^2", (*dims, "speed_index"),
                               "GG envelope area")
        return out

    # ------------------------------------------------------------------ files
    def to_result_file(self) -> results.ResultFile:
        """The sweep's result file: the layout of :mod:`lsd_ocp.sweeps.store` (what the sweep
        writes as it runs)."""
        return records_file(self.point_records, parameters=self.grid.parameters,
                            base_hash=self.base_hash, attrs=self.attrs)

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> SweepResult:
        grid = SweepGrid.from_attrs(rf.attrs, path)
        attrs = {k: v for k, v in rf.attrs.items()
                 if k not in (*_PROVENANCE, "base_hash", "parameters")}
        return cls(grid=grid, point_records=read_records(rf),
                   base_hash=str(rf.attrs.get("base_hash", "")), attrs=attrs, path=Path(path))

    def plot(self, **options: Any) -> dict[str, Any]:
        """The sweep's figures by PNG suffix (:func:`lsd_ocp.sweeps.plots.make_sweep_figures`:
        ``vs_<parameter>``, ``heatmap``, ``gg_area``); none when no point finished."""
        from lsd_ocp.sweeps.plots import make_sweep_figures

        return make_sweep_figures(self.grid, self.records)

    def __repr__(self) -> str:
        s = self.stats
        return (f"SweepResult({self.name!r}, {s['points']} points: {s['done']} done, "
                f"{s['failed']} failed)")


# ------------------------------------------------------------------------------------------
# running a sweep
# ------------------------------------------------------------------------------------------
def sweep(
    spec: str | Path | Sweep,
    *,
    workers: int | None = 1,
    scheduler: str | None = None,
    output: str | Path | None = None,
    retry_failed: bool = False,
    progress: Callable[[int], Any] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep: every point of the grid of a sweep file (thesis Sec 5.4-5.6).

    A sweep is resumable by nature: with ``output``, its result file is written as it runs,
    rewritten atomically after every finished point, so a sweep that is killed keeps every
    point finished before; running it again with the same ``output`` skips the points the
    file holds (the failed ones too, unless ``retry_failed``) and runs the rest.  This is the
    one API function that writes; without ``output`` the sweep runs in memory (write it later
    with :meth:`SweepResult.to_hdf5`).

    Parameters
    ----------
    spec : str, Path or Sweep
        The sweep file, or one loaded with :func:`lsd_ocp.sweeps.spec.load_sweep`.
    workers : int or None
        Local processes (1: in this process; None: all cores).  The sweep file's
        ``workers``, ``scheduler`` and ``output`` are the CLI's defaults, not this
        function's: pass them here.
    scheduler : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``); takes precedence over ``workers``.
    output : str or Path, optional
        The resumable HDF5 result file (layout: :mod:`lsd_ocp.sweeps.store`).
    retry_failed : bool
        Run again the points the file records as failed.
    progress : callable, optional
        ``progress(n)`` with the points finished since its last call (tqdm's ``update``);
        called first with the points the file already holds.

    Returns
    -------
    SweepResult
        Failed points are recorded with their reasons (``converged`` is False); no
        exception is raised for them.

    Raises
    ------
    ConfigError
        The sweep file is invalid (unknown key path, empty grid, value out of range, ...).
    InputError
        ``output`` belongs to another sweep or to another kind of result, or the scheduler is
        unreachable.
    """
    sw = spec if isinstance(spec, Sweep) else load_sweep(spec)
    s = sw.spec
    obj_name, obj_units, sense = s.objective
    attrs = {"config_yaml": sw.resolved_yaml(), "config_file": str(sw.path), "name": s.name,
             "metric": s.metric.type, "objective": obj_name, "objective_units": obj_units,
             "objective_sense": sense, "shape": list(sw.shape)}
    store = SweepStore(output, base_hash=sw.base_hash(), parameters=sw.parameters, attrs=attrs)
    todo = [p for p in sw.points if not store.finished(p.key, retry_failed=retry_failed)]
    n_skipped = len(sw.points) - len(todo)
    metric = s.metric.model_dump(mode="json")
    items = []
    for p in todo:
        car, track = sw.point_data(p)
        items.append((p.key, p.values, car, track))
    if todo and progress is not None:
        progress(n_skipped)
    n_run = 0

    def on_record(rec: PointRecord) -> None:
        nonlocal n_run
        store.add(rec)
        n_run += 1

    created = store.path is not None and not store.path.exists()
    t0 = time.perf_counter()
    try:
        if created:
            store.write()  # an empty file marks the output as this sweep's
        execute(evaluate_point, items, metric, on_record, workers=workers,
                scheduler=scheduler, batch_size=s.batch_size, progress=progress)
    except BaseException:
        if created and n_run == 0 and store.path is not None:
            store.path.unlink(missing_ok=True)  # e.g. an unreachable scheduler: no file left
        raise
    return SweepResult(grid=SweepGrid.of(sw), point_records=list(store.records.values()),
                       base_hash=store.base_hash, attrs=dict(store.attrs), sweep=sw,
                       path=store.path,
                       run={"run": n_run, "skipped": n_skipped,
                            "elapsed": time.perf_counter() - t0})
