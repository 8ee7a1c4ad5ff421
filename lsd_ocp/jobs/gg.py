"""``lsd-ocp gg``: GG-V envelopes of one or more cars, to HDF5 and PNG (thesis Chapter 5).

Load the cars, check the outputs, call :func:`lsd_ocp.api.gg.ggv`, write the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import GGResult, ggv, plot_envelopes, save_figures
from lsd_ocp.jobs.common import check_outputs, default_output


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


def unique_names(cars: list[Car]) -> list[str]:
    """The cars' names, numbered (``name_<i>``) when two agree."""
    names = [c.name for c in cars]
    return names if len(set(names)) == len(names) else [f"{n}_{i}" for i, n in enumerate(names)]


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
    cars = [Car.load(c, diff=diff) for c in configs]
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
