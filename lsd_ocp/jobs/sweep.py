"""``lsd-ocp sweep``: a resumable parameter sweep (thesis Sec 5.4-5.6) on local processes or a
Dask cluster.

Steps: load and validate the sweep file (:func:`lsd_ocp.sweep.spec.load_sweep`), open its
result file (refused if the base config changed), skip the points already recorded (failed
ones too, unless ``retry_failed``), run the rest (:func:`lsd_ocp.sweep.run.execute`) while
appending each finished point to the file atomically, then print the table and the optimum
and write the PNG curves and heatmaps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import check_outputs, default_output
from lsd_ocp.results import WriteError
from lsd_ocp.sweep import plots as sweep_plots
from lsd_ocp.sweep.run import check_scheduler_address, execute
from lsd_ocp.sweep.spec import Sweep, load_sweep
from lsd_ocp.sweep.store import PointRecord, SweepStore

__all__ = ["SweepJob", "run_sweep"]


@dataclass
class SweepJob:
    """What one ``sweep`` run produced.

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
    obj_name, obj_units, sense = spec.objective
    store = SweepStore(
        out, base_hash=sweep.base_hash(), parameters=sweep.parameters,
        attrs={"config_yaml": sweep.resolved_yaml(), "config_file": str(path),
               "name": spec.name, "metric": spec.metric.type, "objective": obj_name,
               "objective_units": obj_units, "objective_sense": sense,
               "shape": list(sweep.shape)},
    )
    todo = [p for p in sweep.points if not store.finished(p.key, retry_failed=retry_failed)]
    n_skipped = len(sweep.points) - len(todo)
    metric = spec.metric.model_dump(mode="json")
    items = []
    for p in todo:
        car, track = sweep.point_data(p)
        items.append((p.key, p.values, car, track))
    factory = progress_factory or _tqdm_factory
    bar = factory(len(sweep.points), spec.name) if todo else None
    if bar is not None and n_skipped and hasattr(bar, "update"):
        bar.update(n_skipped)
    n_run = 0

    def on_record(rec: PointRecord) -> None:
        nonlocal n_run
        store.add(rec)
        n_run += 1

    created = not store.path.exists()
    try:
        if created:
            store.write()  # an empty file marks the output as this sweep's
        execute(items, metric, on_record,
                workers=workers if workers is not None else spec.workers,
                scheduler=scheduler if scheduler is not None else spec.scheduler,
                batch_size=spec.batch_size, progress=bar)
    except BaseException:
        if created and n_run == 0:  # e.g. an unreachable scheduler: leave no file behind
            store.path.unlink(missing_ok=True)
        raise
    finally:
        if bar is not None and hasattr(bar, "close"):
            bar.close()
    records = [store.get(p.key) for p in sweep.points]
    job = SweepJob(
        name=spec.name, sweep=sweep, records=records, table="", best=None,
        n_points=len(sweep.points), n_done=sum(1 for r in records if r is not None and r.ok),
        n_failed=sum(1 for r in records if r is not None and not r.ok), n_skipped=n_skipped,
        n_run=n_run,
    )
    job.best = best_point(sweep, records)
    job.table = format_table(sweep, records, job.best)
    job.files.append(store.path)
    try:
        job.files.extend(sweep_plots.plot_sweep(sweep, records, out))
    except WriteError:  # a full disk: exit 1 with its one line
        raise
    except Exception as exc:  # plots are a by-product: never lose the sweep over them
        raise InputError(f"{out}: results written, but plotting failed: {exc}") from exc
    return job


def best_point(sweep: Sweep, records: list[PointRecord | None]) -> dict[str, Any] | None:
    """The optimum among the finished points: ``{values, objective, name, units, index}``."""
    name, units, sense = sweep.spec.objective
    cand = [(i, r) for i, r in enumerate(records)
            if r is not None and r.ok and math.isfinite(r.objective)]
    if not cand:
        return None
    sign = 1.0 if sense == "min" else -1.0
    i, r = min(cand, key=lambda ir: (sign * ir[1].objective, ir[0]))
    return {"index": i, "values": dict(r.values), "objective": r.objective, "name": name,
            "units": units, "sense": sense,
            "labels": {k: sweep.labels[k][sweep.spec.parameters[k].index(v)]
                       if v in sweep.spec.parameters[k] else str(v)
                       for k, v in r.values.items()}}


def format_table(sweep: Sweep, records: list[PointRecord | None],
                 best: dict[str, Any] | None) -> str:
    """A text table: one row per point in grid order, the optimum marked with ``*``."""
    name, units, sense = sweep.spec.objective
    heads = [*sweep.parameters, f"{name} [{units}]", "status"]
    rows = []
    for i, (p, r) in enumerate(zip(sweep.points, records, strict=True)):
        cells = [sweep.labels[k][sweep.spec.parameters[k].index(v)] for k, v in p.values.items()]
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
