"""Running sweep points on a :class:`concurrent.futures.Executor`.

* :func:`make_executor` -- in-process (one worker), a process pool (default: all cores), or a
  Dask cluster through ``distributed.Client(address).get_executor()`` (the ``lsd-ocp[dask]``
  extra); the same code drives all three.
* :func:`run_batch` -- the task: evaluates a batch of points in a worker.  Models and solvers
  are built in the worker and cached there, in the worker's :data:`lsd_ocp.cache.CACHE`
  (keyed by the config they come from: GG solvers in namespace ``gg_solver``, tracks in
  ``sweep``; the transient metric's OCP models and solvers in the ``ocp_*`` namespaces);
  only plain config data travels to the worker and only numbers and short texts come back.
  A transient solve that stops unconverged raises :class:`NotConverged`: the point is recorded
  as failed with IPOPT's status and iterations, never with an objective.
* :func:`execute` -- submits batches with a bounded number in flight, records every point as
  it arrives (a point that raises is recorded as failed with its reason and the sweep goes
  on), updates the progress bar, and on an interrupt cancels what has not started.

Workers run with ``OMP_NUM_THREADS=1`` (one core per worker; the linear solvers would otherwise
oversubscribe the cores).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import datetime as _dt
import hashlib
import json
import math
import multiprocessing
import os
import re
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.sweep.store import DONE, FAILED, PointRecord

__all__ = [
    "NotConverged",
    "SerialExecutor",
    "Task",
    "batches",
    "evaluate_point",
    "execute",
    "make_executor",
    "run_batch",
    "usable_cores",
]

#: A task item: (point key, point values, car data, track data or None).
Task = tuple[str, dict[str, Any], dict[str, Any], dict[str, Any] | None]

#: How long to try to reach a Dask scheduler before giving up (a Dask duration).
SCHEDULER_TIMEOUT = "20s"

_ADDRESS = re.compile(r"(tcp|tls|ws|wss|ucx)://(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})")


def check_scheduler_address(address: Any, *, what: str = "--scheduler") -> str:
    """``address`` if it is a Dask scheduler address ``PROTOCOL://HOST:PORT`` (port 1-65535),
    else :class:`InputError` naming ``what`` (Dask would otherwise fail after its timeout,
    or with a traceback)."""
    text = str(address).strip()
    m = _ADDRESS.fullmatch(text)
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise InputError(f"{what}: expected a Dask scheduler address tcp://HOST:PORT "
                         f"(port 1-65535), got {address!r}")
    return text



# ------------------------------------------------------------------------------------------
# worker side
# ------------------------------------------------------------------------------------------
def _hash(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def _cached(kind: str, key_data: Any, build: Callable[[], Any]) -> Any:
    """``build()``, kept per worker in :data:`lsd_ocp.cache.CACHE` (namespace ``sweep``, least
    recently used dropped first) under ``kind`` and a hash of ``key_data``."""
    from lsd_ocp.cache import CACHE

    return CACHE.get_or_build("sweep", (kind, _hash(key_data)), build)


def _track(cfg: Any) -> Any:
    return _cached("track", [cfg.name, cfg.source.model_dump(mode="json")],
                   lambda: cfg.source.build(cfg.name))


def _gg_outputs(ggv: Any) -> tuple[list[float], list[float], dict[str, float]]:
    rows = ggv.summary()
    speeds = [float(r["speed"]) for r in rows]
    areas = [float(r["area"]) for r in rows]
    return speeds, areas, {"gg_unconverged": float(ggv.n_failed)}


class NotConverged(SolverError):
    """A point whose solve ran to its end without converging: recorded as failed, with the
    solver's outputs (iterations, status, ...) but without an objective."""

    def __init__(self, message: str, outputs: dict[str, float], info: dict[str, str]):
        super().__init__(message)
        self.outputs = outputs
        self.info = info


