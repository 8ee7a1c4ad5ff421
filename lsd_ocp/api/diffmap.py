"""Locking-torque maps of a differential in the study API: :func:`diff_map` and its
:class:`DiffMapResult` (``lsd-ocp diff-map`` in memory).

The quasi-static differential (``dynamic=False``) over an input-torque x differential-speed
grid (thesis Figs 3.8 and 3.22) and the locking torque against the input-torque magnitude on
the drive and coast ramps at the rig's 40 rpm (Fig 3.2), with the plate regime boundaries
t_p1, t_p2 (:func:`lsd_ocp.diffmap.compute_diff_map`).  Torques are the full left/right
difference (``docs/differential.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, get_args

import numpy as np

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.result import Result, register
from lsd_ocp.config.differential import DiffConfig
from lsd_ocp.diffmap import SAVEFIG, DiffMap, compute_diff_map
from lsd_ocp.errors import InputError

__all__ = ["DiffMapResult", "diff_map", "load_diff"]

#: The differential config classes (the members of the ``DiffConfig`` union).
_DIFF_CLASSES = get_args(get_args(DiffConfig)[0])
#: The ``diff_map`` group attributes that are regime boundaries [Nm] (plate types).
_BOUNDARIES = ("t_p1_drive", "t_p2_drive", "t_p1_coast", "t_p2_coast")


@register
@dataclass(eq=False)
class DiffMapResult(Result):
    """The locking-torque maps of one differential.

    Attributes
    ----------
    name : str
        ``<car name> differential`` for a car, the file stem for a differential file.
    map : DiffMap
        The arrays (``T_in``, ``dw``, ``T_bias``, ``T_lock``, ``T_cap`` on the grid,
        ``T_in_curve``, ``T_lock_drive``, ``T_lock_coast``) and the regime boundaries.
    config : DiffConfig or None
        The differential mapped (None after :func:`lsd_ocp.load`).
    config_file, config_yaml : str
        The file it came from ("" in memory) and the resolved YAML stored in the result file.
    """

    kind: ClassVar[str] = "diff-map"
    savefig: ClassVar[dict[str, Any]] = SAVEFIG

    name: str
    map: DiffMap
    config: DiffConfig | None = None
    config_file: str = ""
    config_yaml: str = ""
    run_stats: dict[str, Any] = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        """True when every map value is finite (the maps are evaluated, not solved)."""
        m = self.map
        return bool(all(np.all(np.isfinite(a)) for a in (
            m.T_bias, m.T_cap, m.T_lock_drive, m.T_lock_coast)))

    @property
    def stats(self) -> dict[str, Any]:
        """``points`` evaluated (grid and curves) and, for a map of :func:`diff_map`,
        ``wall_time`` [s]."""
        m = self.map
        return {"points": int(m.T_bias.size + 2 * m.T_in_curve.size), **self.run_stats}

    @property
    def summary(self) -> list[str]:
        """The lines ``lsd-ocp diff-map`` prints: type, curve speed and boundaries."""
        out = [f"{self.name}: {self.map.kind} differential"]
        out += [f"  {k} = {v}" for k, v in self.map.attrs().items() if not isinstance(v, list)]
        return out

    def arrays(self) -> dict[str, results.Var]:
        """The grid axes, the maps on the grid and the ramp curves (group ``diff_map``)."""
        return {k: results.Var(a, u, tuple(d)) for k, (a, u, d) in self.map.arrays().items()}

    def to_result_file(self) -> results.ResultFile:
        """The ``diff-map`` result file (layout of ``docs/results.md``)."""
        return results.ResultFile(
            kind="diff-map",
            groups={"diff_map": self.arrays()},
            group_attrs={"diff_map": dict(self.map.attrs())},
            attrs={"config_yaml": self.config_yaml, "config_file": self.config_file,
                   "name": self.name},
        )

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> DiffMapResult:
        """The maps stored in a ``diff-map`` result file."""
        grp = rf.groups.get("diff_map")
        if grp is None:
            raise InputError(f"{path}: diff_map: expected the group 'diff_map' of a diff-map "
                             "result file")
        names = ("T_in", "dw", "T_bias", "T_lock", "T_cap", "T_in_curve", "T_lock_drive",
                 "T_lock_coast")
        missing = [n for n in names if n not in grp]
        if missing:
            raise InputError(f"{path}: diff_map.{missing[0]}: expected the dataset of a "
                             f"diff-map result file ({len(missing)} missing)")
        ga = rf.group_attrs.get("diff_map", {})
        pressure = ga.get("pressure")
        m = DiffMap(
            kind=str(ga.get("kind", "")),
            **{n: np.asarray(grp[n].data, dtype=float) for n in names},
            dw_curve=float(ga.get("dw_curve", np.nan)),
            boundaries={k: float(ga[k]) for k in _BOUNDARIES if k in ga},
            pressure=None if pressure in (None, "none") else float(pressure),
        )
        return cls(name=str(rf.attrs.get("name", "")), map=m,
                   config_file=str(rf.attrs.get("config_file", "")),
                   config_yaml=str(rf.attrs.get("config_yaml", "")))

    def plot(self, **options: Any) -> dict[str, Any]:
        """``{"": figure}``: the T_lock contour over (T_in, dw) and the drive/coast curves
        (:func:`lsd_ocp.diffmap.make_diff_map_figure`; the CLI's ``<stem>.png``)."""
        from lsd_ocp.diffmap import make_diff_map_figure

        return {"": make_diff_map_figure(self.map)}



def load_diff(path: str | Path) -> tuple[DiffConfig, str, Any]:
    """The differential config of a diff file or of a car file, its name (``<car name>
    differential``, or the file stem) and the file's resolved YAML tree; raises ConfigError."""
    from lsd_ocp.config.loader import load_data, validate

    path = Path(path)
    data, src = load_data(path)
    if isinstance(data, dict) and "differential" in data:
        from lsd_ocp.config.car import CarConfig

        car = validate(data, CarConfig, src)
        return car.differential, f"{car.name} differential", data
    return validate(data, DiffConfig, src), path.stem, data


def diff_map(diff: str | Path | DiffConfig | Car, *, T_in: Any = None,
             dw: Any = None) -> DiffMapResult:
    """The locking-torque maps of a differential (Figs 3.2, 3.8 and 3.22).

    Parameters
    ----------
    diff : str, Path, DiffConfig or Car
        A differential file, a car file (its ``differential:``), a validated
        :class:`~lsd_ocp.config.differential.DiffConfig` or a :class:`Car` (its differential).
    T_in : array_like, optional
        Input-torque axis [Nm] (default :data:`lsd_ocp.diffmap.DEFAULT_T_IN`, +-1500 Nm).
    dw : array_like, optional
        Differential-speed axis [rad/s] (default :data:`lsd_ocp.diffmap.DEFAULT_DW`,
        0-100 rpm).

    Returns
    -------
    DiffMapResult
        The maps; an active differential is mapped at its maximum pressure.

    Raises
    ------
    ConfigError
        The file does not validate (the one-line messages of ``lsd-ocp diff-map``).
    InputError
        ``diff`` is none of the above.
    """
    from lsd_ocp.config.loader import dump_resolved

    t0 = time.perf_counter()
    if isinstance(diff, Car):
        cfg, name, text = diff.config.differential, f"{diff.name} differential", diff.yaml_text
        where = str(diff.path) if diff.path is not None else ""
    elif isinstance(diff, _DIFF_CLASSES):
        cfg, name, where = diff, f"{diff.type}", ""
        text = dump_resolved(diff.model_dump(mode="json"))
    elif isinstance(diff, str | Path):
        cfg, name, data = load_diff(diff)
        text, where = dump_resolved(data), str(diff)
    else:
        raise InputError(f"diff_map: expected a differential or car file, a DiffConfig or a "
                         f"Car, got {type(diff).__name__}")
    m = compute_diff_map(cfg, T_in=T_in, dw=dw)
    return DiffMapResult(name=name, map=m, config=cfg, config_file=where, config_yaml=text,
                         run_stats={"wall_time": time.perf_counter() - t0})
