"""GG-V envelopes of a car (thesis Ch. 5) and, on request, the feasibility grid and handling
maps inside them (Ch. 6): :func:`ggv` returns a :class:`GGResult`.

The envelopes come from the GG-V pipeline (:func:`lsd_ocp.qss.pipeline.ggv_map`: one solver
per car and settings, kept in :data:`lsd_ocp.cache.CACHE`); the grid from
:class:`lsd_ocp.qss.grid.FeasibilitySolver` and :mod:`lsd_ocp.qss.handling` (Secs 6.1-6.5).
Nothing here writes a file: :meth:`GGResult.to_hdf5` and :meth:`GGResult.save_plots` do.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from lsd_ocp import plots, results
from lsd_ocp.api.car import Car
from lsd_ocp.api.result import Result, register
from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.qss import gg as qgg
from lsd_ocp.qss.gg_problem import POINT_UNITS
from lsd_ocp.qss.grid import GridResult
from lsd_ocp.qss.handling import MAP_UNITS, HandlingMaps
from lsd_ocp.qss.pipeline import gg_solver, ggv_map

__all__ = [
    "GGResult",
    "HandlingGrid",
    "check_grid_step",
    "check_speeds",
    "envelope_group",
    "gg_result_file",
    "ggv",
    "grid_group",
    "handling_settings",
    "plot_envelopes",
    "save_figures",
]

#: Accepted GG-V speeds [m/s] (below 1 m/s the QSS slip definitions degenerate).
SPEED_RANGE = (1.0, 150.0)
#: Smallest accepted grid step [m/s^2] (below it a map has hundreds of thousands of points).
MIN_GRID_STEP = 0.02
#: Largest accepted grid step [m/s^2].
MAX_GRID_STEP = 5.0
#: Accepted road friction scales (thesis Sec 7.3.1), as a track file's ``friction``.
FRICTION_RANGE = (0.05, 2.0)


# ------------------------------------------------------------------------------------------
# Input checks (the one-line messages the CLI prints)
# ------------------------------------------------------------------------------------------
def _shown(value: Any) -> str:
    if isinstance(value, str):
        return value
    try:
        items = list(value)
    except TypeError:
        items = [value]
    return ",".join(f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool)
                    else str(v) for v in items)


def check_speeds(speeds: Any, *, shown: str | None = None) -> list[float]:
    """Validate GG-V speeds: strictly increasing, each in :data:`SPEED_RANGE` [m/s].

    ``speeds`` is a number or a sequence of numbers (or of number texts, as the CLI's
    ``--speeds U1,U2,...`` parts); ``shown`` is how the value appears in the message
    (default: the speeds comma-separated).  Raises :class:`InputError` with the line the CLI
    prints for ``--speeds``.
    """
    lo, hi = SPEED_RANGE
    text = _shown(speeds) if shown is None else shown
    what = (f"--speeds: expected strictly increasing positive speeds in m/s, each from "
            f"{lo:g} to {hi:g}, comma-separated")
    items = [speeds] if isinstance(speeds, int | float | str) else speeds
    try:
        values = [float(v) for v in items]
    except (TypeError, ValueError):
        raise InputError(f"{what}, got {text!r}") from None
    if not values or any(not math.isfinite(v) or not lo <= v <= hi for v in values):
        raise InputError(f"{what}, got {text!r}")
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise InputError(f"{what}: {text!r} is not increasing")
    return values


def check_grid_step(step: Any) -> float:
    """Validate a grid step [m/s^2] (``--grid``); raises :class:`InputError` (one line)."""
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


def _check_friction(friction: Any) -> float:
    lo, hi = FRICTION_RANGE
    try:
        v = float(friction)
    except (TypeError, ValueError):
        v = float("nan")
    if not math.isfinite(v) or not lo <= v <= hi:
        raise InputError(f"friction: expected a road friction scale from {lo:g} to {hi:g}, "
                         f"got {friction!r}")
    return v


def as_car(car: Car | str | Path) -> Car:
    """``car``, or the car file it names (:meth:`Car.load`)."""
    if isinstance(car, Car):
        return car
    if isinstance(car, str | Path):
        return Car.load(car)
    raise InputError(f"car: expected a Car or the path of a car file, got {type(car).__name__}")


def handling_settings(config: Any) -> Any:
    """The car config's ``handling:`` section, or the defaults when it has none."""
    from lsd_ocp.config.handling import HandlingSettings

    return getattr(config, "handling", None) or HandlingSettings()


