"""``lsd-ocp sim MANOEUVRE``: the closed-loop simulation (thesis Sec 4.1.11, Sec 6.3.2) of
:func:`lsd_ocp.api.sim.simulate`, written as HDF5 (group ``sim``) and PNG."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.api.sim import MAX_SIM_STEPS, Simulation, load_manoeuvre, simulate
from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.jobs.common import check_outputs, default_output

__all__ = ["MAX_SIM_STEPS", "SimJob", "load_manoeuvre", "run_sim"]


@dataclass
class SimJob:
    """What one ``sim`` run produced."""

    result: Any
    table: str
    simulation: Simulation | None = None
    files: list[Path] = field(default_factory=list)
    pngs: list[Path] = field(default_factory=list)
    wall_time: float = 0.0


def run_sim(manoeuvre_path: str | Path, output: Path | None = None) -> SimJob:
    """``lsd-ocp sim MANOEUVRE.yaml``: the closed-loop run, its eigenvalues over time, the
    Table 6.4 comparison at ``sim.check_times``; HDF5 (group ``sim``) and PNG.

    A run whose car leaves the path is refused as before (InputError, nothing written); one
    whose integrator fails is written, flagged, and raises SolverError.
    """
    t0 = time.perf_counter()
    man = load_manoeuvre(manoeuvre_path)
    out = Path(output) if output is not None else default_output(man.name, "_sim.h5", "manoeuvre")
    check_outputs(out, [out.with_suffix(".png")], inputs=[manoeuvre_path])
    sim = simulate(manoeuvre_path, check=False)
    if sim.status == "left_path":
        raise InputError(sim.message)
    job = SimJob(result=sim.result, table=sim.table, simulation=sim)
    job.files.append(sim.to_hdf5(out))
    job.pngs += sim.save_plots(out.with_suffix(""))
    job.wall_time = time.perf_counter() - t0
    if not sim.converged:
        raise SolverError(sim.message, result=sim)
    return job
