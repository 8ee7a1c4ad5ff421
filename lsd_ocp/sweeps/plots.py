"""PNG figures of a sweep, in the forms of thesis Figs 5.6-5.8, 5.11-5.15, 5.17 and 5.20.

* one parameter: the objective against it, the optimum marked (Figs 5.8, 5.13-5.15, 5.17);
* two parameters: one curve per value of the second against the first and vice versa
  (Figs 5.6/5.7, 5.11/5.12, 5.20), and a heatmap of the objective (optimum marked);
* more: one curve per parameter through the optimum (the others held at their optimal values);
* ``gg_area`` sweeps add the area against speed, one line per point (up to 12).

Non-numeric values (for example differential files) are placed at equal spacing, labelled.

Each ``make_*_figure`` returns a matplotlib figure and writes nothing; they take the sweep's
grid (:class:`lsd_ocp.sweeps.store.SweepGrid`) and its records in grid order (None where a
point has not run).  :func:`make_sweep_figures` gives all of them by the suffix of their PNG
(``vs_<parameter>``, ``heatmap``, ``gg_area``), which the API's ``SweepResult.plot`` returns.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lsd_ocp.plots import plt
from lsd_ocp.sweeps.store import SweepGrid, best_point

__all__ = ["make_curves_figure", "make_gg_area_figure", "make_heatmap_figure",
           "make_sweep_figures"]


def _axis(sweep: SweepGrid, kp: str) -> tuple[np.ndarray, list[str], bool]:
    vals = sweep.values[kp]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)
    x = np.array(vals, dtype=float) if numeric else np.arange(len(vals), dtype=float)
    return x, sweep.labels[kp], numeric


def _grid(sweep: SweepGrid, records: list) -> np.ndarray:
    """The objective on the sweep's grid (NaN where not finished)."""
    z = np.full(len(records), np.nan)
    for i, r in enumerate(records):
        if r is not None and r.ok and math.isfinite(r.objective):
            z[i] = r.objective
    return z.reshape(sweep.shape)


def _ylabel(sweep: SweepGrid) -> str:
    name, units, _ = sweep.objective
    return f"{name.replace('_', ' ')} [{units}]"


def make_curves_figure(sweep: SweepGrid, records: list, *, x_param: int = 0,
                       best: dict | None = None) -> Any:
    """The objective against parameter ``x_param``, one curve per value of the other (2-D), or
    through the optimum (>2-D)."""
    names = sweep.parameters
    kx = names[x_param]
    x, xl, numeric = _axis(sweep, kx)
    z = _grid(sweep, records)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    if len(names) == 1:
        ax.plot(x, z, "o-", label=sweep.name)
    elif len(names) == 2:
        other = 1 - x_param
        zz = z if x_param == 0 else z.T
        for j, lab in enumerate(sweep.labels[names[other]]):
            ax.plot(x, zz[:, j], "o-", ms=3, label=f"{names[other].split('.')[-1]} = {lab}")
    else:
        idx = list(np.unravel_index(int(best["index"]), sweep.shape)) if best else [0] * len(
            names)
        sl = tuple(slice(None) if k == x_param else idx[k] for k in range(len(names)))
        ax.plot(x, z[sl], "o-", label="others at the optimum")
    if best is not None and best["values"].get(kx) in sweep.values[kx]:
        bx = x[sweep.values[kx].index(best["values"][kx])]
        ax.plot([bx], [best["objective"]], "*", color="red", ms=12, label="optimum")
    if not numeric:
        ax.set_xticks(x, xl, rotation=30, ha="right")
    ax.set_xlabel(kx)
    ax.set_ylabel(_ylabel(sweep))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(ax.lines) > 6 else 1)
    ax.set_title(sweep.name)
    return fig


def make_heatmap_figure(sweep: SweepGrid, records: list, *, best: dict | None = None) -> Any:
    """The objective over the first two parameters (others at the optimum)."""
    names = sweep.parameters
    z = _grid(sweep, records)
    if z.ndim > 2:
        idx = list(np.unravel_index(int(best["index"]), sweep.shape)) if best else [0] * z.ndim
        z = z[(slice(None), slice(None), *idx[2:])]
    x, xl, xnum = _axis(sweep, names[0])
    y, yl, _ = _axis(sweep, names[1])
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    mesh = ax.pcolormesh(np.arange(len(x)), np.arange(len(y)), z.T, shading="nearest",
                         cmap="viridis" if sweep.objective[2] == "max" else "viridis_r")
    fig.colorbar(mesh, ax=ax, label=_ylabel(sweep))
    ax.set_xticks(np.arange(len(x)), xl, rotation=30 if not xnum else 0)
    ax.set_yticks(np.arange(len(y)), yl)
    finite = z[np.isfinite(z)]
    if finite.size and z.size <= 400:
        lo, hi = float(finite.min()), float(finite.max())
        for i in range(z.shape[0]):
            for j in range(z.shape[1]):
                if np.isfinite(z[i, j]):
                    light = (z[i, j] - lo) / (hi - lo + 1e-300) > 0.5
                    ax.text(i, j, f"{z[i, j]:.2f}", ha="center", va="center", fontsize=6,
                            color="black" if light else "white")
    if best is not None:
        bi = sweep.values[names[0]].index(best["values"][names[0]])
        bj = sweep.values[names[1]].index(best["values"][names[1]])
        ax.plot([bi], [bj], "s", mfc="none", mec="red", mew=2, ms=22, label="optimum")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(f"{sweep.name}: {sweep.objective[0].replace('_', ' ')}")
    return fig


def make_gg_area_figure(sweep: SweepGrid, records: list) -> Any:
    """GG area against speed, one line per finished point (the first 12)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    shown = 0
    for p, r in zip(sweep.points, records, strict=True):
        if r is None or not r.ok or not r.speeds or shown >= 12:
            continue
        lab = ", ".join(f"{k.split('.')[-1]}={sweep.labels[k][sweep.values[k].index(v)]}"
                        for k, v in p.values.items())
        ax.plot(r.speeds, r.gg_area, "o-", ms=3, label=lab)
        shown += 1
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("GG envelope area [(m/s²)²]")
    ax.grid(True, alpha=0.3)
    if shown:
        ax.legend(fontsize=7)
    ax.set_title(f"{sweep.name}: GG area per speed")
    return fig


def make_sweep_figures(sweep: SweepGrid, records: list) -> dict[str, Any]:
    """Every figure of a sweep by the suffix of its PNG (``<stem>_<suffix>.png``): the
    objective against each parameter with more than one value (``vs_<last key>``), the
    heatmap of the first two (``heatmap``) and, for ``gg_area``, the area against speed
    (``gg_area``); none if no point finished."""
    if not any(r is not None and r.ok for r in records):
        return {}
    best = best_point(sweep, records)
    figs: dict[str, Any] = {}
    names = sweep.parameters
    for k, kp in enumerate(names):
        if len(sweep.values[kp]) > 1:
            short = kp.split(".")[-1]
            figs[f"vs_{short}"] = make_curves_figure(sweep, records, x_param=k, best=best)
    if len(names) >= 2 and all(len(sweep.values[k]) > 1 for k in names[:2]):
        figs["heatmap"] = make_heatmap_figure(sweep, records, best=best)
    if sweep.metric == "gg_area":
        figs["gg_area"] = make_gg_area_figure(sweep, records)
    return figs
