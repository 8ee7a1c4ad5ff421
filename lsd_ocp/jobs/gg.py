"""``lsd-ocp gg``: GG-V envelopes of one or more cars, to HDF5 and PNG (thesis Chapter 5)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lsd_ocp import plots, results
from lsd_ocp.jobs.common import LoadedCar, check_outputs, default_output, load_car
from lsd_ocp.qss.gg import GGResult
from lsd_ocp.qss.gg_problem import POINT_UNITS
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


def compute(loaded: LoadedCar, speeds: list[float] | None = None, progress=None) -> GGResult:
    """The GG-V map of one loaded car (``meta["wall_time"]``: the envelopes' solve, without
    building the solver, which a second map of the same car reuses)."""
    car = loaded.car
    gg_solver(car)  # built (or found) before the clock starts
    t0 = time.perf_counter()
    res = ggv_map(car, speeds=speeds, progress=progress)
    res.meta["wall_time"] = time.perf_counter() - t0
    return res


def to_result_file(res: GGResult, loaded: LoadedCar) -> results.ResultFile:
    """The HDF5 layout of a GG run (see docs/results.md)."""
    speeds = res.speeds
    envs = res.envelopes
    V = results.Var
    env_group = {
        "speeds": V(speeds, "m/s", ("speeds",)),
        "theta": V(
            np.array([e.theta for e in envs]),
            "rad" if res.meta.get("form") == "polar" else "m/s^2",
            ("speeds", "point"),
        ),
        "ax": V(
            np.array([e.ax for e in envs]),
            "m/s^2",
            ("speeds", "point"),
            "longitudinal acceleration on the envelope (ay >= 0 side)",
        ),
        "ay": V(
            np.array([e.ay for e in envs]),
            "m/s^2",
            ("speeds", "point"),
            "lateral acceleration on the envelope (right-hand turn, SAE)",
        ),
        "converged": V(np.array([e.converged for e in envs]), "1", ("speeds", "point")),
        "area": V(
            np.array([e.area for e in envs]),
            "m^2/s^4",
            ("speeds",),
            "area of the full (mirrored) envelope",
        ),
        "ax_centre": V(np.array([e.ax_c for e in envs]), "m/s^2", ("speeds",)),
        "iterations": V(np.array([e.iterations for e in envs]), "1", ("speeds", "point")),
        "solve_time": V(np.array([e.solve_time for e in envs]), "s", ("speeds", "point")),
        "status": V(np.array([e.status for e in envs], dtype=object), "1", ("speeds", "point")),
    }
    pts = {"speeds": V(speeds, "m/s", ("speeds",))}
    for name, unit in POINT_UNITS.items():
        if name in ("ax", "ay"):
            continue
        arr = np.array([e.outputs[name] for e in envs])
        dims = ("speeds", "point") + (
            ("wheel",) if arr.ndim == 3 and arr.shape[2] == 4 else ("k",) if arr.ndim == 3 else ()
        )
        pts[name] = V(arr, unit, dims)
    return results.ResultFile(
        kind="gg",
        groups={
            "/": {"speeds": V(speeds, "m/s", ("speeds",))},
            "envelope": env_group,
            "points": pts,
        },
        group_attrs={
            "envelope": {
                "form": res.meta.get("form"),
                "n_points": res.meta["points"],
                "lambda_mu": res.meta["friction"],
                "nlp_variables": res.meta["n_z"],
                "nlp_constraints": res.meta["n_g"],
                "method": res.meta["method"],
                "wall_time": res.meta.get("wall_time", 0.0),
                "n_failed": res.n_failed,
            },
            "points": {
                "T_lock_convention": "T_lock = |T_left - T_right| (full "
                "difference; thesis Ch. 3); Ch. 7 values are half",
                "wheel_order": "FL, FR, RL, RR",
            },
        },
        attrs={
            "config_yaml": loaded.yaml_text,
            "config_file": str(loaded.path),
            "name": res.name,
            "differential": res.meta.get("diff", ""),
        },
    )


def run(
    configs: list[Path],
    *,
    diff: Path | None = None,
    speeds: list[float] | None = None,
    output: Path | None = None,
    progress_factory=None,
) -> GGJob:
    """Load every config, compute its GG-V map, write one HDF5 per car and the PNGs."""
    loaded = [load_car(c, diff) for c in configs]
    names = [lc.car.name for lc in loaded]
    if len(set(names)) != len(names):
        names = [f"{lc.car.name}_{i}" for i, lc in enumerate(loaded)]
    base = Path(output) if output is not None else default_output(names[0], "_gg.h5", "car")
    per_car = [base if len(loaded) == 1 else base.with_name(f"{base.stem}_{n}.h5") for n in names]
    check_outputs(base, [*(p for p in per_car if p != base), base.with_suffix(".png"),
                         base.with_name(base.stem + "_diff.png")], inputs=[*configs, diff])
    job = GGJob(results=[])
    t0 = time.perf_counter()
    for lc, name in zip(loaded, names, strict=True):
        sp = speeds if speeds is not None else lc.car.gg.speeds
        total = len(sp) * lc.car.gg.points
        bar = progress_factory(total, name) if progress_factory else None
        res = compute(lc, speeds, progress=(bar.update if bar is not None else None))
        if bar is not None:
            bar.close()
        res.name = name
        job.results.append(res)
        path = base if len(loaded) == 1 else base.with_name(f"{base.stem}_{name}.h5")
        job.files.append(results.write(path, to_result_file(res, lc)))
    job.pngs.append(plots.gg_envelopes(job.results, base.with_suffix(".png")))
    job.pngs.append(plots.gg_diff_traces(job.results, base.with_name(base.stem + "_diff.png")))
    job.wall_time = time.perf_counter() - t0
    return job
