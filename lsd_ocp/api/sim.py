"""Closed-loop simulation in the study API: :func:`simulate` and its :class:`Simulation`.

A manoeuvre (``tracks/manoeuvres/*.yaml``, schema :class:`lsd_ocp.config.manoeuvre.Manoeuvre`)
names the car, the path, the target speed and the driver and integrator settings.
:func:`simulate` runs the 7-DOF model with the preview-steer / PI-speed driver along the path
(thesis Sec 4.1.11, Eq 4.47-4.50), linearises the run every ``sim.linearise_every`` seconds
(Fig 6.11b) and compares the run's eigenvalues with the QSS trims at ``sim.check_times``
(Table 6.4).  A ``speed: {kind: qss_lap}`` target is the QSS lap of the car on the path, from
the one GG-V map -> QSS lap pipeline (:mod:`lsd_ocp.qss.pipeline`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.result import Result, register
from lsd_ocp.config.manoeuvre import Manoeuvre
from lsd_ocp.errors import InputError, SolverError
from lsd_ocp.plots import SAVEFIG
from lsd_ocp.sim.simulate import SimResult

__all__ = ["MAX_SIM_STEPS", "Simulation", "check_manoeuvre", "load_manoeuvre", "simulate"]

#: Most driver steps of one run (``duration / sim.step``): the shipped skid pan is 2,100; each
#: step is one DAE integration, so this bounds a run to minutes, not days.
MAX_SIM_STEPS = 60_000

#: The Table 6.4 arrays (one value per check time).
_CHECK = ("t_check", "check_U", "check_ax", "check_ay", "eig_sim", "eig_qss")


def load_manoeuvre(path: str | Path) -> Manoeuvre:
    """Validate a manoeuvre file (ConfigError with ``file: key.path: message`` lines)."""
    from lsd_ocp.config.loader import load

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{path}: manoeuvre file not found")
    return load(p, Manoeuvre)


def _speed_target(man: Manoeuvre, track: Any) -> tuple[Callable[[float, float], float],
                                                        float, Any]:
    """``f(t, s)`` of the manoeuvre's target speed [m/s], the run length it implies [s] and
    the QSS lap behind it (None for a time profile).

    ``kind: qss_lap``: the QSS speed profile of the car on the path (thesis Sec 5.3) at the
    distance travelled, from :func:`lsd_ocp.qss.pipeline.ggv_map` and
    :func:`~lsd_ocp.qss.pipeline.lap_on_track` at the manoeuvre's road friction.
    """
    sp = man.speed
    if sp.kind == "time":
        tt, uu = np.asarray(sp.time), np.asarray(sp.speed)
        return (lambda t, s: float(np.interp(t, tt, uu))), float(tt[-1]), None
    from lsd_ocp.qss.pipeline import ggv_map, lap_on_track, map_speeds

    car = man.vehicle
    speeds = sp.map_speeds or map_speeds(car)
    ggv = ggv_map(car, friction=man.friction, speeds=speeds, points=sp.map_points)
    try:
        lap = lap_on_track(ggv, track.s, track.kappa, closed=track.closed,
                           start_speed=man.start_speed)
    except ValueError as exc:
        raise InputError(f"sim {man.name}: {exc}") from None
    L = float(track.length)

    def f(t: float, s_: float) -> float:
        sw = np.mod(s_, L) if track.closed else s_
        return float(np.interp(sw, lap.s, lap.U))

    return f, float(lap.lap_time), lap


def _key_where(path: str | Path, key: tuple[str, ...]) -> str:
    """``file:line`` of ``key`` in the config ``path`` (or of its deepest key that is there);
    for a manoeuvre built in memory (no file) its label."""
    from lsd_ocp.config.loader import _display, load_data

    if not Path(path).is_file():
        return str(path)
    _, src = load_data(path)
    f, line = src.locate(key)
    return f"{_display(f)}:{line}" if line else _display(f)


def _check_sim_steps(path: str | Path, man: Any, duration: float | None = None) -> None:
    """Refuse, before the run, more than :data:`MAX_SIM_STEPS` driver steps.

    The run lasts ``sim.duration``, else to the end of ``speed.time``, else the QSS lap time
    (``duration``, known once the lap is solved); the error names the key that sets it.
    """
    step = man.sim.step
    if man.sim.linearise_every < step * (1.0 - 1e-9):
        raise InputError(
            f"{_key_where(path, ('sim', 'linearise_every'))}: sim.linearise_every: "
            f"{man.sim.linearise_every:g} s is shorter than sim.step {step:g} s (the model is "
            "linearised at driver steps: at least one step apart)"
        )
    if man.sim.duration is not None:
        duration, key, why = man.sim.duration, ("sim", "duration"), ""
    elif man.speed.kind == "time" and man.speed.time:
        duration, key, why = float(man.speed.time[-1]), ("speed", "time"), " (no sim.duration)"
    elif duration is not None:
        key, why = ("sim", "duration"), f" (not set: the QSS lap time {duration:.1f} s)"
    else:
        return
    late = [t for t in man.sim.check_times if t > duration]
    if late:
        raise InputError(
            f"{_key_where(path, ('sim', 'check_times'))}: sim.check_times: {late[0]:g} s is "
            f"after the end of the run at {duration:g} s{why}"
        )
    n = duration / step
    if n <= MAX_SIM_STEPS:
        return
    raise InputError(
        f"{_key_where(path, key)}: {'.'.join(key)}: a run of {duration:g} s{why} at sim.step "
        f"{step:g} s is {n:,.0f} driver steps; at most {MAX_SIM_STEPS:,} (a larger sim.step "
        "or a shorter run)"
    )


def check_manoeuvre(path: str | Path, man: Any) -> Any:
    """What :func:`simulate` checks before its run, shared with ``check``: the run length
    (:func:`_check_sim_steps`) and the path's geometry, built as ``lap`` builds a track (its
    errors located at ``path.<key>`` of the manoeuvre file).  Returns the path's track."""
    from lsd_ocp.config.track_file import build_source_track

    _check_sim_steps(path, man)
    return build_source_track(path, man.path, man.name, prefix=("path",))


