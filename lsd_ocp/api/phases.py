"""The cornering-phase comparison of setups (thesis Sec 6.4.1, Tables 6.6-6.7): :func:`phases`
returns a :class:`Phases` result.

The phase points (braking, entry, apex, exit; the car's ``handling.phases``) are placed on
the envelope of the first setup, the reference, so every setup is compared at the same
accelerations; at each point the stability Re(lambda) (Eq 6.24), the normalised yaw-rate
bandwidth (Sec 6.3.3), the yaw moment N_diff (Eq 6.7) and the clutch state are evaluated.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from lsd_ocp import plots, results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import as_car, check_speeds, handling_settings
from lsd_ocp.api.result import Result, register
from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.qss.handling import PhaseRow, format_phase_table

__all__ = ["Phases", "phases", "phases_group"]

#: The per-phase metrics of a row: (PhaseRow attribute, dataset, units, description).
_METRICS = (
    ("ax", "ax", "m/s^2", ""),
    ("ay", "ay", "m/s^2", ""),
    ("eig_max", "eig_max", "1/s", ""),
    ("bandwidth_norm", "yaw_bandwidth_norm", "1",
     "1/sqrt(2) rad/s/rad crossing over its value at ax = ay = 0"),
    ("N_diff", "N_diff", "N m", ""),
    ("T_cap", "T_cap", "N m", "clutch capacity"),
    ("T_lock", "T_lock", "N m", "transmitted |T_left - T_right|"),
    ("dw", "dw", "rad/s", "driven-axle wheel-speed difference left - right"),
)


def phases_group(rows: list[PhaseRow]) -> dict[str, results.Var]:
    """The HDF5 group ``phases`` of a four-phase comparison (one row per setup and speed).

    Per (row, phase): ``ax``, ``ay`` [m/s^2], ``eig_max`` [1/s], ``yaw_bandwidth_norm`` [-],
    ``N_diff`` [N m] and the clutch state ``T_cap``, ``T_lock`` [N m] and ``dw`` [rad/s].
    """
    V = results.Var
    rp = ("row", "phase")
    group = {
        "setup": V(np.array([r.setup for r in rows], dtype=object), "1", ("row",)),
        "speed": V(np.array([r.speed for r in rows]), "m/s", ("row",)),
        "phase": V(np.array(rows[0].names, dtype=object), "1", ("phase",)),
    }
    for attr, name, units, desc in _METRICS:
        group[name] = V(np.array([getattr(r, attr) for r in rows], dtype=float), units, rp, desc)
    return group


@register
@dataclass(eq=False)
class Phases(Result):
    """Tables 6.6-6.7: the setups compared at the cornering-phase points.

    Attributes
    ----------
    rows : list of PhaseRow
        One per setup and speed (:class:`lsd_ocp.qss.handling.PhaseRow`).
    setups : list of Car
        The cars compared (empty after :func:`lsd_ocp.load`: the file stores only their
        names and ``config_files``).
    config_files : str
        The files the setups came from (the result file's attribute).
    wall_time : float
        Wall time of the comparison [s].
    """

    kind = "phases"
    savefig: ClassVar[dict[str, Any]] = plots.SAVEFIG

    rows: list[PhaseRow]
    setups: list[Car] = field(default_factory=list)
    config_files: str = ""
    wall_time: float = 0.0

    @property
    def names(self) -> list[str]:
        """The setup names, in order."""
        return list(dict.fromkeys(r.setup for r in self.rows))

    @property
    def speeds(self) -> list[float]:
        """The speeds compared [m/s], in order."""
        return list(dict.fromkeys(float(r.speed) for r in self.rows))

    @property
    def n_failed(self) -> int:
        """Phase points whose trim or linearisation failed (NaN in the table)."""
        return int(sum((~np.isfinite(np.asarray(r.eig_max, float))).sum() for r in self.rows))

    @property
    def converged(self) -> bool:
        """True when every setup was solved at every phase point."""
        return self.n_failed == 0

    @property
    def stats(self) -> dict[str, Any]:
        """Rows, points, failed points and the wall time [s]."""
        return {"rows": len(self.rows), "points": int(sum(len(r.names) for r in self.rows)),
                "failed": self.n_failed, "wall_time": self.wall_time}

    @property
    def text(self) -> str:
        """The plain-text table in the layout of Tables 6.6-6.7 (what the CLI prints)."""
        return format_phase_table(self.rows)

    def arrays(self) -> dict[str, results.Var]:
        """The datasets of the group ``phases`` by name, with their units."""
        return phases_group(self.rows)

    def to_result_file(self) -> results.ResultFile:
        """The ``phases`` layout (docs/results.md)."""
        return results.ResultFile(kind="phases", groups={"phases": phases_group(self.rows)},
                                  attrs={"config_files": self.config_files})

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> Phases:
        """The comparison a ``phases`` file holds."""
        g = rf.groups.get("phases")
        need = ("setup", "speed", "phase", *(m[1] for m in _METRICS))
        if g is None or any(k not in g for k in need):
            raise InputError(f"{path}: phases: expected the group 'phases' with "
                             + ", ".join(need))
        names = [str(n) for n in g["phase"].data]
        rows = []
        for i, setup in enumerate(g["setup"].data):
            vals = {attr: [float(v) for v in np.asarray(g[name].data[i])]
                    for attr, name, _, _ in _METRICS}
            rows.append(PhaseRow(setup=str(setup), speed=float(g["speed"].data[i]),
                                 names=list(names), **vals))
        return cls(rows=rows, config_files=str(rf.attrs.get("config_files", "")))

    def plot(self, **_: Any) -> dict[str, Any]:
        """``"phases"``: grouped bars of Re(lambda), the normalised bandwidth and N_diff per
        phase point, one bar per setup, one column per speed.  Nothing is written."""
        import matplotlib.pyplot as plt

        panels = (("eig_max", "Re(λ) [1/s]", 1.0), ("bandwidth_norm", "f_norm [-]", 1.0),
                  ("N_diff", "N_diff [kN m]", 1e-3))
        speeds, setups = self.speeds, self.names
        fig, axes = plt.subplots(len(panels), len(speeds), squeeze=False,
                                 figsize=(max(5.0, 4.6 * len(speeds)), 3.0 * len(panels)))
        width = 0.8 / max(len(setups), 1)
        for c, U in enumerate(speeds):
            block = [r for r in self.rows if r.speed == U]
            x = np.arange(len(block[0].names))
            for k, (attr, label, factor) in enumerate(panels):
                ax = axes[k][c]
                for i, r in enumerate(block):
                    ax.bar(x + (i - (len(block) - 1) / 2) * width,
                           np.asarray(getattr(r, attr), float) * factor, width, label=r.setup)
                ax.axhline(0.0, color="k", lw=0.6)
                ax.set_xticks(x, block[0].names)
                ax.set_ylabel(label)
                ax.grid(True, axis="y", alpha=0.3)
                if k == 0:
                    ax.set_title(f"U = {U:g} m/s")
            axes[0][c].legend(fontsize=7)
        fig.suptitle("Setups at the cornering-phase points (Tables 6.6-6.7)")
        return {"phases": fig}


def phases(
    setups: Sequence[Car | str | Path],
    *,
    speeds: Sequence[float] | float | None = None,
    names: Sequence[str] | None = None,
    check: bool = True,
) -> Phases:
    """Compare ``setups`` at the cornering-phase points (thesis Tables 6.6-6.7).

    Parameters
    ----------
    setups : sequence of Car or path
        The cars; the first is the reference whose envelope places the phase points.
    speeds : sequence of float, optional
        Speeds [m/s] (default: the reference car's ``handling.phase_speeds``).
    names : sequence of str, optional
        The setups' names in the table (default: the cars' names, numbered when two agree).
    check : bool
        Raise :class:`SolverError` (carrying the result) when a phase point failed.

    Raises
    ------
    ConfigError, InputError
        Bad car files or options.
    SolverError
        ``check`` and a setup could not be solved at a phase point (NaN in the table).
    """
    from lsd_ocp.models.build import build_models
    from lsd_ocp.qss.grid import FeasibilitySolver
    from lsd_ocp.qss.handling import phase_points, phase_table
    from lsd_ocp.qss.pipeline import ggv_map

    cars = [as_car(c) for c in setups]
    if not cars:
        raise InputError("--phases: give at least one car config")
    if names is None:
        names = [c.name for c in cars]
        if len(set(names)) != len(names):
            names = [f"{n}_{i}" for i, n in enumerate(names)]
    elif len(names) != len(cars):
        raise InputError(f"names: expected one name per setup ({len(cars)}), got {len(names)}")
    sp = check_speeds(speeds) if speeds is not None else None
    t0 = time.perf_counter()
    ref = cars[0].config
    hs = handling_settings(ref)
    sp = sp or [float(v) for v in hs.phase_speeds]
    gmap = ggv_map(ref, speeds=sp).ggv_map()
    pts = {U: phase_points(gmap, U, hs.phases) for U in sp}
    rows = []
    for car, name in zip(cars, names, strict=True):
        cfg = car.config
        vm, tyre = build_models(cfg)
        fs = FeasibilitySolver(vm, tyre, max_sideslip=cfg.gg.max_sideslip,
                               min_inside_load=cfg.gg.min_inside_load)
        for U in sp:
            rows.append(phase_table(fs, str(name), U, pts[U], handling_settings(cfg)))
    files = ", ".join(str(c.path) for c in cars if c.path is not None)
    res = Phases(rows=rows, setups=cars, config_files=files,
                 wall_time=time.perf_counter() - t0)
    if check and not res.converged:
        raise SolverError(f"{res.n_failed} phase point(s) could not be solved; they are NaN "
                          "in the table", result=res)
    return res
