"""``lsd-ocp gg``: GG-V envelopes of one or more cars, to HDF5 and PNG (thesis Chapter 5).

Load the cars, check the outputs, call :func:`lsd_ocp.api.gg.ggv`, write the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import GGResult, gg_result_file, ggv, plot_envelopes, save_figures
from lsd_ocp.jobs.common import LoadedCar, check_outputs, default_output
from lsd_ocp.qss import gg as qgg
from lsd_ocp.qss.pipeline import gg_solver, ggv_map


@dataclass
class GGJob:
    """What one ``gg`` run produced."""

    results: list[GGResult]
    files: list[Path] = field(default_factory=list)
    pngs: list[Path] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def n_failed(self) -> int:
        return sum(r.n_failed for r in self.results)


def load(path: str | Path, diff: str | Path | None = None) -> Car:
    """The car of ``path``; ``diff`` (``--diff``, a differential file) replaces its
    differential before the car is validated (errors name ``--diff``'s file as before)."""
    if diff is None:
        return Car.load(path)
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.loader import expect_kind, load_data, validate

    data, src = load_data(path)
    ddata, _ = load_data(diff)
    expect_kind(ddata, diff, "differential", "--diff")
    if isinstance(data, dict):
        data = {**data, "differential": ddata}
        src.files[("differential",)] = Path(diff).resolve()
    return Car(validate(data, CarConfig, src), data, src, Path(path))


def unique_names(cars: list[Car]) -> list[str]:
    """The cars' names, numbered (``name_<i>``) when two agree."""
    names = [c.name for c in cars]
    return names if len(set(names)) == len(names) else [f"{n}_{i}" for i, n in enumerate(names)]


def compute(loaded: LoadedCar, speeds: list[float] | None = None, progress=None) -> qgg.GGResult:
    """The qss-level GG-V map of a :class:`LoadedCar` (``meta["wall_time"]``: the envelopes'
    solve, without building the solver); for callers that have not moved to the API."""
    gg_solver(loaded.car)
    t0 = time.perf_counter()
    res = ggv_map(loaded.car, speeds=speeds, progress=progress)
    res.meta["wall_time"] = time.perf_counter() - t0
    return res


def to_result_file(res: qgg.GGResult, loaded: LoadedCar) -> results.ResultFile:
    """The HDF5 layout of a GG run (:func:`lsd_ocp.api.gg.gg_result_file`)."""
    return gg_result_file(res, config_yaml=loaded.yaml_text, config_file=str(loaded.path))


def run(
    configs: list[Path],
    *,
    diff: Path | None = None,
    speeds: list[float] | None = None,
    output: Path | None = None,
    progress_factory=None,
) -> GGJob:
    """Load every config, compute its GG-V map, write one HDF5 per car and the PNGs (all cars
    in one figure: ``<stem>.png`` and ``<stem>_diff.png``)."""
    cars = [load(c, diff) for c in configs]
    names = unique_names(cars)
    base = Path(output) if output is not None else default_output(names[0], "_gg.h5", "car")
    per_car = [base if len(cars) == 1 else base.with_name(f"{base.stem}_{n}.h5") for n in names]
    check_outputs(base, [*(p for p in per_car if p != base), base.with_suffix(".png"),
                         base.with_name(base.stem + "_diff.png")], inputs=[*configs, diff])
    job = GGJob(results=[])
    t0 = time.perf_counter()
    for car, name, path in zip(cars, names, per_car, strict=True):
        sp = speeds if speeds is not None else car.config.gg.speeds
        bar = progress_factory(len(sp) * car.config.gg.points, name) if progress_factory else None
        res = ggv(car, speeds, progress=(bar.update if bar is not None else None), check=False)
        if bar is not None:
            bar.close()
        res.envelopes.name = name
        job.results.append(res)
        job.files.append(res.to_hdf5(path))
    job.pngs += save_figures(plot_envelopes(job.results), base.with_suffix(""))
    job.wall_time = time.perf_counter() - t0
    return job