def _transient(cfg: Any, track: Any) -> dict[str, Any]:
    """The transient metric: minimum time of the Ch. 7 OCP of ``cfg`` (a ``LapConfig``) on
    ``track``, with the settings of ``cfg.transient`` (the sweep's ``metric.settings`` folded
    into the track file's section, see :func:`lsd_ocp.sweep.spec.load_sweep`).

    :func:`lsd_ocp.jobs.lap_transient.solve_transient` keeps the OCP model, the built IPOPT
    solver (one structure at a time) and the guess's GG-V map in the worker process, so the
    points that differ only in NLP parameters (the road ``friction``) or in the
    track's curvature reuse one solver.  Raises :class:`NotConverged` when IPOPT stops
    without converging.
    """
    from lsd_ocp.ocp.strategy import resolve_mode
    from lsd_ocp.ocp.strategy import solve_lap as solve_transient

    st = cfg.transient
    mode = resolve_mode(st.diff, cfg.vehicle.differential.type)
    result, problem, build_time = solve_transient(cfg.vehicle, track, st, mode=mode,
                                                  friction=cfg.friction)
    attrs = getattr(result, "attrs", {}) or {}
    speed = np.asarray(result["speed"], dtype=float)
    outputs = {
        "converged": float(bool(result.converged)),
        "iterations": float(result.iterations),
        "solve_time": float(result.solve_time),
        "build_time": float(build_time),
        "solver_build_time": float(attrs.get("solver_build_time", math.nan)),
        "n_variables": float(problem.n_variables),
        "mesh_step": float(attrs.get("mesh_step", math.nan)),
        "min_speed": float(np.min(speed)),
        "max_speed": float(np.max(speed)),
    }
    info = {"ipopt_status": str(result.ipopt_status), "mode": mode}
    if attrs.get("derivatives"):  # the evaluation back end (jit / virtual / expand)
        info["derivatives"] = str(attrs["derivatives"])
    if not result.converged:
        outputs["unconverged_time"] = float(result.lap_time)
        raise NotConverged(f"IPOPT did not converge ({result.ipopt_status}, "
                           f"{result.iterations} iterations, {mode} mode)", outputs, info)
    return {"objective": float(result.lap_time), "outputs": outputs, "info": info,
            "speeds": [], "gg_area": []}


def evaluate_point(metric: dict[str, Any], car_data: dict[str, Any],
                   track_data: dict[str, Any] | None) -> dict[str, Any]:
    """Evaluate one point: validate its config and compute the metric.

    Returns ``{"objective", "outputs", "speeds", "gg_area"}`` (and ``"info"``, text outputs,
    for the transient metric); raises on any failure (:class:`NotConverged` for a transient
    solve that did not converge).
    """
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.qss.pipeline import ggv_map, lap_on_track, map_speeds

    kind = metric["type"]
    if kind == "gg_area":
        car = CarConfig.model_validate(car_data)
        speeds = metric.get("speeds") or list(car.gg.speeds)
        ggv = ggv_map(car, friction=float(metric["friction"]), speeds=speeds,
                      points=int(metric["points"]))
        sp, areas, out = _gg_outputs(ggv)
        if not all(math.isfinite(a) for a in areas):
            bad = [f"{s:g}" for s, a in zip(sp, areas, strict=True) if not math.isfinite(a)]
            raise RuntimeError(f"GG envelope unconverged at {', '.join(bad)} m/s")
        return {"objective": sum(areas) / len(areas), "outputs": out, "speeds": sp,
                "gg_area": areas}

    from lsd_ocp.config.lap import LapConfig

    cfg = LapConfig.model_validate(track_data)
    track = _track(cfg)
    if kind == "qss_lap":
        car = cfg.vehicle
        speeds = metric.get("speeds") or cfg.qss.speeds or map_speeds(car)
        t0 = time.perf_counter()
        ggv = ggv_map(car, friction=cfg.friction, speeds=speeds, points=int(metric["points"]))
        map_time = time.perf_counter() - t0
        lap = lap_on_track(ggv, track.s, track.kappa, closed=track.closed,
                           start_speed=cfg.qss.start_speed)
        sp, areas, out = _gg_outputs(ggv)
        out.update({"map_time": map_time, "points_outside_map": float(lap.outside_map),
                    "max_speed": float(max(lap.U))})
        return {"objective": float(lap.lap_time), "outputs": out, "speeds": sp,
                "gg_area": areas}
    if kind == "transient":
        return _transient(cfg, track)
    raise ValueError(f"unknown metric {kind!r}")


def _reason(exc: BaseException) -> str:
    """One line: the exception type, its message (each field of a validation error) and the
    innermost lsd_ocp source line that raised it."""
    errors = getattr(exc, "errors", None)
    if callable(errors) and type(exc).__name__ == "ValidationError":
        parts = [f"{'.'.join(str(x) for x in e.get('loc', ()))}: {e.get('msg', '')}"
                 for e in exc.errors(include_url=False)[:3]]  # type: ignore[attr-defined]
        msg = "; ".join(parts)
    else:
        text = str(exc).strip().splitlines()
        msg = text[0] if text else ""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if f"{os.sep}lsd_ocp{os.sep}" in f.filename]
    where = f" [{os.path.basename(frames[-1].filename)}:{frames[-1].lineno}]" if frames else ""
    return f"{type(exc).__name__}: {msg}{where}"[:500]


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_batch(metric: dict[str, Any], items: list[Task]) -> list[dict[str, Any]]:
    """The task run by a worker: evaluate every point of ``items``; never raises for a point.

    Returns one plain dict per point (the fields of :class:`PointRecord`).
    """
    os.environ["OMP_NUM_THREADS"] = "1"
    worker = f"{socket.gethostname()}:{os.getpid()}"
    out = []
    for key, values, car_data, track_data in items:
        t0 = time.perf_counter()
        rec: dict[str, Any] = {"key": key, "values": values, "worker": worker}
        try:
            res = evaluate_point(metric, car_data, track_data)
            rec.update(status=DONE, **res)
        except NotConverged as exc:  # keep what the solver reported, never as a result
            rec.update(status=FAILED, reason=_reason(exc), outputs=exc.outputs, info=exc.info)
        except Exception as exc:
            rec.update(status=FAILED, reason=_reason(exc))
        rec["wall_time"] = time.perf_counter() - t0
        rec["finished"] = _now()
        out.append(rec)
    return out


