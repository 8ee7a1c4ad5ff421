"""Figs 5.6-5.7 style curves from a ``ramp_9x9`` sweep result (issue 20, docs/handling.md).

Usage::

    lsd-ocp sweep configs/sweeps/ramp_9x9.yaml --workers 1        # results/ramp_9x9_sweep.h5
    python scripts/plot_ramp_sweep.py results/ramp_9x9_sweep.h5 docs/img/vehicle_clutch \
        '{"open": 106.4108, "locked": 104.6318}'

Writes ``PREFIX_fig5_6_coast.png`` (lap time against the coast ramp angle, one curve per drive
angle), ``PREFIX_fig5_7_drive.png`` (the other way round) and ``PREFIX_table.txt`` (the 9x9
lap times, rows drive, columns coast).  The optional JSON draws reference lap times (open and
locked QSS laps of the same car and track) as dashed lines.
"""

from __future__ import annotations

import json
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

DRIVE = "differential.ramp_angle_drive_deg"
COAST = "differential.ramp_angle_coast_deg"


def lap_times(path: str) -> tuple[list[float], list[float], np.ndarray]:
    """The sweep's drive and coast angles and its lap times [s] (NaN where a point failed)."""
    with h5py.File(path, "r") as f:
        values = [json.loads(v) for v in f["points/values_json"][:]]
        objective = f["points/objective"][:]
        status = [s.decode() for s in f["points/status"][:]]
    drive = sorted({v[DRIVE] for v in values})
    coast = sorted({v[COAST] for v in values})
    table = np.full((len(drive), len(coast)), np.nan)
    for v, t, s in zip(values, objective, status, strict=True):
        if s == "done":
            table[drive.index(v[DRIVE]), coast.index(v[COAST])] = t
    return drive, coast, table


def plot(path: str, prefix: str, refs: dict[str, float]) -> None:
    drive, coast, table = lap_times(path)
    np.savetxt(f"{prefix}_table.txt", table, fmt="%.4f",
               header=f"rows drive {drive} deg, columns coast {coast} deg; QSS lap time [s]")
    cmap = plt.get_cmap("viridis")
    for kind, fig_no, x, curves, other in (("coast", "5.6", coast, table, drive),
                                           ("drive", "5.7", drive, table.T, coast)):
        fig, ax = plt.subplots(figsize=(5.2, 3.6), dpi=90)
        for k, angle in enumerate(other):
            label = f"{'drive' if kind == 'coast' else 'coast'} {angle:g}°"
            ax.plot(x, curves[k], "o-", ms=3, lw=1, color=cmap(k / max(len(other) - 1, 1)),
                    label=label)
        for name, t in refs.items():
            ax.axhline(t, ls="--", lw=0.8, color="k" if name == "locked" else "r")
            ax.text(x[-1], t, f" {name}", va="center", fontsize=7)
        ax.set_xlabel(f"{kind} ramp angle [deg]")
        ax.set_ylabel("QSS lap time [s]")
        ax.set_title(f"Fig {fig_no} style: {kind} ramp, vehicle clutch", fontsize=8)
        ax.legend(fontsize=6, ncol=3)
        ax.tick_params(labelsize=7)
        fig.tight_layout()
        fig.savefig(f"{prefix}_fig{fig_no.replace('.', '_')}_{kind}.png")
        plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    plot(sys.argv[1], sys.argv[2], json.loads(sys.argv[3]) if len(sys.argv) == 4 else {})