# ------------------------------------------------------------------------------------------
# The feasibility grid and handling maps (Ch. 6)
# ------------------------------------------------------------------------------------------
@dataclass(eq=False)
class HandlingGrid:
    """The feasibility grid inside the envelopes and the handling maps on it (Secs 6.1-6.5).

    Attributes
    ----------
    step : float
        Grid step [m/s^2].
    maps : list of HandlingMaps
        One per speed: N_diff (Eq 6.7), Re(lambda) (Eq 6.24), yaw-rate bandwidth (Sec 6.3.3),
        understeer angle (Eqs 6.32-6.33).
    active : list of HandlingMaps
        The handling-optimal active-LSD maps (Sec 6.5, Eq 6.37); empty for a passive diff.
    bode : list of dict
        The linear systems (``label``, ``A``, ``B``) at the car's ``handling.bode_points``
        (Figs 6.14-6.15); not stored in result files, so empty after a load.
    freqs : ndarray
        Frequencies of the Bode plot [Hz].
    wall_time : float
        Wall time of the grid solves [s].
    """

    step: float
    maps: list[HandlingMaps]
    active: list[HandlingMaps] = field(default_factory=list)
    bode: list[dict] = field(default_factory=list)
    freqs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_time: float = 0.0

    def summary(self) -> list[dict]:
        """Per speed: points inside, feasible, eigenvalue and N_diff ranges, f_ref."""
        out = []
        for m in self.maps:
            e = m.maps["eig_max"]
            fin = np.isfinite(e).any()
            out.append({
                "speed": m.speed,
                "points": m.grid.n_points,
                "feasible": m.grid.n_feasible,
                "eig_max_min": float(np.nanmin(e)) if fin else np.nan,
                "eig_max_max": float(np.nanmax(e)) if fin else np.nan,
                "bandwidth_ref_hz": m.bandwidth_ref,
                "N_diff_min": float(np.nanmin(m.maps["N_diff"])),
                "N_diff_max": float(np.nanmax(m.maps["N_diff"])),
            })
        return out


def _solve_grid(config: Any, env: qgg.GGResult, speeds: list[float], step: float,
                friction: float, progress: Callable[[int], None] | None) -> HandlingGrid:
    """The feasibility grid and handling maps of ``config`` inside the envelopes ``env`` at
    ``speeds``; for an active differential also the handling-optimal pressure maps."""
    from lsd_ocp.models.build import build_models
    from lsd_ocp.qss.grid import FeasibilitySolver
    from lsd_ocp.qss.handling import handling_maps, handling_optimal_active, point_metrics

    hs = handling_settings(config)
    t0 = time.perf_counter()
    gmap = env.ggv_map()
    vm, tyre = build_models(config)
    fs = FeasibilitySolver(vm, tyre, max_sideslip=config.gg.max_sideslip,
                           min_inside_load=config.gg.min_inside_load)
    out = HandlingGrid(step=step, maps=[])
    for U in speeds:
        g = fs.grid(gmap, float(U), step, friction, edge_margin=hs.edge_margin,
                    progress=progress)
        out.maps.append(handling_maps(fs, g, hs))
        if config.differential.type == "active":
            out.active.append(handling_optimal_active(fs, g, hs))
    for bp in hs.bode_points:
        r = point_metrics(fs, bp.speed, bp.ax, bp.ay, hs, friction)
        if r["ok"]:
            out.bode.append({"label": f"{bp.speed:g} m/s, ax {bp.ax:g}, ay {bp.ay:g}",
                             "A": r["A"], "B": r["B"]})
    out.freqs = _freqs(hs)
    out.wall_time = time.perf_counter() - t0
    return out


def _freqs(hs: Any) -> np.ndarray:
    return np.logspace(np.log10(hs.freq_min), np.log10(hs.freq_max), hs.freq_points)


