"""Figure of a passive fit: the (T_in, T_lock) cloud and the fitted curves (Figs 5.24, 7.13,
7.15).  The figure is made, not written: :meth:`lsd_ocp.api.fit.Fit.plot` returns it and
:meth:`~lsd_ocp.api.fit.Fit.save_plots` writes it (``<stem>.png``)."""

from __future__ import annotations

from typing import Any

import numpy as np

import lsd_ocp.plots  # noqa: F401  (selects the Agg backend, as every lsd-ocp plot)

__all__ = ["make_fit_figure"]


def make_fit_figure(cloud: Any, curves: dict[str, tuple[np.ndarray, np.ndarray]],
                    title: str = "") -> Any:
    """Cloud coloured by speed bin, locked points hollow, and one fitted curve per label.

    Parameters
    ----------
    cloud : Cloud
        From :func:`lsd_ocp.fit.extract.extract_cloud` (or ``cloud_from_result_file``).
    curves : dict
        label -> (T_in grid [Nm], fitted T_lock [Nm]); the first is drawn solid and black.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Nothing is written; save it with :data:`lsd_ocp.plots.SAVEFIG`.
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    locked = cloud.locked
    for b, sp in enumerate(cloud.bin_speeds):
        m = cloud.bin == b
        c = colours[b % len(colours)]
        lab = f"{sp:.0f} m/s" if cloud.kind == "gg" else "optimal LSD"
        ax.scatter(cloud.T_in[m & ~locked], cloud.T_lock[m & ~locked], s=14, color=c,
                   label=f"{lab} (slipping)")
        if (m & locked).any():
            ax.scatter(cloud.T_in[m & locked], cloud.T_lock[m & locked], s=14,
                       facecolors="none", edgecolors=c, label=f"{lab} (locked)")
    for k, (label, (x, yv)) in enumerate(curves.items()):
        ax.plot(x, yv, color="k" if k == 0 else colours[(k - 1) % len(colours)],
                lw=2.0 if k == 0 else 1.2, ls="-" if k == 0 else "--", label=label)
    ax.axvline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("differential input torque T_in [Nm] (coast < 0 < drive)")
    ax.set_ylabel("locking torque |T_L - T_R| [Nm] (full; thesis plots half)")
    ax.set_title(title or "passive plate LSD fit")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return fig
