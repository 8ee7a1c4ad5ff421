"""PNG figures of results (matplotlib, Agg backend; no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

_STYLES = ["-", "--", ":", "-."]

#: How every PNG of lsd-ocp is saved (``Figure.savefig`` keywords).
SAVEFIG = {"dpi": 120, "bbox_inches": "tight"}


def _save(fig, path: Path) -> Path:
    from lsd_ocp.results import save_figure  # atomic; staged with the run's other files

    return save_figure(fig, path, **SAVEFIG)


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as a PNG the way lsd-ocp writes every figure (:data:`SAVEFIG`; atomic,
    staged with a run's other files) and close it."""
    return _save(fig, Path(path))


def make_gg_envelopes_figure(results: list):
    """GG-V envelopes (thesis Ch. 5): one panel per speed, the cars overlaid (mirrored to
    ay < 0), unconverged points marked.  ``results`` are :class:`lsd_ocp.qss.gg.GGResult`.

    The panels share their axes (same scale at every speed); the a_x label is on the left
    column only and the a_y label under the lowest panel of each column, and the constrained
    layout keeps labels and tick labels clear of the neighbouring panels."""
    speeds = sorted({float(s) for r in results for s in r.speeds})
    n = len(speeds)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")
    for k, U in enumerate(speeds):
        ax = axes[k // cols][k % cols]
        for i, res in enumerate(results):
            env = next((e for e in res.envelopes if abs(e.speed - U) < 1e-9), None)
            if env is None:
                continue
            ok = env.converged
            ay, axx = env.ay[ok], env.ax[ok]
            (line,) = ax.plot(ay, axx, _STYLES[i % 4], label=res.name)
            ax.plot(-ay, axx, _STYLES[i % 4], color=line.get_color())
            if (~ok).any():
                ax.plot(
                    env.ay[~ok],
                    env.ax[~ok],
                    "x",
                    color="red",
                    label="unconverged" if i == 0 else None,
                )
        ax.set_title(f"U = {U:g} m/s")
        if k % cols == 0:
            ax.set_ylabel("longitudinal acceleration a_x [m/s²]")
        if k + cols >= n:  # no panel below: this column's a_y axis is labelled here
            ax.set_xlabel("lateral acceleration a_y [m/s²]")
            ax.tick_params(labelbottom=True)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].remove()
    fig.suptitle("GG-V envelopes")
    return fig