#: Descriptions of the map datasets of the groups ``grid`` / ``grid_active``.
_MAP_DESCRIPTIONS = {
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


def grid_group(maps: list[HandlingMaps]) -> tuple[dict[str, results.Var], dict[str, Any]]:
    """HDF5 group (datasets, attributes) of the maps: one common grid of multiples of the step
    (speeds whose envelope is smaller are padded with NaN / False); see docs/results.md."""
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
    group = {
        "speeds": V(np.array([m.speed for m in maps]), "m/s", ("speeds",)),
        "ax": V(ax, "m/s^2", ("ax",), "grid longitudinal acceleration"),
        "ay": V(ay, "m/s^2", ("ay",), "grid lateral acceleration (right-hand turn)"),
        "feasible": V(feasible, "1", dims, "the feasibility NLP converged"),
        "inside": V(inside, "1", dims, "inside the envelope (solved)"),
        "bandwidth_ref": V(np.array([m.bandwidth_ref for m in maps]), "Hz", ("speeds",)),
    }
    for n, arr in data.items():
        group[n] = V(arr, MAP_UNITS[n], dims, _MAP_DESCRIPTIONS.get(n, ""))
    attrs = {
        "grid_step": step,
        "n_points": int(inside.sum()),
        "n_feasible": int(feasible.sum()),
        "bandwidth_definition": "|H(j 2 pi f)| = 1/sqrt(2) rad/s/rad (absolute), lowest "
                                "downward crossing",
    }
    return group, attrs


def _maps_from_group(grp: dict[str, results.Var], attrs: dict[str, Any],
                     envelopes: list[qgg.Envelope], friction: float) -> list[HandlingMaps]:
    """The maps of a stored group, each on the group's common grid (NaN / False outside its
    own), with the envelope edge of its speed; the vehicle states are not stored."""
    step = float(attrs["grid_step"])
    ax, ay = np.asarray(grp["ax"].data, float), np.asarray(grp["ay"].data, float)
    out = []
    for s, U in enumerate(np.asarray(grp["speeds"].data, float)):
        inside = np.asarray(grp["inside"].data[s], bool)
        env = next((e for e in envelopes if abs(e.speed - U) < 1e-9), None)
        ok = env.converged if env is not None else np.zeros(0, bool)
        g = GridResult(
            speed=float(U), step=step, ax=ax, ay=ay, inside=inside,
            feasible=np.asarray(grp["feasible"].data[s], bool), x=np.zeros(0), u=np.zeros(0),
            a_lt=np.zeros(0), outputs={}, iterations=np.zeros(inside.shape, int),
            solve_time=np.zeros(inside.shape),
            edge_ax=env.ax[ok] if env is not None else np.zeros(0),
            edge_ay=env.ay[ok] if env is not None else np.zeros(0), friction=friction)
        maps = {n: np.asarray(grp[n].data[s], float) for n in MAP_UNITS if n in grp}
        out.append(HandlingMaps(grid=g, maps=maps,
                                bandwidth_ref=float(grp["bandwidth_ref"].data[s])))
    return out


# ------------------------------------------------------------------------------------------
# The GG result file layout (kind "gg"; also the envelope part of a QSS lap's file)
# ------------------------------------------------------------------------------------------
def envelope_group(res: qgg.GGResult) -> tuple[dict[str, results.Var], dict[str, Any]]:
    """The group ``envelope`` of a result file and its attributes (docs/results.md): the
    boundary points of the qss-level GG-V map ``res`` per speed (thesis Sec 5.2), their
    converged flags and solver statistics, and the areas.  ``gg`` files
    (:func:`gg_result_file`) and QSS ``lap`` files (:meth:`lsd_ocp.api.lap.QSSLap.to_result_file`)
    store their map with it; it needs no per-point model outputs."""
    envs = res.envelopes
    V = results.Var
    group = {
        "speeds": V(res.speeds, "m/s", ("speeds",)),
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
    attrs = {
        "form": res.meta.get("form"),
        "n_points": res.meta["points"],
        "lambda_mu": res.meta["friction"],
        "nlp_variables": res.meta["n_z"],
        "nlp_constraints": res.meta["n_g"],
        "method": res.meta["method"],
        "wall_time": res.meta.get("wall_time", 0.0),
        "n_failed": res.n_failed,
    }
    return group, attrs


def gg_result_file(res: qgg.GGResult, *, config_yaml: str, config_file: str) -> results.ResultFile:
    """The HDF5 layout of GG-V envelopes (kind ``gg``, docs/results.md): groups ``/``,
    ``envelope`` (:func:`envelope_group`) and ``points`` of the qss-level result ``res``, with
    the car's resolved YAML ``config_yaml`` and its file ``config_file``."""
    speeds = res.speeds
    envs = res.envelopes
    V = results.Var
    env_group, env_attrs = envelope_group(res)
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
            "envelope": env_attrs,
            "points": {
                "T_lock_convention": "T_lock = |T_left - T_right| (full "
                "difference; thesis Ch. 3); Ch. 7 values are half",
                "wheel_order": "FL, FR, RL, RR",
            },
        },
        attrs={
            "config_yaml": config_yaml,
            "config_file": config_file,
            "name": res.name,
            "differential": res.meta.get("diff", ""),
        },
    )