def check_table(res: SimResult) -> str:
    """The Table 6.4 comparison of a run (one line per check time; "" without check times):
    time, speed, accelerations, QSS and linearised-run eigenvalues and their difference [%]."""
    if not res.t_check.size:
        return ""
    lines = [f"{'t (s)':>8}{'U (m/s)':>10}{'ax':>8}{'ay':>8}{'lam QSS':>10}"
             f"{'lam sim':>10}{'diff %':>9}"]
    for k in range(res.t_check.size):
        lines.append(
            f"{res.t_check[k]:8.2f}{res.check_U[k]:10.2f}{res.check_ax[k]:8.2f}"
            f"{res.check_ay[k]:8.2f}{res.eig_qss[k]:10.3f}{res.eig_sim[k]:10.3f}"
            f"{res.difference_percent[k]:9.2f}"
        )
    return "\n".join(lines)


def _dims(name: str, arr: np.ndarray) -> tuple[str, ...]:
    """The HDF5 dimension names of a :class:`SimResult` array."""
    if name == "t":
        return ("t",)
    if name in ("t_lin", "eig_max"):
        return ("t_lin",)
    if name in _CHECK:
        return ("t_check",)
    return ("t", "wheel") if arr.ndim == 2 else ("t",)


@register
@dataclass(eq=False)
class Simulation(Result):
    """One closed-loop run (thesis Sec 4.1.11, Sec 6.3.2): :attr:`result` holds its time
    histories (SI; wheel arrays (N, 4) in the order FL, FR, RL, RR), the dominant eigenvalue
    of the linearised run (Fig 6.11b) and the Table 6.4 comparison (:attr:`table`).

    A run whose car left the path (offset > 20 m or U < 2 m/s) or whose DAE integrator
    failed is kept up to the stop and flagged: ``converged`` is False and :attr:`status`
    (``"left_path"``, ``"integrator_failed"`` or ``"non_finite"``) and :attr:`message` say
    why.  Its array attributes are also reachable directly (``sim.U`` is ``sim.result.U``).

    Attributes
    ----------
    name : str
        The manoeuvre's name.
    result : SimResult
        The arrays of the run.
    integrator, step : str, float
        The DAE integrator and the driver sample time [s].
    status, message : str
        ``"ok"`` and "" for a run to the end; else the reason and its one-line message.
    car : Car or None
        The car driven (None after :func:`lsd_ocp.load`).
    manoeuvre : Manoeuvre or None
        The validated manoeuvre (its ``vehicle`` is :attr:`car`; None after a load).
    config_file, config_yaml : str
        The manoeuvre file ("" when built in memory) and the text stored in the result file.
    """

    kind: ClassVar[str] = "sim"
    savefig: ClassVar[dict[str, Any]] = SAVEFIG

    name: str
    result: SimResult
    integrator: str = "idas"
    step: float = 0.01
    status: str = "ok"
    message: str = ""
    car: Car | None = None
    manoeuvre: Manoeuvre | None = None
    config_file: str = ""
    config_yaml: str = ""
    run_stats: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        if name != "result" and name in SimResult.UNITS:
            return getattr(self.result, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def converged(self) -> bool:
        """True when the run went to its end with finite states."""
        return self.status == "ok"

    @property
    def stats(self) -> dict[str, Any]:
        """``steps`` (driver steps integrated), ``duration`` [s] simulated, ``linearisations``,
        ``check_points``, ``status`` and, for a run of :func:`simulate`, ``wall_time`` [s]
        (and ``qss_lap_time`` [s] of a QSS-lap speed target)."""
        r = self.result
        return {"steps": max(int(r.t.size) - 1, 0),
                "duration": float(r.t[-1]) if r.t.size else 0.0,
                "linearisations": int(r.t_lin.size), "check_points": int(r.t_check.size),
                "status": self.status, **self.run_stats}

    @property
    def table(self) -> str:
        """The Table 6.4 comparison at the check times (what ``lsd-ocp sim`` prints)."""
        return check_table(self.result)

    def arrays(self) -> dict[str, results.Var]:
        """Every array of the run with its units and dimensions (the HDF5 group ``sim``)."""
        out = {}
        for name, unit in SimResult.UNITS.items():
            arr = np.asarray(getattr(self.result, name))
            out[name] = results.Var(arr, unit, _dims(name, arr))
        return out

    def to_result_file(self) -> results.ResultFile:
        """The ``sim`` result file (layout of ``docs/results.md``); a flagged run also stores
        ``converged = False``, ``status`` and ``message``."""
        attrs: dict[str, Any] = {"config_file": self.config_file, "name": self.name,
                                 "config_yaml": self.config_yaml}
        if not self.converged:
            attrs.update(converged=False, status=self.status, message=self.message)
        return results.ResultFile(
            kind="sim",
            groups={"sim": self.arrays()},
            group_attrs={
                "sim": {
                    "integrator": self.integrator,
                    "step": self.step,
                    "a_lt": "algebraic states of the DAE: a_lt = (ax, ay)(x, u, a_lt)",
                    "wheel_order": "FL, FR, RL, RR",
                }
            },
            attrs=attrs,
        )

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> Simulation:
        """The run stored in a ``sim`` result file."""
        grp = rf.groups.get("sim")
        if grp is None:
            raise InputError(f"{path}: sim: expected the group 'sim' of a sim result file")
        missing = [n for n in SimResult.UNITS if n not in grp]
        if missing:
            raise InputError(f"{path}: sim.{missing[0]}: expected the dataset of a sim result "
                             f"file ({len(missing)} missing)")
        status = str(rf.attrs.get("status", "ok"))
        message = str(rf.attrs.get("message", ""))
        res = SimResult(name=str(rf.attrs.get("name", "sim")),
                        **{n: np.asarray(grp[n].data) for n in SimResult.UNITS},
                        status=status, message=message)
        ga = rf.group_attrs.get("sim", {})
        return cls(name=res.name, result=res, integrator=str(ga.get("integrator", "idas")),
                   step=float(ga.get("step", np.nan)), status=status, message=message,
                   config_file=str(rf.attrs.get("config_file", "")),
                   config_yaml=str(rf.attrs.get("config_yaml", "")))

    def plot(self, **options: Any) -> dict[str, Any]:
        """``{"": figure}``: speed, accelerations, driver inputs and the dominant eigenvalue
        against time (:func:`lsd_ocp.sim.plots.make_simulation_figure`; the CLI's
        ``<stem>.png``).  ``title`` replaces the manoeuvre name in the title."""
        from lsd_ocp.sim.plots import make_simulation_figure

        return {"": make_simulation_figure(self.result, options.get("title", self.name))}



def _car_of_file(path: Path, man: Manoeuvre) -> Car:
    """The car a manoeuvre file names (its ``vehicle:``), with its file and lines."""
    from lsd_ocp.config.loader import Source, load_data

    data, src = load_data(path)
    vehicle = data.get("vehicle") if isinstance(data, dict) else None
    files = {k[1:]: f for k, f in src.files.items() if k[:1] == ("vehicle",)}
    files.setdefault((), src.locate(("vehicle",))[0])
    lines = {k[1:]: v for k, v in src.lines.items() if k[:1] == ("vehicle",)}
    return Car.from_config(man.vehicle, path=files[()],
                           data=vehicle if isinstance(vehicle, dict) else None,
                           source=Source(files=files, lines=lines))


def simulate(
    manoeuvre: str | Path | Manoeuvre,
    *,
    car: Car | str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    check: bool = True,
) -> Simulation:
    """Run a manoeuvre: the closed-loop simulation of ``lsd-ocp sim`` in memory.

    Parameters
    ----------
    manoeuvre : str, Path or Manoeuvre
        A manoeuvre file (``tracks/manoeuvres/*.yaml``) or a validated
        :class:`~lsd_ocp.config.manoeuvre.Manoeuvre`.
    car : Car, str or Path, optional
        Replaces the manoeuvre's car (``vehicle:``).
    progress : callable, optional
        Called with a one-line message at each stage (speed target, run, done).
    check : bool
        Raise :class:`~lsd_ocp.errors.SolverError` (carrying the flagged
        :class:`Simulation`) when the run stopped early; with False return it.

    Returns
    -------
    Simulation
        The run, flagged ``converged = False`` if the car left the path or the integrator
        failed.

    Raises
    ------
    ConfigError, InputError
        A bad manoeuvre (the one-line messages of ``lsd-ocp sim``): invalid keys, a run of
        more than :data:`MAX_SIM_STEPS` driver steps, check times after its end, a path that
        does not build, a locked differential (no bias law to integrate), no QSS trim at the
        start.
    """
    from lsd_ocp.config.loader import dump_resolved
    from lsd_ocp.sim import Simulator

    t0 = time.perf_counter()
    say = progress or (lambda message: None)
    if isinstance(manoeuvre, str | Path):
        path: Path | None = Path(manoeuvre)
        man = load_manoeuvre(path)
        text: str | None = path.read_text()
    elif isinstance(manoeuvre, Manoeuvre):
        path, man, text = None, manoeuvre, None
    else:
        raise InputError(f"simulate: expected a manoeuvre file or a Manoeuvre config, got "
                         f"{type(manoeuvre).__name__}")
    if car is not None:
        car = car if isinstance(car, Car) else Car.load(car)
        man = man.model_copy(update={"vehicle": car.config})
        text = None
    elif path is not None:
        car = _car_of_file(path, man)
    else:
        car = Car.from_config(man.vehicle)
    if text is None:
        text = dump_resolved({**man.model_dump(mode="json"), "vehicle": car.data})
    where = path if path is not None else Path(f"<manoeuvre {man.name}>")
    track = check_manoeuvre(where, man)
    if man.speed.kind == "qss_lap":
        say(f"sim {man.name}: QSS lap of the speed target")
    target, t_end, lap = _speed_target(man, track)
    duration = man.sim.duration or t_end
    _check_sim_steps(where, man, duration)
    start = man.start_speed or target(0.0, 0.0)
    n_u_extra = 1 if man.vehicle.differential.type == "active" else 0
    sim = Simulator(
        man.vehicle,
        friction=man.friction,
        step=man.sim.step,
        rtol=man.sim.rtol,
        atol=man.sim.atol,
        diff_inputs=np.full(n_u_extra, man.clutch_pressure) if n_u_extra else None,
    )
    say(f"sim {man.name}: {duration:g} s at sim.step {man.sim.step:g} s")
    res = sim.run(
        track,
        man.driver,
        target,
        duration,
        start_speed=start,
        linearise_every=man.sim.linearise_every,
        check_times=man.sim.check_times,
        name=man.name,
        stop_on_failure=True,
    )
    status, message = res.status, res.message
    states = (res.U, res.V, res.r, res.omega, res.X, res.Y, res.psi, res.ax, res.ay)
    bad = ~np.isfinite(np.column_stack([np.reshape(a, (a.shape[0], -1)) for a in states]))
    if status == "ok" and bad.any():
        k = int(np.argmax(bad.any(axis=1)))
        status, message = "non_finite", (f"sim {man.name}: non-finite states from "
                                         f"t = {res.t[k]:.2f} s")
        res.status, res.message = status, message
    run_stats: dict[str, Any] = {"wall_time": time.perf_counter() - t0}
    if lap is not None:
        run_stats["qss_lap_time"] = float(lap.lap_time)
    out = Simulation(name=man.name, result=res, integrator=man.sim.integrator,
                     step=float(man.sim.step), status=status, message=message, car=car,
                     manoeuvre=man, config_file=str(path) if path is not None else "",
                     config_yaml=text, run_stats=run_stats)
    say(f"sim {man.name}: {'done' if out.converged else message}")
    if check and not out.converged:
        raise SolverError(message, result=out)
    return out
