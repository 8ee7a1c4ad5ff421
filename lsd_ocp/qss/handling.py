"""Handling maps inside the GG envelope, the four-phase setup comparison and the
handling-optimal active LSD (thesis Sec 6.2-6.5).

* :func:`handling_maps`: at every feasible grid point, the differential yaw moment N_diff
  (Eq 6.7) and T_lock, the dominant eigenvalue (Eq 6.24), the steer -> yaw-rate bandwidth (the
  frequency where the gain falls through 1/sqrt(2) rad/s/rad, see
  :func:`~lsd_ocp.qss.linear.yaw_bandwidth`) and its value normalised by the one at
  ax = ay = 0 of the same speed (Sec 6.3.3), the understeer angle (Eq 6.32-6.33).
* :func:`phase_points` / :func:`phase_table`: the braking, entry, apex and exit points close to
  the envelope edge (Sec 6.4.1, Tables 6.6-6.7) and Re(lambda) and the normalised bandwidth
  there, with the clutch state (capacity, transmitted bias, dw) that decides whether two
  setups can differ at all: where both hold the axle locked their trims coincide.  A point
  that fails from a cold start is reached by continuation from ax = ay = 0.
* :func:`handling_optimal_active`: the active LSD of Sec 6.5 (Eq 6.34-6.39).  At each grid point
  the clutch pressure minimises ``J = Ws lambda_max - Wa f_norm``.  lambda_max and the
  bandwidth are not smooth functions of the NLP variables (a max over eigenvalues, a
  crossing frequency), so the single control is searched directly: the feasibility NLP is
  solved with the pressure fixed at ``pressure_levels`` values across its bounds, J is
  evaluated at each, and the best bracket is refined by golden-section search.  The pressure
  is the only free variable of the point (the rest of the trim follows from the equalities).
  A point without a bandwidth (the gain never reaches 1/sqrt(2) rad/s/rad, e.g. a saturated
  front axle at the lateral limit) counts as f_norm = 0 in J: no agility to gain there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lsd_ocp.qss.envelope import Branches, GGVMap
from lsd_ocp.qss.grid import FeasibilitySolver, GridResult
from lsd_ocp.qss.linear import (
    build_linearisation,
    dominant_eig,
    linearise_points,
    understeer_angle,
    yaw_bandwidth,
)

#: Units of the map quantities (HDF5 ``units`` attributes).
MAP_UNITS = {
    "N_diff": "N m",
    "T_lock": "N m",
    "eig_max": "1/s",
    "yaw_bandwidth": "Hz",
    "yaw_bandwidth_norm": "1",
    "understeer_angle": "rad",
    "yaw_gain": "1/s",
    "diff_u": "Pa",
    "objective": "1",
}
#: Golden-section iterations of the handling-optimal pressure search.
GOLDEN_STEPS = 12
#: Steps of the walk in from ax = ay = 0 when a phase point fails from a cold start.
CONTINUATION_STEPS = 4


@dataclass
class HandlingMaps:
    """Handling metrics on a feasibility grid (arrays ``[i_ax, j_ay]``, NaN where infeasible)."""

    grid: GridResult
    maps: dict[str, np.ndarray]
    bandwidth_ref: float
    A: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    B: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    @property
    def speed(self) -> float:
        return self.grid.speed


def _metrics(A, B, U, delta, r, wheelbase, settings):
    eig, _ = dominant_eig(A)
    bw, h0 = yaw_bandwidth(
        A, B, f_min=settings.freq_min, f_max=settings.freq_max, n_freq=settings.freq_points
    )
    ua = understeer_angle(delta, r, U, wheelbase)
    return eig, bw, h0, ua


def handling_maps(fs: FeasibilitySolver, grid: GridResult, settings, lin=None) -> HandlingMaps:
    """Linearise every feasible point of ``grid`` (one mapped Function call) and evaluate the
    metrics.  ``settings`` is a :class:`~lsd_ocp.config.handling.HandlingSettings`."""
    lin = lin or build_linearisation(fs.vm)
    m = grid.feasible
    A, B = linearise_points(lin, grid.x[m], grid.u[m], grid.a_lt[m], grid.friction)
    o = grid.outputs
    eig, bw, h0, ua = _metrics(
        A, B, grid.speed, o["delta"][m], o["r"][m], fs.wheelbase, settings
    ) if m.any() else (np.zeros(0),) * 4
    shape = m.shape
    maps: dict[str, np.ndarray] = {}
    for name, vals in (("eig_max", eig), ("yaw_bandwidth", bw), ("yaw_gain", h0),
                       ("understeer_angle", ua)):
        arr = np.full(shape, np.nan)
        arr[m] = vals
        maps[name] = arr
    for name in ("N_diff", "T_lock", "diff_u"):
        maps[name] = np.where(m, o[name], np.nan) if name in o else np.full(shape, np.nan)
    ref = _reference_bandwidth(grid, maps["yaw_bandwidth"])
    maps["yaw_bandwidth_norm"] = maps["yaw_bandwidth"] / ref
    return HandlingMaps(grid=grid, maps=maps, bandwidth_ref=ref, A=A, B=B)


def _reference_bandwidth(grid: GridResult, bw: np.ndarray) -> float:
    """Bandwidth at ax = ay = 0 (the normalisation of Sec 6.3.3), NaN if that point failed."""
    i = int(np.argmin(np.abs(grid.ax)))
    if abs(grid.ax[i]) > 1e-9 or not grid.feasible[i, 0]:
        return float("nan")
    return float(bw[i, 0])


# ------------------------------------------------------------------------------------------
# Four-phase comparison (Sec 6.4, Tables 6.6-6.7)
# ------------------------------------------------------------------------------------------
def edge_branches(ggv: GGVMap, U: float) -> Branches:
    """The envelope edge at speed ``U`` (nearest map speed) as traction/braking branches."""
    j = int(np.argmin(np.abs(ggv.speeds - U)))
    ok = np.asarray(ggv.converged[j], dtype=bool)
    return Branches.from_boundary(np.asarray(ggv.ax[j])[ok], np.asarray(ggv.ay[j])[ok])


def ay_edge(br: Branches, ax: float) -> float:
    """Lateral acceleration of the envelope edge at longitudinal acceleration ``ax``."""
    if ax >= br.ax_at_peak:
        ays, axs = br.ay_up, br.ax_up  # ax decreasing with ay along the traction branch
    else:
        ays, axs = br.ay_lo, br.ax_lo
    order = np.argsort(axs)
    return float(np.interp(ax, axs[order], ays[order]))


def phase_points(ggv: GGVMap, U: float, phases) -> list[tuple[str, float, float]]:
    """(name, ax, ay) of each phase point at speed ``U`` (see
    :class:`~lsd_ocp.config.handling.PhasePoint`)."""
    br = edge_branches(ggv, U)
    ax_hi = float(np.max(br.ax_up))
    ax_lo = float(np.min(br.ax_lo))
    out = []
    for ph in phases:
        if ph.ax is not None:
            ax = float(ph.ax)
        else:
            f = float(ph.ax_fraction)
            ax = f * (abs(ax_lo) if f < 0 else ax_hi)
        out.append((ph.name, ax, ph.ay_fraction * ay_edge(br, ax)))
    return out


def _solve_walking_in(fs: FeasibilitySolver, U: float, ax: float, ay: float, friction: float,
                      **bounds):
    """Solve a point; if the direct (cold) solve fails, continue from ``ax = ay = 0`` along the
    ray to the point in :data:`CONTINUATION_STEPS` steps, each warm-started from the last."""
    sol = fs.solve_point(U, ax, ay, friction, **bounds)
    if sol.success or (ax == 0.0 and ay == 0.0):
        return sol
    prev = None
    for k in np.arange(1, CONTINUATION_STEPS + 1) / CONTINUATION_STEPS:
        s = fs.solve_point(U, k * ax, k * ay, friction, starts=None if prev is None else [prev],
                           **bounds)
        if not s.success:
            return sol
        prev = s
    return prev


def point_metrics(fs: FeasibilitySolver, U: float, ax: float, ay: float, settings, friction=1.0,
                  lin=None, ref: float | None = None, **bounds) -> dict:
    """Solve one point and return its metrics (``ok`` False if the NLP failed).

    Besides the handling metrics the dict holds the clutch state: ``T_cap`` (capacity) and
    ``T_lock`` (transmitted ``|T_bias|``) [Nm], and the driven-axle speed difference ``dw``
    [rad/s] (locked when ``|dw| < 0.1 rad/s``, Sec 4.1.7).
    """
    lin = lin or build_linearisation(fs.vm)
    sol = _solve_walking_in(fs, U, ax, ay, friction, **bounds)
    if not sol.success:
        return {"ok": False, "ax": ax, "ay": ay, "eig_max": np.nan, "yaw_bandwidth": np.nan,
                "yaw_bandwidth_norm": np.nan, "N_diff": np.nan, "T_lock": np.nan,
                "T_cap": np.nan, "dw": np.nan, "solution": sol}
    o, x, u, a = fs.point_values(sol, U, ax, ay, friction)
    A, B = linearise_points(lin, x, u, a, friction)
    eig, bw, h0, ua = _metrics(A, B, U, o["delta"], o["r"], fs.wheelbase, settings)
    il, ir = fs.vm.driven
    return {
        "ok": True, "ax": ax, "ay": ay, "eig_max": float(eig[0]), "yaw_bandwidth": float(bw[0]),
        "yaw_bandwidth_norm": float(bw[0] / ref) if ref else np.nan, "yaw_gain": float(h0[0]),
        "understeer_angle": float(ua[0]), "N_diff": float(o["N_diff"][0]),
        "T_lock": float(o["T_lock"][0]), "T_cap": float(o["T_cap"][0]),
        "dw": float(o["omega"][il] - o["omega"][ir]), "diff_u": float(np.ravel(o["diff_u"])[0]),
        "A": A[0], "B": B[0], "x": x, "u": u, "a_lt": a, "solution": sol,
    }


def reference_bandwidth(fs: FeasibilitySolver, U: float, settings, friction=1.0, lin=None) -> float:
    """Bandwidth at ax = ay = 0 and speed ``U`` [Hz] (normalisation of Sec 6.3.3)."""
    r = point_metrics(fs, U, 0.0, 0.0, settings, friction, lin)
    return r["yaw_bandwidth"]


@dataclass
class PhaseRow:
    """Re(lambda) and normalised bandwidth of one setup at the phase points of one speed."""

    setup: str
    speed: float
    names: list[str]
    ax: list[float]
    ay: list[float]
    eig_max: list[float]
    bandwidth_norm: list[float]
    N_diff: list[float]
    #: Clutch state at each point: capacity, transmitted |T_bias| [Nm], driven-axle dw [rad/s].
    T_cap: list[float] = field(default_factory=list)
    T_lock: list[float] = field(default_factory=list)
    dw: list[float] = field(default_factory=list)


def phase_table(fs: FeasibilitySolver, setup: str, U: float,
                points: list[tuple[str, float, float]], settings, friction=1.0) -> PhaseRow:
    """Tables 6.6-6.7 for one setup at one speed (the points are shared by all setups)."""
    lin = build_linearisation(fs.vm)
    ref = reference_bandwidth(fs, U, settings, friction, lin)
    rows = [point_metrics(fs, U, ax, ay, settings, friction, lin, ref) for _, ax, ay in points]
    return PhaseRow(
        setup=setup, speed=U, names=[p[0] for p in points], ax=[p[1] for p in points],
        ay=[p[2] for p in points], eig_max=[r["eig_max"] for r in rows],
        bandwidth_norm=[r["yaw_bandwidth_norm"] for r in rows],
        N_diff=[r["N_diff"] for r in rows], T_cap=[r["T_cap"] for r in rows],
        T_lock=[r["T_lock"] for r in rows], dw=[r["dw"] for r in rows],
    )


def _line(label: str, vals, w: int = 14) -> str:
    return f"{label:<26}" + "".join(f"{v:>{w}.2f}" for v in vals)


def format_phase_table(rows: list[PhaseRow]) -> str:
    """Plain-text table in the layout of Tables 6.6-6.7 (one block per speed)."""
    out = []
    for U in sorted({r.speed for r in rows}):
        block = [r for r in rows if r.speed == U]
        names = block[0].names
        w = 14
        out.append(f"Eigenvalue and yaw-rate bandwidth setup comparison ({U:g} m/s)")
        out.append(" " * 26 + "".join(f"{n:>{w}}" for n in names))
        out.append(_line("Long accel point (m/s^2)", block[0].ax))
        out.append(_line("Lat accel point (m/s^2)", block[0].ay))
        for r in block:
            out.append(_line("Re(lambda) " + r.setup, r.eig_max))
        for r in block:
            out.append(_line("f_norm " + r.setup, r.bandwidth_norm))
        for r in block:  # clutch need over capacity: below 1 locked, 1 slipping
            if r.T_cap:
                with np.errstate(all="ignore"):
                    ratio = np.array(r.T_lock, float) / np.array(r.T_cap, float)
                out.append(_line("T_lock/T_cap " + r.setup, ratio))
        out.append("")
    return "\n".join(out)


# ------------------------------------------------------------------------------------------
# Handling-optimal active LSD (Sec 6.5)
# ------------------------------------------------------------------------------------------
def weights(ay: np.ndarray, ay_max: np.ndarray, w) -> tuple[np.ndarray, np.ndarray]:
    """(Ws, Wa) of Eq 6.38-6.39: ``Ws = (ay - ay_max)/ay_max + 1 = ay / ay_max`` mapped
    linearly onto ``[ws_min, ws_max]``; ``Wa = 1 - Ws``.  ``w`` is a
    :class:`~lsd_ocp.config.handling.Weights`."""
    ay, ay_max = np.asarray(ay, dtype=float), np.asarray(ay_max, dtype=float)
    if w.schedule == "constant":
        ws = np.full(np.broadcast(ay, ay_max).shape, w.ws_max)
    else:
        frac = np.clip((ay - ay_max) / np.where(ay_max > 0, ay_max, np.nan) + 1.0, 0.0, 1.0)
        ws = w.ws_min + (w.ws_max - w.ws_min) * np.nan_to_num(frac)
    return ws, 1.0 - ws


def handling_optimal_active(fs: FeasibilitySolver, grid: GridResult, settings,
                            progress=None, golden_steps: int = GOLDEN_STEPS) -> HandlingMaps:
    """The handling-optimal clutch pressure at every point of an active-LSD ``grid``.

    ``grid`` is a feasibility grid of the active car (pressure free; its solutions give the
    rows' ``ay_max`` of Eq 6.36: the largest feasible ay of each ax row).  ``golden_steps``
    golden-section iterations refine the best of the ``settings.pressure_levels`` levels.
    Returns maps with ``diff_u`` the optimal pressure [Pa], ``objective`` J and the metrics at
    that pressure.
    """
    if fs.n_extra != 1 or fs.problem.meta["locked_exact"]:
        raise ValueError("the handling-optimal LSD needs an active differential (one input)")
    lin = build_linearisation(fs.vm)
    k = 8  # index of the pressure in the decision vector (after delta, V, r, w1..4, u_tb)
    lb0, ub0 = fs.problem.lbz.copy(), fs.problem.ubz.copy()
    levels = np.linspace(lb0[k], ub0[k], settings.pressure_levels)
    shape = grid.feasible.shape
    names = ("eig_max", "yaw_bandwidth", "yaw_bandwidth_norm", "yaw_gain", "understeer_angle",
             "N_diff", "T_lock", "diff_u", "objective")
    maps = {n: np.full(shape, np.nan) for n in names}
    feas = np.zeros(shape, dtype=bool)
    ay_max = np.array([grid.ay[np.nonzero(r)[0][-1]] if r.any() else np.nan
                       for r in grid.feasible])
    ref = reference_bandwidth(fs, grid.speed, settings, grid.friction, lin)
    U, friction = grid.speed, grid.friction

    def evaluate(zp: float, start: np.ndarray, ws: float, wa: float):
        lb, ub = lb0.copy(), ub0.copy()
        lb[k] = ub[k] = zp
        r = _fixed(fs, U, ax, ay, friction, lin, ref, settings, lb, ub, start)
        if not r["ok"] or not np.isfinite(r["eig_max"]):
            return np.inf, r
        f = r["yaw_bandwidth_norm"] if np.isfinite(r["yaw_bandwidth_norm"]) else 0.0
        J = (ws * r["eig_max"] / settings.weights.stability_scale
             - wa * f / settings.weights.agility_scale)
        return J, r

    for i in range(shape[0]):
        for j in range(shape[1]):
            if not grid.feasible[i, j]:
                continue
            ax, ay = float(grid.ax[i]), float(grid.ay[j])
            ws, wa = weights(ay, ay_max[i], settings.weights)
            start = grid.z[i, j]
            results = [evaluate(lv, start, float(ws), float(wa)) for lv in levels]
            Js = np.array([r[0] for r in results])
            if not np.isfinite(Js).any():
                continue
            b = int(np.argmin(Js))
            lo, hi = levels[max(b - 1, 0)], levels[min(b + 1, len(levels) - 1)]
            best_J, best = results[b]
            g = (np.sqrt(5) - 1) / 2
            c, d = hi - g * (hi - lo), lo + g * (hi - lo)
            Jc, rc = evaluate(c, start, ws, wa)
            Jd, rd = evaluate(d, start, ws, wa)
            for _ in range(golden_steps):
                if Jc < Jd:
                    hi, d, Jd, rd = d, c, Jc, rc
                    c = hi - g * (hi - lo)
                    Jc, rc = evaluate(c, start, ws, wa)
                else:
                    lo, c, Jc, rc = c, d, Jd, rd
                    d = lo + g * (hi - lo)
                    Jd, rd = evaluate(d, start, ws, wa)
            for Jx, rx in ((Jc, rc), (Jd, rd)):
                if Jx < best_J:
                    best_J, best = Jx, rx
            feas[i, j] = True
            for n in names[:-2]:
                maps[n][i, j] = best[n]
            maps["diff_u"][i, j] = best["diff_u"]
            maps["objective"][i, j] = best_J
            if progress is not None:
                progress(1)
    g2 = GridResult(**{**grid.__dict__, "feasible": feas})
    return HandlingMaps(grid=g2, maps=maps, bandwidth_ref=ref)


def _fixed(fs, U, ax, ay, friction, lin, ref, settings, lb, ub, start: np.ndarray) -> dict:
    """Metrics of one point with the pressure fixed through the bounds ``lb = ub``."""
    sol = fs.solve_point(U, ax, ay, friction, [np.clip(start, lb, ub)], lbz=lb, ubz=ub)
    if not sol.success:
        return {"ok": False, "eig_max": np.nan}
    o, x, u, a = fs.point_values(sol, U, ax, ay, friction)
    A, B = linearise_points(lin, x, u, a, friction)
    eig, bw, h0, ua = _metrics(A, B, U, o["delta"], o["r"], fs.wheelbase, settings)
    return {
        "ok": True, "eig_max": float(eig[0]), "yaw_bandwidth": float(bw[0]),
        "yaw_bandwidth_norm": float(bw[0] / ref) if ref else np.nan, "yaw_gain": float(h0[0]),
        "understeer_angle": float(ua[0]), "N_diff": float(o["N_diff"][0]),
        "T_lock": float(o["T_lock"][0]), "diff_u": float(np.ravel(o["diff_u"])[0]),
    }
