"""The sweep engine: running sweep points on a :class:`concurrent.futures.Executor`.

The engine knows nothing of the metrics: it runs an ``evaluate(metric, car_data, track_data)``
function it is given (the API's :func:`lsd_ocp.api.sweep.evaluate_point`; module-level, so it
pickles by name to the workers).

* :func:`make_executor` -- in-process (one worker), a process pool (default: all cores), or a
  Dask cluster through ``distributed.Client(address).get_executor()`` (the ``lsd-ocp[dask]``
  extra); the same code drives all three.
* :func:`run_batch` -- the task: evaluates a batch of points in a worker.  Models and solvers
  are built in the worker and cached there, in the worker's :data:`lsd_ocp.cache.CACHE`, so a
  worker builds each solver once; only plain config data travels to the worker and only
  numbers and short texts come back.  An evaluation that raises :class:`NotConverged` (a
  solve that stopped unconverged) is recorded as failed with the outputs it carries (IPOPT's
  status and iterations), never with an objective; any other exception as failed with its
  reason.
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
import multiprocessing
import os
import re
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.sweeps.store import DONE, FAILED, PointRecord

__all__ = [
    "Evaluate",
    "NotConverged",
    "SerialExecutor",
    "Task",
    "batches",
    "check_scheduler_address",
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
#: ``evaluate(metric, car_data, track_data) -> {"objective", "outputs", "speeds", "gg_area"
#: [, "info"]}``: computes one point (a module-level function, so that it pickles by name).
Evaluate = Callable[[dict[str, Any], dict[str, Any], dict[str, Any] | None], dict[str, Any]]


class NotConverged(SolverError):
    """A point whose solve ran to its end without converging: recorded as failed, with the
    solver's outputs (iterations, status, ...) but without an objective."""

    def __init__(self, message: str, outputs: dict[str, float], info: dict[str, str]):
        super().__init__(message)
        self.outputs = outputs
        self.info = info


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


def run_batch(evaluate: Evaluate, metric: dict[str, Any],
              items: list[Task]) -> list[dict[str, Any]]:
    """The task run by a worker: ``evaluate(metric, car_data, track_data)`` for every point of
    ``items``; never raises for a point (a :class:`NotConverged` point keeps its outputs).

    Returns one plain dict per point (the fields of :class:`PointRecord`).
    """
    os.environ["OMP_NUM_THREADS"] = "1"
    worker = f"{socket.gethostname()}:{os.getpid()}"
    out = []
    for key, values, car_data, track_data in items:
        t0 = time.perf_counter()
        rec: dict[str, Any] = {"key": key, "values": values, "worker": worker}
        try:
            res = evaluate(metric, car_data, track_data)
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
    evaluate: Evaluate,
    items: list[Task],
    metric: dict[str, Any],
    on_record: Callable[[PointRecord], None],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int = 1,
    progress: Callable[[int], Any] | None = None,
) -> None:
    """Run ``evaluate`` on ``items`` in batches (:func:`run_batch` on each worker) and pass
    every finished point to ``on_record`` as it arrives.

    At most twice as many batches as there are parallel slots are in flight, so results stream
    back in a steady order and an interrupt loses at most the points that are running.  A task
    that raises as a whole (a worker that died, a lost connection) records its points as
    failed with the reason.  ``progress(n)`` is called with the points finished since its last
    call (e.g. tqdm's ``update``).
    """
    if not items:
        return
    with _env(OMP_NUM_THREADS="1"):  # inherited by the pool's processes
        ex, slots, close = make_executor(workers, scheduler)
        _drive(ex, slots, close, evaluate, items, metric, on_record, batch_size, progress)


def _drive(ex: cf.Executor, slots: int, close: Callable[[], None], evaluate: Evaluate,
           items: list[Task], metric: dict[str, Any], on_record: Callable[[PointRecord], None],
           batch_size: int, progress: Callable[[int], Any] | None) -> None:
    todo: Iterable[list[Task]] = iter(batches(items, batch_size))
    running: dict[cf.Future, list[Task]] = {}
    clean = False
    try:
        def fill() -> None:
            for batch in todo:
                running[ex.submit(run_batch, evaluate, metric, batch)] = batch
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
                        progress(1)
            fill()
        clean = True
    finally:
        for fut in running:
            fut.cancel()
        if not clean and isinstance(ex, cf.ProcessPoolExecutor):
            _terminate(ex)
        else:
            close()