def envelopes_from_result_file(rf: results.ResultFile, path: Path) -> qgg.GGResult:
    """The qss-level envelopes held by the groups ``envelope`` and ``points`` of ``rf``
    (a ``gg`` file, or the map part of a QSS lap's file); InputError when they are missing."""
    env, pts = rf.groups.get("envelope"), rf.groups.get("points")
    need = ("speeds", "theta", "ax", "ay", "converged", "ax_centre", "iterations",
            "solve_time", "status")
    if env is None or pts is None or any(k not in env for k in need):
        raise InputError(f"{path}: envelope: expected the groups 'envelope' and 'points' of "
                         "GG-V envelopes")
    speeds = np.asarray(env["speeds"].data, float)
    envelopes = []
    for j, U in enumerate(speeds):
        outputs = {"ax": np.asarray(env["ax"].data[j]), "ay": np.asarray(env["ay"].data[j])}
        outputs.update({n: np.asarray(v.data[j]) for n, v in pts.items() if n != "speeds"})
        envelopes.append(qgg.Envelope(
            speed=float(U), theta=np.asarray(env["theta"].data[j]),
            ax_c=float(env["ax_centre"].data[j]),
            converged=np.asarray(env["converged"].data[j], bool),
            iterations=np.asarray(env["iterations"].data[j]),
            status=[str(s) for s in env["status"].data[j]],
            solve_time=np.asarray(env["solve_time"].data[j]), outputs=outputs))
    ga = rf.group_attrs.get("envelope", {})
    form = ga.get("form")
    meta = {
        "form": None if form == "none" else form,
        "points": int(ga.get("n_points", len(envelopes[0].converged) if envelopes else 0)),
        "friction": float(ga.get("lambda_mu", 1.0)),
        "n_z": ga.get("nlp_variables"),
        "n_g": ga.get("nlp_constraints"),
        "method": ga.get("method"),
        "wall_time": float(ga.get("wall_time", 0.0)),
        "diff": str(rf.attrs.get("differential", "")),
    }
    return qgg.GGResult(name=str(rf.attrs.get("name", "car")), envelopes=envelopes, meta=meta)


# ------------------------------------------------------------------------------------------
# Figures
# ------------------------------------------------------------------------------------------
def plot_envelopes(results: list[GGResult]) -> dict[str, Any]:
    """The envelopes of several cars in one figure each: ``""`` the GG-V envelopes (one panel
    per speed, Ch. 5) and ``"diff"`` the locking torque, yaw moment (and active pressure)
    along them.  Nothing is written."""
    envs = [r.envelopes for r in results]
    return {"": plots.make_gg_envelopes_figure(envs), "diff": plots.make_gg_diff_figure(envs)}


def save_figures(figures: dict[str, Any], stem: str | Path) -> list[Path]:
    """Write ``figures`` as ``<stem>_<name>.png`` (``<stem>.png`` for ``""``) the way every
    lsd-ocp PNG is saved (:data:`lsd_ocp.plots.SAVEFIG`), closing each; returns the paths."""
    import matplotlib.pyplot as plt

    out = []
    for name, fig in figures.items():
        try:
            out.append(plots.save(fig, Path(f"{stem}_{name}.png" if name else f"{stem}.png")))
        finally:
            plt.close(fig)
    return out


