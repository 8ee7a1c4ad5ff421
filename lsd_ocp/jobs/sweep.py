"""``lsd-ocp sweep``: a resumable parameter sweep (thesis Sec 5.4-5.6) on local processes or a
Dask cluster.

Steps: load and validate the sweep file (:func:`lsd_ocp.sweeps.spec.load_sweep`), choose the
output (``-o``, else the file's ``output``, else ``results/<name>_sweep.h5``) and the workers
or scheduler (the flags, else the file's), run it with :func:`lsd_ocp.api.sweep.sweep` (which
skips the points already in the file, failed ones too unless ``retry_failed``, and appends
each finished point to the file atomically), then write the PNG curves and heatmaps and
return the table and the optimum for the CLI to print.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.api.sweep import SweepResult
from lsd_ocp.api.sweep import sweep as run_api_sweep
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import check_outputs, default_output
from lsd_ocp.results import WriteError
from lsd_ocp.sweeps.run import check_scheduler_address
from lsd_ocp.sweeps.spec import Sweep, load_sweep
from lsd_ocp.sweeps.store import PointRecord

__all__ = ["SweepJob", "run_sweep"]


@dataclass
class SweepJob:
    """What one ``sweep`` run produced (``result``: the API's :class:`SweepResult`).

    ``n_done`` / ``n_failed`` count the points of the grid with a result / a failure in the
    file after this run; ``n_skipped`` the points not run now because the file already held
    them; ``n_run`` the points computed by this run.
    """

    name: str
    sweep: Sweep
    records: list[PointRecord | None]
    table: str
    best: dict[str, Any] | None
    files: list[Path] = field(default_factory=list)
    n_points: int = 0
    n_done: int = 0
    n_failed: int = 0
    n_skipped: int = 0
    n_run: int = 0
    result: SweepResult | None = None


def _tqdm_factory(total: int, desc: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="pt", disable=None, leave=False)


def run_sweep(
    path: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    output: str | Path | None = None,
    retry_failed: bool = False,
    progress_factory: Callable[[int, str], Any] | None = None,
) -> SweepJob:
    """Run (or resume) the sweep of ``path``.

    Parameters
    ----------
    path : str or Path
        The sweep file.
    workers : int, optional
        Local processes; default: the file's ``workers``, else all cores (1 = in-process).
    scheduler : str, optional
        Dask scheduler address (``tcp://HOST:PORT``); default: the file's ``scheduler``.
        Takes precedence over ``workers``.
    output : str or Path, optional
        HDF5 file; default: the file's ``output``, else ``results/<name>_sweep.h5``.  PNGs are
        written beside it.
    retry_failed : bool
        Re-run the points recorded as failed.
    progress_factory : callable, optional
        ``progress_factory(total, name)`` returns an object with ``update(n)`` and ``close()``;
        default: a tqdm bar on stderr (hidden when stderr is not a terminal).

    Returns
    -------
    SweepJob

    Raises
    ------
    ConfigError
        The sweep file is invalid (unknown key path, empty grid, value out of range, ...).
    InputError
        The output file belongs to another sweep, or the scheduler is unreachable.
    """
    sweep = load_sweep(path)
    spec = sweep.spec
    out = Path(output or spec.output or default_output(spec.name, "_sweep.h5", "sweep"))
    check_outputs(out, inputs=[path], option="-o/--output" if output else
                  f"{path}: output" if spec.output else "-o/--output (default)")
    if scheduler is None and spec.scheduler is not None:
        check_scheduler_address(spec.scheduler, what=f"{path}: scheduler")
    factory = progress_factory or _tqdm_factory
    bar: Any = None

    def progress(n: int) -> None:  # the bar appears just before the first point runs
        nonlocal bar
        if bar is None:
            bar = factory(len(sweep.points), spec.name)
        if n and hasattr(bar, "update"):
            bar.update(n)

    try:
        res = run_api_sweep(sweep, workers=workers if workers is not None else spec.workers,
                            scheduler=scheduler if scheduler is not None else spec.scheduler,
                            output=out, retry_failed=retry_failed, progress=progress)
    finally:
        if bar is not None and hasattr(bar, "close"):
            bar.close()
    stats = res.stats
    job = SweepJob(
        name=spec.name, sweep=sweep, records=res.records, table=res.table, best=res.best(),
        n_points=stats["points"], n_done=stats["done"], n_failed=stats["failed"],
        n_skipped=stats["skipped"], n_run=stats["run"], result=res,
    )
    job.files.append(out)
    try:
        job.files.extend(res.save_plots(out.with_suffix("")))
    except WriteError:  # a full disk: exit 1 with its one line
        raise
    except Exception as exc:  # plots are a by-product: never lose the sweep over them
        raise InputError(f"{out}: results written, but plotting failed: {exc}") from exc
    return job
