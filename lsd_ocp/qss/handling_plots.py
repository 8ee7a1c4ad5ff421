"""Figures of the handling maps: contours like thesis Figs 6.2-6.23 and Bode plots (figure
makers: nothing here writes a file; :meth:`lsd_ocp.api.gg.GGResult.save_plots` does)."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import TwoSlopeNorm

from lsd_ocp.plots import plt

#: (map name, colour-bar label, factor applied before plotting)
PANELS = (
    ("N_diff", "differential yaw moment N_diff [N m] (> 0 oversteer)", 1.0),
    ("eig_max", "dominant eigenvalue Re(λ) [1/s]", 1.0),
    ("yaw_bandwidth_norm", "normalised yaw-rate bandwidth [-]", 1.0),
    ("understeer_angle", "understeer angle [deg] (> 0 understeer)", 180.0 / np.pi),
)


def _edge(ax, maps) -> None:
    g = maps.grid
    if g.edge_ay.size:
        ax.plot(g.edge_ay, g.edge_ax, "k-", lw=1.5, label="envelope edge")


def _contour(ax, maps, name: str, label: str, factor: float, fig) -> None:
    g = maps.grid
    Z = maps.maps[name] * factor
    AY, AX = np.meshgrid(g.ay, g.ax)
    ok = np.isfinite(Z)
    if ok.sum() >= 4 and np.nanmax(Z) > np.nanmin(Z):
        lo, hi = float(np.nanmin(Z)), float(np.nanmax(Z))
        diverging = name in ("N_diff", "eig_max", "understeer_angle") and lo < 0 < hi
        norm = TwoSlopeNorm(0.0, lo, hi) if diverging else None
        cs = ax.contourf(AY, AX, np.ma.masked_invalid(Z), levels=14,
                         cmap="RdBu_r" if diverging else "viridis", norm=norm)
        ax.contour(AY, AX, np.ma.masked_invalid(Z), levels=[0.0] if diverging else [],
                   colors="k", linewidths=0.8, linestyles="--")
        fig.colorbar(cs, ax=ax, label=label.split(" (")[0])
    elif ok.any():
        sc = ax.scatter(AY[ok], AX[ok], c=Z[ok], s=12)
        fig.colorbar(sc, ax=ax, label=label.split(" (")[0])
    _edge(ax, maps)
    ax.set_xlabel("lateral acceleration a_y [m/s²]")
    ax.set_ylabel("longitudinal acceleration a_x [m/s²]")
    ax.set_title(f"{label} at {g.speed:g} m/s", fontsize=9)
    ax.grid(True, alpha=0.3)


def make_handling_figure(maps, title: str = ""):
    """Four contour panels (N_diff, Re(λ), normalised bandwidth, understeer angle) at one
    speed, with the envelope edge (Figs 6.2-6.13)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 10), constrained_layout=True)
    for axp, (name, label, factor) in zip(axes.ravel(), PANELS, strict=True):
        _contour(axp, maps, name, label, factor, fig)
    fig.suptitle(f"{title} handling maps at {maps.speed:g} m/s (grid {maps.grid.step:g} m/s²)")
    return fig


def make_active_figure(maps, title: str = ""):
    """Pressure and yaw-moment contours of the handling-optimal active LSD (Figs 6.20-6.23)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    p_bar = {**maps.maps, "p_bar": maps.maps["diff_u"] / 1e5}
    tmp = type(maps)(grid=maps.grid, maps=p_bar, bandwidth_ref=maps.bandwidth_ref)
    _contour(axes[0], tmp, "p_bar", "clutch pressure [bar]", 1.0, fig)
    _contour(axes[1], tmp, "N_diff", "differential yaw moment N_diff [N m]", 1.0, fig)
    fig.suptitle(f"{title} handling-optimal active LSD at {maps.speed:g} m/s")
    return fig


def make_bode_figure(points: list[dict], freqs: np.ndarray):
    """Steer -> yaw-rate amplitude and phase at chosen points (Figs 6.14-6.15).

    Each point dict holds ``label``, ``A``, ``B`` (linear system).  The amplitude panel marks
    the 1/sqrt(2) rad/s/rad level whose crossing defines the bandwidth (Sec 6.3.3)."""
    from lsd_ocp.qss.linear import BANDWIDTH_LEVEL, freq_response

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for pt in points:
        A, B = np.asarray(pt["A"])[None], np.asarray(pt["B"])[None]
        c = np.zeros(A.shape[1])
        c[1] = 1.0
        H = freq_response(A, B[:, :, 0], c, freqs)[0]
        a1.semilogx(freqs, np.abs(H), label=pt["label"])
        a2.semilogx(freqs, np.degrees(np.unwrap(np.angle(H))), label=pt["label"])
    a1.axhline(BANDWIDTH_LEVEL, color="k", ls=":", lw=1, label="1/√2 (bandwidth level)")
    a1.set_ylabel("|r/δ| [1/s]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle("Steer → yaw-rate frequency response")
    return fig