# ------------------------------------------------------------------------------------------
# The result
# ------------------------------------------------------------------------------------------
@register
@dataclass(eq=False)
class GGResult(Result):
    """GG-V envelopes of a car (thesis Ch. 5), with the handling grid when one was solved.

    Attributes
    ----------
    car : Car
        The car (after :func:`lsd_ocp.load`: rebuilt from the file's ``config_yaml``).
    envelopes : lsd_ocp.qss.gg.GGResult
        The envelopes per speed (boundary points, outputs, converged flags, solver stats) and
        ``meta`` (form, points, friction, NLP size, method, wall_time, diff).
    grid : HandlingGrid or None
        The feasibility grid and handling maps (Ch. 6), when ``ggv(..., grid=STEP)``.
    """

    kind = "gg"
    savefig: ClassVar[dict[str, Any]] = plots.SAVEFIG

    car: Car
    envelopes: qgg.GGResult
    grid: HandlingGrid | None = None

    @property
    def name(self) -> str:
        """The name of the map (the car's, or the one a job gave it)."""
        return self.envelopes.name

    @property
    def speeds(self) -> np.ndarray:
        """The envelope speeds [m/s]."""
        return self.envelopes.speeds

    @property
    def friction(self) -> float:
        """The road friction scale of the envelopes (thesis Sec 7.3.1) [1]."""
        return float(self.envelopes.meta["friction"])

    @property
    def n_failed(self) -> int:
        """Envelope points that did not converge (flagged, left out of areas)."""
        return self.envelopes.n_failed

    @property
    def converged(self) -> bool:
        """True when every envelope point converged."""
        return self.n_failed == 0

    @property
    def wall_time(self) -> float:
        """Wall time of the envelope solves [s] (without building the solver)."""
        return float(self.envelopes.meta.get("wall_time", 0.0))

    @property
    def stats(self) -> dict[str, Any]:
        """Points, failed points, IPOPT iterations per point (mean, max, total), NLP size,
        method and wall times [s]."""
        envs = self.envelopes.envelopes
        its = np.concatenate([np.ravel(e.iterations) for e in envs]) if envs else np.zeros(0)
        m = self.envelopes.meta
        out = {
            "points": int(sum(e.converged.size for e in envs)),
            "failed": self.n_failed,
            "iterations": {"mean": float(its.mean()) if its.size else 0.0,
                           "max": int(its.max()) if its.size else 0,
                           "total": int(its.sum())},
            "nlp_variables": m.get("n_z"),
            "nlp_constraints": m.get("n_g"),
            "method": m.get("method"),
            "wall_time": self.wall_time,
        }
        if self.grid is not None:
            out["grid_points"] = int(sum(g.grid.n_points for g in self.grid.maps))
            out["grid_feasible"] = int(sum(g.grid.n_feasible for g in self.grid.maps))
            out["grid_wall_time"] = self.grid.wall_time
        return out

    def failure_message(self) -> str:
        """The one line of a map with unconverged points."""
        return (f"{self.n_failed} GG point(s) did not converge; they are flagged "
                "('converged' = false) and left out of areas")

    def area(self, speed: float) -> float:
        """Area of the full (mirrored) envelope at ``speed`` [m/s], (m/s^2)^2, from its
        converged points; InputError when the map has no envelope at that speed."""
        for e in self.envelopes.envelopes:
            if abs(e.speed - float(speed)) < 1e-9:
                return float(e.area)
        have = ", ".join(f"{v:g}" for v in self.speeds)
        raise InputError(f"area: no envelope at {float(speed):g} m/s; the map has {have} m/s")

    def summary(self) -> list[dict]:
        """Per speed: area, peak ay, max and min ax, points converged (the CLI's table)."""
        return self.envelopes.summary()

    def arrays(self) -> dict[str, results.Var]:
        """Every dataset of the result file by ``group/name`` (``envelope/ax``,
        ``points/Fz``, ``grid/eig_max``, ...), with its units."""
        rf = self.to_result_file()
        return {f"{g}/{n}": v for g, grp in rf.groups.items() if g != "/"
                for n, v in grp.items()}

    def to_result_file(self) -> results.ResultFile:
        """The ``gg`` layout (docs/results.md), plus the groups ``grid`` (and ``grid_active``
        for an active differential) when a grid was solved."""
        rf = gg_result_file(self.envelopes, config_yaml=self.car.yaml_text,
                            config_file="" if self.car.path is None else str(self.car.path))
        if self.grid is not None:
            rf.groups["grid"], rf.group_attrs["grid"] = grid_group(self.grid.maps)
            if self.grid.active:
                rf.groups["grid_active"], rf.group_attrs["grid_active"] = grid_group(
                    self.grid.active)
        return rf

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> GGResult:
        """The result a ``gg`` file holds (the car from its ``config_yaml``)."""
        text = rf.attrs.get("config_yaml")
        if not isinstance(text, str):
            raise InputError(f"{path}: config_yaml: expected the car's YAML text attribute")
        file = str(rf.attrs.get("config_file", ""))
        car = Car.from_yaml_text(text, path=file or None)
        env = envelopes_from_result_file(rf, path)
        grid = None
        if "grid" in rf.groups:
            fr = float(env.meta["friction"])
            grid = HandlingGrid(
                step=float(rf.group_attrs["grid"]["grid_step"]),
                maps=_maps_from_group(rf.groups["grid"], rf.group_attrs["grid"],
                                      env.envelopes, fr),
                freqs=_freqs(handling_settings(car.config)))
            if "grid_active" in rf.groups:
                grid.active = _maps_from_group(rf.groups["grid_active"],
                                               rf.group_attrs["grid_active"], env.envelopes, fr)
        return cls(car=car, envelopes=env, grid=grid)

    def plot(self, *, envelopes: bool = True, grid: bool = True, **_: Any) -> dict[str, Any]:
        """Figures by PNG suffix: ``""`` the envelopes, ``"diff"`` the differential traces
        and, for two speeds or more, ``"surface"`` the GG-V surface in (a_y, a_x, U)
        (:func:`lsd_ocp.plots.make_gg_surface_figure`) (``envelopes=True``); with a grid
        (``grid=True``) ``"grid_<U>"`` the handling maps per speed (Figs 6.2-6.13),
        ``"active_<U>"`` the active-LSD maps (Figs 6.20-6.23) and ``"bode"`` the steer ->
        yaw-rate response (Figs 6.14-6.15).  Nothing is written."""
        from lsd_ocp.qss import handling_plots as hp

        figs = plot_envelopes([self]) if envelopes else {}
        surface = plots.make_gg_surface_figure([self.envelopes]) if envelopes else None
        if surface is not None:
            figs["surface"] = surface
        if grid and self.grid is not None:
            for m in self.grid.maps:
                figs[f"grid_{m.speed:g}"] = hp.make_handling_figure(m, self.name)
            for m in self.grid.active:
                figs[f"active_{m.speed:g}"] = hp.make_active_figure(m, self.name)
            if self.grid.bode:
                figs["bode"] = hp.make_bode_figure(self.grid.bode, self.grid.freqs)
        return figs


