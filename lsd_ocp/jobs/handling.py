"""Handling jobs: ``lsd-ocp gg CONFIG --grid STEP`` and ``lsd-ocp gg A B C --phases`` (thesis
Chapter 6); ``lsd-ocp sim`` is :mod:`lsd_ocp.jobs.sim`.

Load the setups, check the outputs, call :func:`lsd_ocp.api.gg.ggv` (``grid=STEP``) or
:func:`lsd_ocp.api.phases.phases`, write the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import GGResult, check_grid_step, ggv
from lsd_ocp.api.phases import Phases, phases
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import check_outputs, default_output
from lsd_ocp.jobs.gg import unique_names
from lsd_ocp.qss.handling import PhaseRow

__all__ = ["GridJob", "PhasesJob", "pair_setups", "run_grid", "run_phases"]


@dataclass
class GridJob:
    """What one ``gg --grid`` run produced for one car."""

    result: GGResult
    files: list[Path] = field(default_factory=list)
    pngs: list[Path] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.result.name

    def summary(self) -> list[dict]:
        """Per speed: points inside, feasible, eigenvalue and N_diff ranges, f_ref."""
        return self.result.grid.summary() if self.result.grid is not None else []


def run_grid(
    configs: list[Path],
    *,
    step: float | str = 0.2,
    diff: Path | None = None,
    speeds: list[float] | None = None,
    output: Path | None = None,
    progress_factory=None,
) -> list[GridJob]:
    """``lsd-ocp gg CONFIG... --grid STEP``: envelopes, feasibility grid and handling maps.

    Writes one HDF5 per car (the ``gg`` layout plus the group ``grid``, and ``grid_active``
    for an active diff) and per speed a contour PNG (``<stem>_grid_<U>.png``), plus Bode and
    active-LSD PNGs where they apply.  Returns one :class:`GridJob` per car.
    """
    st = check_grid_step(step)
    cars = [Car.load(c, diff=diff) for c in configs]
    names = unique_names(cars)
    base = Path(output) if output is not None else default_output(names[0], "_gg.h5", "car")
    check_outputs(base, [base.with_name(f"{base.stem}_{n}.h5") for n in names
                         if len(cars) > 1], inputs=[*configs, diff])
    jobs = []
    for car, name in zip(cars, names, strict=True):
        bar = progress_factory(None, name) if progress_factory else None
        res = ggv(car, speeds, grid=st, progress=(bar.update if bar is not None else None),
                  check=False)
        if bar is not None:
            bar.close()
        res.envelopes.name = name
        path = base if len(cars) == 1 else base.with_name(f"{base.stem}_{name}.h5")
        job = GridJob(result=res, files=[res.to_hdf5(path)])
        job.pngs += res.save_plots(path.with_suffix(""), envelopes=False)
        jobs.append(job)
    return jobs


@dataclass
class PhasesJob:
    """What one ``gg --phases`` run produced."""

    rows: list[PhaseRow]
    text: str
    files: list[Path] = field(default_factory=list)
    result: Phases | None = None


def _is_differential_file(path: Path) -> bool:
    """True for a differential config (a mapping with ``type`` and no car sections)."""
    from lsd_ocp.config.loader import load_data

    data, _ = load_data(path)
    return isinstance(data, dict) and "type" in data and "vehicle" not in data


def pair_setups(configs: list[Path]) -> list[tuple[Path, Path | None]]:
    """(car, differential) pairs of a ``--phases`` file list.

    A differential file replaces the differential of the car file before it
    (``gg CAR.yaml A.yaml B.yaml --phases`` compares setups A and B on CAR); a car file that is
    not followed by differential files is a setup of its own.
    """
    pairs: list[tuple[Path, Path | None]] = []
    car: Path | None = None
    used = False
    for c in map(Path, configs):
        if _is_differential_file(c):
            if car is None:
                raise InputError(f"{c}: a differential file needs a car config before it "
                                 "(lsd-ocp gg CAR.yaml A.yaml B.yaml --phases)")
            pairs.append((car, c))
            used = True
        else:
            if car is not None and not used:
                pairs.append((car, None))
            car, used = c, False
    if car is not None and not used:
        pairs.append((car, None))
    return pairs


def run_phases(
    configs: list[Path],
    *,
    speeds: list[float] | None = None,
    output: Path | None = None,
) -> PhasesJob:
    """``lsd-ocp gg A.yaml B.yaml C.yaml --phases``: the four-phase comparison table.

    Prints nothing itself: returns the rows and the formatted text, and writes the table as
    ``<output stem>_phases.txt`` and an HDF5 (group ``phases``).
    """
    if not configs:
        raise InputError("--phases: give at least one car config")
    setups = pair_setups(configs)
    cars = [Car.load(car, diff=diff) for car, diff in setups]
    names = [c.name for c in cars]
    stems = [Path(d if d is not None else c).stem for c, d in setups]
    if any(d is not None for _, d in setups):
        names = stems
    if len(set(names)) != len(names):  # same car, different files: name them by file
        names = stems
    if len(set(names)) != len(names):
        names = [f"{n}_{i}" for i, n in enumerate(names)]
    base = Path(output) if output is not None else Path("results") / "phases.h5"
    txt = base.with_name(base.stem + "_phases.txt")
    check_outputs(base, [txt], inputs=configs)
    res = phases(cars, speeds=speeds, names=names, check=False)
    res.config_files = ", ".join(str(c) for c in configs)
    text = res.text
    results.write_text(txt, text)
    h5 = res.to_hdf5(base)
    return PhasesJob(rows=res.rows, text=text, files=[h5, txt], result=res)