def gg_surface_grid(res) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The GG-V envelopes of ``res`` (:class:`lsd_ocp.qss.gg.GGResult`) as one surface
    (a_y, a_x, U): row j is the closed envelope at speed j, its boundary points (a_y >= 0,
    thesis Sec 5.2) followed by their mirror image (a_y < 0) in reverse order.  An unconverged
    point is filled in linearly from its converged neighbours along the envelope.  Returns
    ``(AY, AX, U)`` arrays of shape (speeds, 2 points) [m/s^2, m/s^2, m/s], or None when fewer
    than two speeds have two converged points each (no surface to draw)."""
    rows = []
    for env in sorted(res.envelopes, key=lambda e: e.speed):
        ok = np.asarray(env.converged, bool)
        if ok.sum() < 2:
            continue
        idx = np.arange(ok.size)
        ay = np.interp(idx, idx[ok], np.asarray(env.ay, float)[ok])
        axx = np.interp(idx, idx[ok], np.asarray(env.ax, float)[ok])
        rows.append((np.r_[ay, -ay[::-1]], np.r_[axx, axx[::-1]], env.speed))
    if len(rows) < 2 or len({r[0].size for r in rows}) != 1:
        return None
    AY = np.array([r[0] for r in rows])
    AX = np.array([r[1] for r in rows])
    UU = np.repeat(np.array([[r[2]] for r in rows], float), AY.shape[1], axis=1)
    return AY, AX, UU


def make_gg_surface_figure(results: list):
    """The GG-V surface (thesis Ch. 5): the envelopes of each car stacked over speed as one
    surface in (a_y, a_x, U) (:func:`gg_surface_grid`), the envelopes drawn on it; the first
    car coloured by speed, the others translucent.  ``results`` are
    :class:`lsd_ocp.qss.gg.GGResult`; None when none has two speeds to span."""
    grids = [(res, gg_surface_grid(res)) for res in results]
    grids = [(res, g) for res, g in grids if g is not None]
    if not grids:
        return None
    fig = plt.figure(figsize=(8, 6.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (res, (AY, AX, UU)) in enumerate(grids):
        colour = colours[i % len(colours)]
        if i == 0:
            ax.plot_surface(AY, AX, UU, cmap="viridis", alpha=0.75, linewidth=0,
                            antialiased=True)
        else:
            ax.plot_surface(AY, AX, UU, color=colour, alpha=0.35, linewidth=0)
        for j in range(AY.shape[0]):
            ax.plot(AY[j], AX[j], UU[j], "-", color="k" if i == 0 else colour, lw=0.8,
                    label=res.name if j == 0 else None)
    ax.set_xlabel("lateral a_y [m/s²]")
    ax.set_ylabel("longitudinal a_x [m/s²]")
    ax.set_zlabel("speed U [m/s]")
    ax.view_init(elev=22, azim=-60)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("GG-V surface")
    return fig


def make_gg_diff_figure(results: list):
    """Locking torque T_lock and differential yaw moment N_diff along each envelope (and the
    optimal clutch pressure of an active differential, Figs 5.22-5.23)."""
    active = [r for r in results if np.any(np.abs(_pressure(r)) > 0)]
    rows = 3 if active else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3.5 * rows), sharex=True)
    a1, a2 = axes[0], axes[1]
    for i, res in enumerate(results):
        for env in res.envelopes:
            ok = env.converged
            x = np.degrees(env.theta) if res.meta.get("form") == "polar" else env.ax
            lbl = f"{res.name}, {env.speed:g} m/s"
            a1.plot(x[ok], env.outputs["T_lock"][ok], _STYLES[i % 4], label=lbl)
            a2.plot(x[ok], env.outputs["N_diff"][ok], _STYLES[i % 4], label=lbl)
            if res in active:  # Figs 5.22-5.23: the optimal clutch pressure
                p = np.asarray(env.outputs["diff_u"]).reshape(len(ok), -1)[:, 0]
                axes[2].plot(x[ok], p[ok] / 1e5, _STYLES[i % 4], label=lbl)
    if active:
        axes[2].set_ylabel("clutch pressure [bar]")
        axes[2].grid(True, alpha=0.3)
    polar = all(r.meta.get("form") == "polar" for r in results)
    axes[-1].set_xlabel(
        "direction θ around the envelope [deg] (0 = traction, 180 = braking)"
        if polar
        else "a_x [m/s²]"
    )
    a1.set_ylabel("T_lock = |T_left − T_right| [N m]")
    a2.set_ylabel("N_diff [N m]")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    a1.legend(fontsize=7, ncol=2)
    fig.suptitle("Differential locking torque and yaw moment along the envelope")
    return fig


def _pressure(res) -> np.ndarray:
    return np.concatenate([np.asarray(e.outputs["diff_u"]).ravel() for e in res.envelopes])


def make_qss_speed_figure(lap, title: str = ""):
    """The QSS lap (thesis Sec 5.3): speed with the cornering limit, and the tangential and
    lateral accelerations, against the distance along the centreline.  ``lap`` has ``s``,
    ``U``, ``U_limit``, ``ax``, ``ay`` and ``lap_time`` (:class:`lsd_ocp.qss.lap.QSSLap` or the
    API's QSS lap, whose ``line`` names the line driven)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    a1.plot(lap.s, lap.U, label="U")
    a1.plot(lap.s, np.minimum(lap.U_limit, lap.U.max() * 1.2), ":", lw=0.8, label="cornering limit")
    a1.set_ylabel("speed [m/s]")
    a1.legend(fontsize=8)
    a2.plot(lap.s, lap.ax, label="a_x")
    a2.plot(lap.s, lap.ay, label="a_y")
    a2.set_ylabel("acceleration [m/s²]")
    a2.set_xlabel("distance along the centreline s [m]")
    a2.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    fig.suptitle(f"{title} QSS lap{_on_line(lap)}: {lap.lap_time:.3f} s")
    return fig


def line_label(line: str) -> str:
    """Words for the line a QSS lap drives: ``the centreline``, ``the min-curvature line``."""
    return "the centreline" if line == "centreline" else f"the {line.replace('_', '-')} line"


def _on_line(lap) -> str:
    line = getattr(lap, "line", None)
    return f" on {line_label(line)}" if line else ""


def make_qss_map_figure(lap, track, title: str = ""):
    """The track map (edges and centreline, ``track``: the :class:`lsd_ocp.track.Track`
    geometry the lap was driven on) with the line driven coloured by the QSS lap's speed (the
    lap's ``x``, ``y`` when it has them, else the centreline at its ``s``)."""
    fig, ax = plt.subplots(figsize=(7, 7))
    xl, yl, xr, yr = track.edges()
    for ex, ey in ((xl, yl), (xr, yr)):
        ax.plot(ex, ey, "-", color="0.55", lw=0.6)
    ax.plot(track.x, track.y, "--", color="0.7", lw=0.5)
    if getattr(lap, "x", None) is not None and getattr(lap, "y", None) is not None:
        x, y = np.asarray(lap.x), np.asarray(lap.y)
    else:
        x = np.interp(lap.s, track.s, track.x)
        y = np.interp(lap.s, track.s, track.y)
    sc = ax.scatter(x, y, c=lap.U, s=3, cmap="viridis", zorder=3)
    fig.colorbar(sc, ax=ax, label="speed [m/s]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    on = _on_line(lap).removeprefix(" on")
    ax.set_title(f"{title} speed along{on or ' the line'}")
    return fig