def ggv(
    car: Car | str | Path,
    speeds: Sequence[float] | float | None = None,
    *,
    friction: float = 1.0,
    grid: float | None = None,
    progress: Callable[[int], None] | None = None,
    check: bool = True,
) -> GGResult:
    """The GG-V envelopes of ``car`` (thesis Ch. 5), and with ``grid`` the handling maps.

    Parameters
    ----------
    car : Car or path
        The car (a path is loaded with :meth:`Car.load`).
    speeds : sequence of float, optional
        Envelope speeds [m/s], strictly increasing, 1-150 (default: the car's ``gg.speeds``;
        with ``grid``: its ``handling.speeds`` if set).
    friction : float
        Road friction scale (thesis Sec 7.3.1), 0.05-2.
    grid : float, optional
        Also solve the feasibility grid with this step [m/s^2] (0.02-5) inside each envelope
        and map N_diff, stability, agility and understeer (Ch. 6).
    progress : callable, optional
        ``progress(n)`` after each solved point (tqdm's ``update``).
    check : bool
        Raise :class:`SolverError` (carrying the result) when a point did not converge.

    Raises
    ------
    ConfigError, InputError
        Bad car file or options (the CLI's one-line messages).
    SolverError
        ``check`` and an envelope point did not converge; ``.result`` is the GGResult.
    """
    car = as_car(car)
    cfg = car.config
    step = None if grid is None else check_grid_step(grid)
    fr = _check_friction(friction)
    if speeds is not None:
        sp = check_speeds(speeds)
    elif step is not None:
        sp = list(handling_settings(cfg).speeds or cfg.gg.speeds)
    else:
        sp = [float(v) for v in cfg.gg.speeds]
    gg_solver(cfg)  # built (or found) before the clock starts
    t0 = time.perf_counter()
    env = ggv_map(cfg, friction=fr, speeds=sp, progress=progress)
    env.meta["wall_time"] = time.perf_counter() - t0
    hgrid = None if step is None else _solve_grid(cfg, env, sp, step, fr, progress)
    res = GGResult(car=car, envelopes=env, grid=hgrid)
    if check and not res.converged:
        raise SolverError(res.failure_message(), result=res)
    return res
