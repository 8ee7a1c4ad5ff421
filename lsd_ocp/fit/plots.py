"""Plot of a passive fit: the (T_in, T_lock) cloud and the fitted curves (Figs 5.24, 7.13, 7.15)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp.plots import _save

__all__ = ["plot_fit"]


def plot_fit(cloud: Any, curves: dict[str, tuple[np.ndarray, np.ndarray]], path: str | Path,
             title: str = "") -> Path:
    """Cloud coloured by speed bin, locked points hollow, and one fitted curve per label.

    Parameters
    ----------
    cloud : Cloud
        From :func:`lsd_ocp.fit.extract.extract_cloud`.
    curves : dict
        label -> (T_in grid [Nm], fitted T_lock [Nm]).
    path : str or Path
        PNG to write.
    title : str
        Figure title.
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
    return _save(fig, Path(path))
