"""Figures of transient runs (thesis Figs 7.2-7.6, 7.11): map, traces, wear energy.

Each maker takes one or more :class:`~lsd_ocp.ocp.result.TransientResult` (overlaid, labelled
by their ``mode``) and returns a matplotlib figure; nothing is written here (the study API's
:meth:`lsd_ocp.api.Lap.save_plots` writes them as PNGs).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lsd_ocp.plots import plt

__all__ = ["make_map_figure", "make_mesh_figure", "make_traces_figure", "make_wear_figure"]


def _edges(track: Any) -> tuple:
    s = np.asarray(track.s)
    xl, yl = track.to_xy(s, -track.width_left_at(s))
    xr, yr = track.to_xy(s, track.width_right_at(s))
    return xl, yl, xr, yr


def make_map_figure(results: list, track: Any, title: str = "") -> Any:
    """Racing lines on the track (:class:`lsd_ocp.track.Track`): the first result coloured by
    speed (left) and by locked/slipping (right, Fig 7.2), the others dashed."""
    from matplotlib.collections import LineCollection

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 6))
    xl, yl, xr, yr = _edges(track)
    for ax in (a1, a2):
        ax.plot(xl, yl, "k-", lw=0.8)
        ax.plot(xr, yr, "k-", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    res = results[0]
    x, y = res["x"], res["y"]
    pts = np.stack([x, y], axis=1)[:, None, :]
    segs = np.concatenate([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(segs, cmap="viridis", linewidths=2.5)
    lc.set_array(0.5 * (res["speed"][1:] + res["speed"][:-1]))
    a1.add_collection(lc)
    fig.colorbar(lc, ax=a1, shrink=0.7, label="speed [m/s]")
    a1.set_title(f"speed ({res.attrs.get('mode', '')})")
    lock = res["lock_state"].astype(bool)
    a2.plot(x, y, "-", color="0.7", lw=1)
    a2.plot(x[lock], y[lock], ".", color="tab:blue", ms=3, label="locked |dw| < 0.1 rad/s")
    a2.plot(x[~lock], y[~lock], ".", color="tab:red", ms=3, label="slipping")
    for other in results[1:]:
        a2.plot(other["x"], other["y"], "--", lw=1, label=other.attrs.get("mode", ""))
    a2.legend(fontsize=8)
    a2.set_title("differential state")
    fig.suptitle(title)
    return fig


def make_traces_figure(results: list, title: str = "") -> Any:
    """Speed, steer, wheel torque, T_lock and wheel-speed difference against s (Figs 7.4-7.5)."""
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    for res in results:
        lbl = res.attrs.get("mode", "")
        s = res["s"]
        axes[0].plot(s, res["speed"], label=lbl)
        axes[1].plot(s, np.degrees(res["delta"]), label=lbl)
        axes[2].plot(s, res["gamma_t"], label=lbl)
        axes[3].plot(s, res["T_lock"], label=lbl)
        axes[4].plot(s, res["dw"], label=lbl)
    labels = ["speed [m/s]", "steer δ [deg]", "γ_t [N m]", "T_lock = (T3−T4)/2 [N m]",
              "ω3 − ω4 [rad/s]"]
    for ax, lab in zip(axes, labels, strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[4].axhspan(-0.1, 0.1, color="0.9", label="locked band")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("s [m]")
    fig.suptitle(title)
    return fig


def make_wear_figure(results: list, title: str = "") -> Any:
    """Cumulative driven-wheel wear energy (Eq 7.40) against s (Fig 7.3)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for res in results:
        ax.plot(res["s"], res["wear_energy"].sum(axis=0) / 1e3, label=res.attrs.get("mode", ""))
    ax.set_xlabel("s [m]")
    ax.set_ylabel("driven-wheel wear energy [kJ]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


def make_mesh_figure(results: list, title: str = "") -> Any:
    """Mesh density along the track: intervals per 100 m against s (the final mesh of each
    result, array ``mesh_edges``), with the estimated lap-time error per metre of each interval
    (``interval_error``, :mod:`lsd_ocp.ocp.mesh`) below."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for res in results:
        if "mesh_edges" not in res.arrays:
            continue
        lbl = res.attrs.get("mode", "")
        edges = res["mesh_edges"]
        h = np.diff(edges)
        a1.stairs(100.0 / h, edges, label=f"{lbl} ({h.size} intervals)")
        if "interval_error" in res.arrays:
            a2.stairs(np.maximum(res["interval_error"] / h, 1e-16), edges, label=lbl)
    a1.set_ylabel("intervals per 100 m")
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=8)
    a2.set_yscale("log")
    a2.set_ylabel("estimated lap-time error [s/m]")
    a2.set_xlabel("s [m]")
    a2.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig
