"""Figures of a closed-loop simulation (thesis Fig 6.11): speed, accelerations, driver inputs
and the dominant eigenvalue of the linearised run against time.  Nothing here writes a file
(:meth:`lsd_ocp.api.sim.Simulation.save_plots` does)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lsd_ocp.plots import plt

__all__ = ["make_simulation_figure"]


def make_simulation_figure(sim: Any, title: str = "") -> Any:
    """Speed, accelerations, steer and the dominant eigenvalue of a closed-loop run.

    Parameters
    ----------
    sim : SimResult
        The run (:class:`lsd_ocp.sim.SimResult`); its ``eig_max`` over ``t_lin`` is Fig 6.11b,
        the QSS eigenvalues at ``t_check`` are the points of Table 6.4.
    title : str
        Prefix of the figure title (the manoeuvre name).

    Returns
    -------
    matplotlib.figure.Figure
        A pyplot figure (close it with ``plt.close``); nothing is written.
    """
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    t = sim.t
    axes[0].plot(t, sim.U, label="U")
    axes[0].plot(t, sim.U_target, ":", label="target")
    axes[0].set_ylabel("speed [m/s]")
    axes[1].plot(t, sim.ax, label="a_x")
    axes[1].plot(t, sim.ay, label="a_y")
    axes[1].set_ylabel("accel. [m/s²]")
    axes[2].plot(t, np.degrees(sim.delta), label="δ")
    axes[2].plot(t, sim.u_tb, label="u_tb")
    axes[2].set_ylabel("δ [deg], u_tb [-]")
    axes[3].plot(sim.t_lin, sim.eig_max, ".-", ms=3, label="Re(λ) linearised run")
    if getattr(sim, "eig_qss", None) is not None:
        axes[3].plot(sim.t_check, sim.eig_qss, "o", label="QSS grid points")
    axes[3].set_ylabel("Re(λ) [1/s]")
    axes[3].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"{title} closed-loop simulation")
    return fig
