"""Handling jobs: ``lsd-ocp gg CONFIG --grid STEP`` and ``lsd-ocp gg A B C --phases`` (thesis
Chapter 6); ``lsd-ocp sim`` is :mod:`lsd_ocp.jobs.sim`."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import LoadedCar, check_outputs, default_output, load_car
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.gg import GGResult
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.handling import (
    MAP_UNITS,
    HandlingMaps,
    PhaseRow,
    format_phase_table,
    handling_maps,
    handling_optimal_active,
    phase_points,
    phase_table,
    point_metrics,
)

#: Smallest accepted grid step [m/s^2] (below it a map has hundreds of thousands of points).
MIN_GRID_STEP = 0.02
#: Largest accepted grid step [m/s^2].
MAX_GRID_STEP = 5.0


def handling_settings(car: Any):
    """The car's ``handling:`` section, or the defaults when the config has none."""
    from lsd_ocp.config.handling import HandlingSettings

    return getattr(car, "handling", None) or HandlingSettings()


def check_grid_step(step: Any) -> float:
    """Validate a ``--grid`` value; raises :class:`InputError` with a one-line message."""
    try:
        v = float(step)
    except (TypeError, ValueError):
        raise InputError(f"--grid: expected a step in m/s^2, got {step!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"--grid: expected a positive step in m/s^2, got {step!r}")
    if not MIN_GRID_STEP <= v <= MAX_GRID_STEP:
        raise InputError(
            f"--grid: step must be between {MIN_GRID_STEP} and {MAX_GRID_STEP} m/s^2, got {v:g}"
        )
    return v


@dataclass
class GridJob:
    """What one ``gg --grid`` run produced."""

    name: str
    gg: GGResult
    maps: list[HandlingMaps]
    active: list[HandlingMaps] = field(default_factory=list)
    bode: list[dict] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    pngs: list[Path] = field(default_factory=list)
    wall_time: float = 0.0

    def summary(self) -> list[dict]:
        """Per speed: points inside, feasible, eigenvalue and bandwidth ranges."""
        out = []
        for m in self.maps:
            e, _b = m.maps["eig_max"], m.maps["yaw_bandwidth_norm"]
            out.append(
                {
                    "speed": m.speed,
                    "points": m.grid.n_points,
                    "feasible": m.grid.n_feasible,
                    "eig_max_min": float(np.nanmin(e)) if np.isfinite(e).any() else np.nan,
                    "eig_max_max": float(np.nanmax(e)) if np.isfinite(e).any() else np.nan,
                    "bandwidth_ref_hz": m.bandwidth_ref,
                    "N_diff_min": float(np.nanmin(m.maps["N_diff"])),
                    "N_diff_max": float(np.nanmax(m.maps["N_diff"])),
                }
            )
        return out


def compute_grid(
    loaded: LoadedCar,
    step: float,
    speeds: list[float] | None = None,
    gg: GGResult | None = None,
    progress=None,
) -> GridJob:
    """GG envelopes (unless given), the feasibility grid and the handling maps of one car;
    for an active differential also the handling-optimal pressure maps (Sec 6.5)."""
    from lsd_ocp.jobs.gg import compute as gg_compute

    car = loaded.car
    hs = handling_settings(car)
    sp = speeds or hs.speeds or list(car.gg.speeds)
    t0 = time.perf_counter()
    if gg is None:
        gg = gg_compute(loaded, sp)
    ggv = gg.ggv_map()
    vm, tyre = build_models(car)
    fs = FeasibilitySolver(
        vm, tyre, max_sideslip=car.gg.max_sideslip, min_inside_load=car.gg.min_inside_load
    )
    job = GridJob(name=car.name, gg=gg, maps=[])
    for U in sp:
        grid = fs.grid(ggv, float(U), step, edge_margin=hs.edge_margin, progress=progress)
        maps = handling_maps(fs, grid, hs)
        job.maps.append(maps)
        if car.differential.type == "active":
            job.active.append(handling_optimal_active(fs, grid, hs))
    for bp in hs.bode_points:
        r = point_metrics(fs, bp.speed, bp.ax, bp.ay, hs)
        if r["ok"]:
            job.bode.append(
                {"label": f"{bp.speed:g} m/s, ax {bp.ax:g}, ay {bp.ay:g}", "A": r["A"], "B": r["B"]}
            )
    job.wall_time = time.perf_counter() - t0
    return job


def grid_group(maps: list[HandlingMaps], name: str = "grid") -> tuple[dict, dict]:
    """HDF5 group of the maps: datasets (speeds, ax, ay) on one common grid of multiples of
    the step (speeds whose envelope is smaller are padded with NaN / False)."""
    V = results.Var
    step = maps[0].grid.step
    k_lo = min(round(m.grid.ax[0] / step) for m in maps)
    k_hi = max(round(m.grid.ax[-1] / step) for m in maps)
    n_ay = max(len(m.grid.ay) for m in maps)
    ax = np.arange(k_lo, k_hi + 1) * step
    ay = np.arange(n_ay) * step
    shape = (len(maps), len(ax), len(ay))
    data = {n: np.full(shape, np.nan) for n in MAP_UNITS if n != "objective"}
    if any("objective" in m.maps for m in maps):
        data["objective"] = np.full(shape, np.nan)
    feasible = np.zeros(shape, dtype=bool)
    inside = np.zeros(shape, dtype=bool)
    for s, m in enumerate(maps):
        i0 = round(m.grid.ax[0] / step) - k_lo
        sl = (s, slice(i0, i0 + len(m.grid.ax)), slice(0, len(m.grid.ay)))
        feasible[sl] = m.grid.feasible
        inside[sl] = m.grid.inside
        for n in data:
            if n in m.maps:
                data[n][sl] = m.maps[n]
    dims = ("speeds", "ax", "ay")
    desc = {
        "N_diff": "differential yaw moment, Eq 6.7 (SAE: > 0 oversteer in a right turn)",
        "T_lock": "|T_left - T_right| (full difference)",
        "eig_max": "largest real part of the eigenvalues of A_j (Eq 6.24)",
        "yaw_bandwidth": "frequency where the steer -> yaw-rate gain falls through 1/sqrt(2) "
                         "rad/s/rad (Sec 6.3.3); NaN: no crossing in the frequency range",
        "yaw_bandwidth_norm": "yaw_bandwidth / its value at ax = ay = 0 at the same speed",
        "understeer_angle": "delta - l r / U (Eq 6.32-6.33), > 0 understeer",
        "yaw_gain": "static steer -> yaw-rate gain |H(0)|",
        "diff_u": "differential input (active clutch pressure)",
        "objective": "J = Ws lambda_max - Wa f_norm (Eq 6.37)",
    }
    group = {
        "speeds": V(np.array([m.speed for m in maps]), "m/s", ("speeds",)),
        "ax": V(ax, "m/s^2", ("ax",), "grid longitudinal acceleration"),
        "ay": V(ay, "m/s^2", ("ay",), "grid lateral acceleration (right-hand turn)"),
        "feasible": V(feasible, "1", dims, "the feasibility NLP converged"),
        "inside": V(inside, "1", dims, "inside the envelope (solved)"),
        "bandwidth_ref": V(np.array([m.bandwidth_ref for m in maps]), "Hz", ("speeds",)),
    }
    for n, arr in data.items():
        group[n] = V(arr, MAP_UNITS[n], dims, desc.get(n, ""))
    attrs = {
        "grid_step": step,
        "n_points": int(inside.sum()),
        "n_feasible": int(feasible.sum()),
        "bandwidth_definition": "|H(j 2 pi f)| = 1/sqrt(2) rad/s/rad (absolute), lowest "
                                "downward crossing",
    }
    return group, attrs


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
    from lsd_ocp.jobs.gg import to_result_file
    from lsd_ocp.qss import handling_plots as hp

    st = check_grid_step(step)
    loaded = [load_car(c, diff) for c in configs]
    names = [lc.car.name for lc in loaded]
    if len(set(names)) != len(names):
        names = [f"{n}_{i}" for i, n in enumerate(names)]
    base = Path(output) if output is not None else default_output(names[0], "_gg.h5", "car")
    check_outputs(base, [base.with_name(f"{base.stem}_{n}.h5") for n in names
                         if len(loaded) > 1], inputs=[*configs, diff])
    jobs = []
    for lc, name in zip(loaded, names, strict=True):
        bar = progress_factory(None, name) if progress_factory else None
        job = compute_grid(lc, st, speeds, progress=(bar.update if bar is not None else None))
        if bar is not None:
            bar.close()
        job.name = name
        path = base if len(loaded) == 1 else base.with_name(f"{base.stem}_{name}.h5")
        rf = to_result_file(job.gg, lc)
        rf.groups["grid"], rf.group_attrs["grid"] = grid_group(job.maps)
        if job.active:
            rf.groups["grid_active"], rf.group_attrs["grid_active"] = grid_group(job.active)
        job.files.append(results.write(path, rf))
        for m in job.maps:
            job.pngs.append(
                hp.handling_contours(m, path.with_name(f"{path.stem}_grid_{m.speed:g}.png"), name)
            )
        for m in job.active:
            job.pngs.append(
                hp.active_contours(m, path.with_name(f"{path.stem}_active_{m.speed:g}.png"), name)
            )
        if job.bode:
            hs = handling_settings(lc.car)
            f = np.logspace(np.log10(hs.freq_min), np.log10(hs.freq_max), hs.freq_points)
            job.pngs.append(hp.bode(job.bode, path.with_name(f"{path.stem}_bode.png"), f))
        jobs.append(job)
    return jobs


@dataclass
class PhasesJob:
    """What one ``gg --phases`` run produced."""

    rows: list[PhaseRow]
    text: str
    files: list[Path] = field(default_factory=list)


def compute_phases(
    loaded: list[LoadedCar], names: list[str], speeds: list[float] | None = None
) -> list[PhaseRow]:
    """Tables 6.6-6.7: the phase points are placed on the envelope of the first config (the
    reference setup) so that every setup is compared at the same accelerations."""
    from lsd_ocp.jobs.gg import compute as gg_compute

    hs = handling_settings(loaded[0].car)
    sp = speeds or list(hs.phase_speeds)
    ref_gg = gg_compute(loaded[0], sp)
    ggv = ref_gg.ggv_map()
    pts = {U: phase_points(ggv, U, hs.phases) for U in sp}
    rows = []
    for lc, name in zip(loaded, names, strict=True):
        vm, tyre = build_models(lc.car)
        fs = FeasibilitySolver(
            vm, tyre, max_sideslip=lc.car.gg.max_sideslip, min_inside_load=lc.car.gg.min_inside_load
        )
        for U in sp:
            rows.append(phase_table(fs, name, U, pts[U], handling_settings(lc.car)))
    return rows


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


def phases_group(rows: list[PhaseRow]) -> dict:
    """The HDF5 group ``phases`` of a four-phase comparison (one row per setup and speed).

    Per (row, phase): ``ax``, ``ay`` [m/s^2], ``eig_max`` [1/s], ``yaw_bandwidth_norm`` [-],
    ``N_diff`` [N m] and the clutch state ``T_cap``, ``T_lock`` [N m] and ``dw`` [rad/s].
    """
    V = results.Var
    rp = ("row", "phase")

    def arr(name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in rows], dtype=float)

    return {
        "setup": V(np.array([r.setup for r in rows], dtype=object), "1", ("row",)),
        "speed": V(np.array([r.speed for r in rows]), "m/s", ("row",)),
        "phase": V(np.array(rows[0].names, dtype=object), "1", ("phase",)),
        "ax": V(arr("ax"), "m/s^2", rp),
        "ay": V(arr("ay"), "m/s^2", rp),
        "eig_max": V(arr("eig_max"), "1/s", rp),
        "yaw_bandwidth_norm": V(arr("bandwidth_norm"), "1", rp,
                                "1/sqrt(2) rad/s/rad crossing over its value at ax = ay = 0"),
        "N_diff": V(arr("N_diff"), "N m", rp),
        "T_cap": V(arr("T_cap"), "N m", rp, "clutch capacity"),
        "T_lock": V(arr("T_lock"), "N m", rp, "transmitted |T_left - T_right|"),
        "dw": V(arr("dw"), "rad/s", rp, "driven-axle wheel-speed difference left - right"),
    }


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
    loaded = [load_car(car, diff) for car, diff in setups]
    names = [lc.car.name for lc in loaded]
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
    rows = compute_phases(loaded, names, speeds)
    text = format_phase_table(rows)
    results.write_text(txt, text)
    rf = results.ResultFile(
        kind="phases",
        groups={"phases": phases_group(rows)},
        attrs={"config_files": ", ".join(str(c) for c in configs)},
    )
    h5 = results.write(base, rf)
    return PhasesJob(rows=rows, text=text, files=[h5, txt])