def _init_worker() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"


# ------------------------------------------------------------------------------------------
# executors
# ------------------------------------------------------------------------------------------
class SerialExecutor(cf.Executor):
    """Runs each task in the calling process when it is submitted (one worker, no pickling)."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[override]
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt | SystemExit):
                raise
            fut.set_exception(exc)
        return fut


@contextlib.contextmanager
def _env(**values: str) -> Iterator[None]:
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def make_executor(workers: int | None = None,
                  scheduler: str | None = None) -> tuple[cf.Executor, int, Callable[[], None]]:
    """An executor, its number of parallel slots, and a function that releases it.

    ``scheduler`` (a Dask address such as ``tcp://HOST:PORT``) takes precedence; otherwise
    ``workers`` local processes (default: all cores), in-process for ``workers=1``.
    """
    if scheduler is not None:
        scheduler = check_scheduler_address(scheduler, what="scheduler")
        try:
            from distributed import Client
        except ImportError:
            raise InputError("running on a Dask scheduler needs dask.distributed: "
                             "pip install 'lsd-ocp[dask]'") from None
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        slots = max(1, sum(client.nthreads().values()))
        ex = client.get_executor(pure=False)

        def close_dask() -> None:
            with contextlib.suppress(Exception):
                ex.shutdown(wait=False)
            client.close()

        return ex, slots, close_dask
    n = workers if workers is not None else usable_cores()
    if n < 1:
        raise InputError(f"workers must be >= 1, got {n}")
    if n == 1:
        ex1 = SerialExecutor()
        return ex1, 1, lambda: ex1.shutdown()
    pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_init_worker)

    def close_pool() -> None:
        pool.shutdown(wait=True, cancel_futures=True)

    return pool, n, close_pool


def _terminate(pool: cf.Executor) -> None:
    """Stop the processes of a process pool that this sweep started (after an interrupt)."""
    procs = getattr(pool, "_processes", None) or {}
    for p in list(procs.values()):
        with contextlib.suppress(Exception):
            p.terminate()
    with contextlib.suppress(Exception):
        pool.shutdown(wait=False, cancel_futures=True)


def batches(items: list[Task], size: int) -> list[list[Task]]:
    """Consecutive batches of ``size`` items (the last may be shorter)."""
    return [items[i: i + size] for i in range(0, len(items), size)]


def execute(
    items: list[Task],
    metric: dict[str, Any],
    on_record: Callable[[PointRecord], None],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int = 1,
    progress: Any = None,
) -> None:
    """Run ``items`` in batches and pass every finished point to ``on_record`` as it arrives.

    At most twice as many batches as there are parallel slots are in flight, so results stream
    back in a steady order and an interrupt loses at most the points that are running.  A task
    that raises as a whole (a worker that died, a lost connection) records its points as
    failed with the reason.  ``progress`` is an object with ``update(n)`` (e.g. tqdm).
    """
    if not items:
        return
    with _env(OMP_NUM_THREADS="1"):  # inherited by the pool's processes
        ex, slots, close = make_executor(workers, scheduler)
        _drive(ex, slots, close, items, metric, on_record, batch_size, progress)


def _drive(ex: cf.Executor, slots: int, close: Callable[[], None], items: list[Task],
           metric: dict[str, Any], on_record: Callable[[PointRecord], None], batch_size: int,
           progress: Any) -> None:
    todo: Iterable[list[Task]] = iter(batches(items, batch_size))
    running: dict[cf.Future, list[Task]] = {}
    clean = False
    try:
        def fill() -> None:
            for batch in todo:
                running[ex.submit(run_batch, metric, batch)] = batch
                if len(running) >= 2 * slots:
                    break

        fill()
        while running:
            done, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                batch = running.pop(fut)
                try:
                    recs = [PointRecord(**r) for r in fut.result()]
                except Exception as exc:
                    reason = f"task failed: {_reason(exc)}"
                    recs = [PointRecord(key=k, values=v, status=FAILED, reason=reason,
                                        finished=_now()) for k, v, _, _ in batch]
                for rec in recs:
                    on_record(rec)
                    if progress is not None:
                        progress.update(1)
            fill()
        clean = True
    finally:
        for fut in running:
            fut.cancel()
        if not clean and isinstance(ex, cf.ProcessPoolExecutor):
            _terminate(ex)
        else:
            close()
