"""Laps in the study API: the QSS lap (thesis Sec 5.3) and the transient minimum-time lap
(thesis Ch. 7), with their result objects :class:`QSSLap` and :class:`Lap`.

* :func:`qss_lap`: the GG-V map of the car (Ch. 5), then the quasi-steady-state speed profile
  along the track over it (forward/backward integration, Sec 5.3), through the one pipeline of
  :mod:`lsd_ocp.qss.pipeline` (``lsd-ocp lap --method qss``);
* :func:`min_time_lap`: the transient minimum-time optimal control problem of Ch. 7 by direct
  collocation, solved by :func:`lsd_ocp.ocp.strategy.solve_lap` (mesh sequence, locked warm
  start, homotopy, cold retry; ``lsd-ocp lap --method transient``);
* :func:`plot_laps`: several transient laps in one set of figures (open, locked and optimal
  speed traces overlaid).

Nothing is written here; ``to_hdf5`` writes the file ``lsd-ocp lap`` writes, ``save_plots``
its PNGs (``<stem>_speed.png``, ``<stem>_map.png`` for a QSS lap; ``<stem>_map.png``,
``<stem>_traces.png``, ``<stem>_wear.png`` for a transient one).
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel

from lsd_ocp import results
from lsd_ocp.api.car import Car
from lsd_ocp.api.gg import GGResult, envelope_group
from lsd_ocp.api.result import Result, register
from lsd_ocp.api.track import Track
from lsd_ocp.config._base import StrictModel
from lsd_ocp.config.lap import LapConfig
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError, LsdOcpError, SolverError
from lsd_ocp.plots import SAVEFIG
from lsd_ocp.qss import gg as qgg
from lsd_ocp.qss.pipeline import ggv_map, lap_on_track, map_speeds

if TYPE_CHECKING:
    from lsd_ocp.ocp.result import TransientResult
    from lsd_ocp.ocp.sensitivity import KktPoint, Sensitivities

__all__ = ["DIFF_MODES", "Lap", "QSSLap", "check_mesh_step", "lap_settings", "min_time_lap",
           "outside_map_warning", "plot_laps", "qss_lap", "qss_map_speeds"]

#: The differential words of :func:`min_time_lap` (the ``transient.diff`` setting's values).
DIFF_MODES = ("car", "open", "locked", "optimal", "passive")

#: The arrays of a QSS lap: name -> (units, description) (HDF5 group ``lap``).
_QSS_ARRAYS = {
    "s": ("m", "distance along the centreline (the axis of every array)"),
    "t": ("s", ""),
    "U": ("m/s", ""),
    "ax": ("m/s^2", ""),
    "ay": ("m/s^2", ""),
    "kappa": ("1/m", "curvature of the line driven"),
    "U_limit": ("m/s", "cornering speed limit"),
}

#: The line of a QSS lap (HDF5 group ``lap``; a file written before the racing line has none
#: of them: the centreline).
_QSS_LINE_ARRAYS = {
    "n": ("m", "lateral offset of the line from the centreline, positive to the right"),
    "x": ("m", "position of the line, x"),
    "y": ("m", "position of the line, y"),
    "s_line": ("m", "arc length along the line"),
}


# --------------------------------------------------------------------------------------------
# Inputs: the track file with the API's overrides
# --------------------------------------------------------------------------------------------
def _as_track(track: Track | str | Path) -> Track:
    if isinstance(track, Track):
        return track
    if isinstance(track, str | Path):
        return Track.load(track)
    raise InputError(f"track: expected a Track or a track file, got {type(track).__name__}")


def _as_car(car: Car | str | Path | None) -> Car | None:
    if car is None or isinstance(car, Car):
        return car
    if isinstance(car, str | Path):
        return Car.load(car)
    raise InputError(f"car: expected a Car or a car file, got {type(car).__name__}")


def _tree(text: str) -> dict[str, Any]:
    import yaml

    data = yaml.safe_load(text)
    return data if isinstance(data, dict) else {}


def _configure(track: Track, *, car: Car | None = None, diff_file: str | Path | None = None,
               friction: float | None = None, method: str | None = None,
               line: str | None = None) -> tuple[LapConfig, str]:
    """The track file's config and resolved YAML text with the car replaced by ``car``, its
    differential by the file ``diff_file``, the road friction, the method and the QSS lap's
    line (``qss.line``) set, as :func:`lsd_ocp.config.track_file.load_lap_config` sets them
    for ``lap``'s ``--diff``, ``--friction``, ``--method`` and ``--line`` (so the text stored
    in a result file is the CLI's, and a bad value raises the CLI's one-line error).
    Unchanged: the track's own config and text."""
    from lsd_ocp.config.loader import Source, dump_resolved, expect_kind, load_data, validate

    data = _tree(track.yaml_text)
    changed = False
    if car is not None and data.get("vehicle") != car.data:
        data["vehicle"] = copy.deepcopy(car.data)
        changed = True
    else:
        car = None  # the track's own car: nothing to replace
    if diff_file is not None:
        ddata = load_data(diff_file)[0]
        expect_kind(ddata, diff_file, "differential", "--diff")
        vehicle = data.get("vehicle")
        if isinstance(vehicle, dict):
            data["vehicle"] = {**vehicle, "differential": ddata}
        changed = True
    if friction is not None:
        isnum = isinstance(friction, int | float | np.number) and not isinstance(friction, bool)
        key = "friction_scale" if isinstance(data.get("friction"), list) else "friction"
        data[key] = float(friction) if isnum else friction  # multiplies friction sectors
        changed = True
    if method is not None and data.get("method") != method:
        data["method"] = method
        changed = True
    qss = data.get("qss")
    if line is not None and not (isinstance(qss, dict) and qss.get("line") == line):
        data["qss"] = {**qss, "line": line} if isinstance(qss, dict) else {"line": line}
        changed = True
    if not changed:
        return track.config, track.yaml_text
    try:
        src = load_data(track.path)[1]
    except LsdOcpError:  # the file has gone since the track was loaded: name it only
        src = Source(files={(): Path(track.path)})
    if car is not None:
        for k in [k for k in src.files if k[:1] == ("vehicle",)]:
            del src.files[k]
        for k in [k for k in src.lines if k[:1] == ("vehicle",)]:
            del src.lines[k]
        src.files.update({("vehicle", *k): f for k, f in car.source.files.items()})
        src.lines.update({("vehicle", *k): n for k, n in car.source.lines.items()})
    if diff_file is not None:
        src.files[("vehicle", "differential")] = Path(diff_file).resolve()
    return validate(data, LapConfig, src), dump_resolved(data)


def _with_config(track: Track, cfg: LapConfig, text: str) -> Track:
    """``track`` holding the overridden config (the geometry does not depend on it)."""
    if cfg is track.config:
        return track
    return Track(cfg, track.geometry, text, track.path)


def _with_friction(geometry: Any, cfg: LapConfig) -> Any:
    """The geometry carrying the friction sectors of ``cfg`` (λμ(s) relative to the scalar
    ``cfg.friction_base`` the transient problem takes; it becomes the NLP parameter
    ``friction_profile``, so another profile re-solves the same built problem)."""
    if not cfg.friction_sectors:
        return geometry
    base = cfg.friction_base
    return dataclasses.replace(geometry, friction=lambda s: cfg.friction_at(s) / base)


def _car_of(track: Track, car: Car | None) -> Car:
    """The car a lap drives: ``car``, else the track file's (as the track's text has it)."""
    if car is not None:
        return car
    own = track.car
    vehicle = _tree(track.yaml_text).get("vehicle")
    if not isinstance(vehicle, dict) or vehicle == own.data:
        return own
    return Car.from_config(track.config.vehicle, path=own.path, data=vehicle)


def _config_of_text(text: str, config_file: str) -> LapConfig:
    """The track config stored as a result file's ``config_yaml`` (after a load)."""
    from lsd_ocp.config.loader import Source, validate

    return validate(_tree(text), LapConfig, Source(files={(): Path(config_file or "<lap>")}))


class _TransientSection(StrictModel):
    """A ``transient:`` section on its own (to validate a settings mapping)."""

    transient: TransientSettings


def lap_settings(config: LapConfig, path: str | Path, *, diff: str | None = None,
                 settings: TransientSettings | Mapping[str, Any] | None = None
                 ) -> TransientSettings:
    """The transient settings of a lap: ``settings`` (a
    :class:`~lsd_ocp.config.ocp.TransientSettings` or a mapping of its keys, validated with
    the track file's one-line errors ``<path>: transient.<key>: ...``), else the track file's
    ``transient:`` section, with the ``diff`` setting replaced by ``diff`` when given."""
    from lsd_ocp.config.loader import Source, validate

    if settings is None:
        st = config.transient
    elif isinstance(settings, TransientSettings):
        st = settings
    elif isinstance(settings, Mapping):
        st = validate({"transient": dict(settings)}, _TransientSection,
                      Source(files={(): Path(path)})).transient
    else:
        raise InputError(f"{path}: transient: expected TransientSettings or a mapping of its "
                         f"keys, got {type(settings).__name__}")
    return st if diff is None else st.model_copy(update={"diff": diff})


def check_mesh_step(path: str | Path, track: Any, st: TransientSettings,
                    from_file: bool = True) -> None:
    """The OCP's final mesh step may turn the heading by at most ``track.MAX_STEP_TURN`` in
    the tightest bend, as the track grid may (a coarser mesh steps over the bend); the error
    names ``transient.step`` of the track file (its line when the settings are the file's,
    ``from_file``).  The coarser warm-start levels are exempt.  ``track`` is the geometry
    (:class:`lsd_ocp.track.Track`)."""
    from lsd_ocp.config.track_file import located
    from lsd_ocp.track import MAX_STEP_TURN

    h = st.mesh_step(bool(track.closed))
    kmax = float(np.max(np.abs(track.kappa)))
    if kmax * h <= MAX_STEP_TURN:
        return
    msg = (f"a mesh step of {h:g} m turns the heading by {np.degrees(kmax * h):.0f} deg in the "
           f"tightest bend (radius {1.0 / kmax:.3g} m); at most "
           f"{np.degrees(MAX_STEP_TURN):.0f} deg per step (a step of at most "
           f"{MAX_STEP_TURN / kmax:.3g} m)")
    if from_file:
        raise located(path, ("transient", "step"), msg)
    raise InputError(f"{path}: transient.step: {msg}")


# --------------------------------------------------------------------------------------------
# The QSS lap
# --------------------------------------------------------------------------------------------
def outside_map_warning(U: np.ndarray, map_speeds: Any) -> str:
    """One line: how many points of the lap (speeds ``U`` [m/s]) lie outside the map's speed
    range, and where."""
    U = np.asarray(U, dtype=float)
    lo, hi = float(np.min(map_speeds)), float(np.max(map_speeds))
    below = int(np.sum(U < lo - 1e-9))
    above = int(np.sum(U > hi + 1e-9))
    parts = ([f"{below} below {lo:g} m/s (down to {float(U.min()):.1f})"] if below else [])
    parts += [f"{above} above {hi:g} m/s (up to {float(U.max()):.1f})"] if above else []
    return (f"{below + above} of {U.size} points of the lap lie outside the GG-V map's "
            f"speed range {lo:g}-{hi:g} m/s ({', '.join(parts)}); the nearest envelope is used "
            "there: widen qss.speeds to cover them")


def _ggv_from_envelope(group: dict[str, results.Var], attrs: dict[str, Any], name: str,
                       diff: str) -> qgg.GGResult:
    """The GG-V map stored in a lap file's ``envelope`` group (boundary points only: a lap
    file keeps no per-point model outputs)."""
    arr = {k: np.asarray(v.data) for k, v in group.items()}
    envs = [qgg.Envelope(speed=float(U), theta=np.asarray(arr["theta"][i], dtype=float),
                     ax_c=float(arr["ax_centre"][i]),
                     converged=np.asarray(arr["converged"][i]).astype(bool),
                     iterations=np.asarray(arr["iterations"][i]),
                     status=[str(x) for x in arr["status"][i]],
                     solve_time=np.asarray(arr["solve_time"][i], dtype=float),
                     outputs={"ax": np.asarray(arr["ax"][i], dtype=float),
                              "ay": np.asarray(arr["ay"][i], dtype=float)})
            for i, U in enumerate(arr["speeds"])]
    form = attrs.get("form")
    meta = {"form": None if form == "none" else form, "points": attrs.get("n_points"),
            "friction": attrs.get("lambda_mu"), "n_z": attrs.get("nlp_variables"),
            "n_g": attrs.get("nlp_constraints"), "method": attrs.get("method"), "diff": diff}
    if attrs.get("wall_time"):
        meta["wall_time"] = attrs["wall_time"]
    return qgg.GGResult(name=name, envelopes=envs, meta=meta)


@register
@dataclass(eq=False)
class QSSLap(Result):
    """A QSS lap (thesis Sec 5.3): the quasi-steady-state speed profile of the car along the
    track over its GG-V map.

    Attributes
    ----------
    name : str
        The track file's name.
    s, t, U, ax, ay, kappa, U_limit : ndarray
        Distance along the **centreline** [m] (the axis of every array, whichever line is
        driven, so that laps on one track align by ``s``), time [s], speed [m/s], tangential
        and lateral acceleration [m/s^2] (``ay = U^2 kappa``, positive in right-hand turns,
        SAE), the curvature of the line driven [1/m] and the cornering speed limit [m/s] at
        each point (:meth:`arrays` gives them with units).
    line : {"centreline", "min_curvature"}
        The line driven (``qss.line``, docs/tracks.md).
    n, x, y, s_line : ndarray
        The line at the same points: lateral offset from the centreline [m, + right], position
        [m] and arc length along the line [m] (the distance the speed profile integrates;
        ``s_line = s`` on the centreline).  None for a file written before lines were stored.
    lap_time : float
        Lap time [s].
    closed : bool
        Whether the track is a closed circuit.
    ggv : lsd_ocp.api.gg.GGResult
        The GG-V map the lap was driven over, with the car (:attr:`car`); after a load its
        envelopes hold the boundary points only (a lap file keeps no per-point outputs).
    friction : float
        Road friction scale of the map (thesis Sec 7.3.1).
    points_outside_map : int
        Points whose speed lies outside the map's speed range (the nearest envelope is used
        there); :attr:`warnings` then says so in one line.
    map_wall_time, lap_wall_time : float
        Wall times of the GG-V map and of the speed profile [s].
    config_yaml, config_file, differential : str
        The resolved track file text the lap ran (stored in the result file), the track file
        and the car's differential type.
    """

    kind: ClassVar[str] = "lap"
    savefig: ClassVar[dict[str, Any]] = SAVEFIG  # the CLI's PNGs

    name: str
    s: np.ndarray
    t: np.ndarray
    U: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    kappa: np.ndarray
    U_limit: np.ndarray
    lap_time: float
    closed: bool
    ggv: GGResult
    friction: float = 1.0
    points_outside_map: int = 0
    map_wall_time: float = 0.0
    lap_wall_time: float = 0.0
    warnings: list[str] = field(default_factory=list)
    config_yaml: str = ""
    config_file: str = ""
    differential: str = ""
    line: str = "centreline"
    n: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    s_line: np.ndarray | None = None
    _track: Track | None = field(default=None, repr=False)

    @property
    def converged(self) -> bool:
        """True when every point of the GG-V map converged (the lap uses the converged ones)."""
        return self.ggv.n_failed == 0

    @property
    def stats(self) -> dict[str, Any]:
        """``map_wall_time`` and ``lap_wall_time`` [s], ``points_outside_map``, the map's
        ``map_speeds`` and ``map_points`` (per envelope) and its ``failed_points``."""
        return {"map_wall_time": float(self.map_wall_time),
                "lap_wall_time": float(self.lap_wall_time),
                "points_outside_map": int(self.points_outside_map),
                "map_speeds": len(self.ggv.speeds),
                "map_points": int(self.ggv.envelopes.meta.get("points") or 0),
                "failed_points": int(self.ggv.n_failed)}

    @property
    def track(self) -> Track:
        """The track driven (after a load: rebuilt from the stored ``config_yaml``)."""
        if self._track is None:
            self._track = _track_of_text(self.config_yaml, self.config_file)
        return self._track

    @property
    def car(self) -> Car:
        """The car driven (the map's; after a load: rebuilt from the stored ``config_yaml``)."""
        return self.ggv.car

    def arrays(self) -> dict[str, results.Var]:
        """The lap's arrays over ``s`` with their units (the HDF5 group ``lap``), the line's
        ``n``, ``x``, ``y`` and ``s_line`` included when the lap has them."""
        both = {**_QSS_ARRAYS, **_QSS_LINE_ARRAYS}
        return {n: results.Var(np.asarray(getattr(self, n)), u, ("s",), d)
                for n, (u, d) in both.items() if getattr(self, n) is not None}

    def to_result_file(self) -> results.ResultFile:
        """The ``lap`` result file of ``lsd-ocp lap --method qss`` (groups ``lap`` and
        ``envelope``, docs/results.md)."""
        env, env_attrs = envelope_group(self.ggv.envelopes)
        return results.ResultFile(
            kind="lap",
            groups={"lap": self.arrays(), "envelope": env},
            group_attrs={
                "lap": {
                    "lap_time": self.lap_time,
                    "method": "qss",
                    "closed": self.closed,
                    "converged": self.converged,
                    "points_outside_map": self.points_outside_map,
                    "map_wall_time": self.map_wall_time,
                    "lap_wall_time": self.lap_wall_time,
                    "friction": self.friction,
                    "line": self.line,
                },
                "envelope": env_attrs,
            },
            attrs={"config_yaml": self.config_yaml, "config_file": self.config_file,
                   "name": self.name, "differential": self.differential},
        )

    @classmethod
    def matches(cls, rf: results.ResultFile) -> bool:
        """A ``lap`` file of the QSS method (``lap.method == "qss"``)."""
        return rf.kind == "lap" and rf.group_attrs.get("lap", {}).get("method") == "qss"

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> QSSLap:
        """The QSS lap stored in a ``lap`` result file."""
        grp, env = rf.groups.get("lap"), rf.groups.get("envelope")
        if grp is None or env is None:
            missing = "lap" if grp is None else "envelope"
            raise InputError(f"{path}: {missing}: expected the group '{missing}' of a QSS lap "
                             "result file")
        gone = [n for n in _QSS_ARRAYS if n not in grp]
        gone += [f"envelope.{n}" for n in ("speeds", "theta", "ax", "ay", "converged",
                                           "ax_centre", "iterations", "solve_time", "status")
                 if n not in env]
        if gone:
            key = gone[0] if gone[0].startswith("envelope.") else f"lap.{gone[0]}"
            raise InputError(f"{path}: {key}: expected the dataset of a QSS lap result file "
                             f"({len(gone)} missing)")
        ga = rf.group_attrs.get("lap", {})
        text = str(rf.attrs.get("config_yaml", ""))
        car = _car_of_text(text)
        diff = str(rf.attrs.get("differential", ""))
        ggv = GGResult(car=car, envelopes=_ggv_from_envelope(
            env, rf.group_attrs.get("envelope", {}), car.name, diff))
        arrays = {n: np.asarray(grp[n].data) for n in _QSS_ARRAYS}
        arrays.update({n: np.asarray(grp[n].data) for n in _QSS_LINE_ARRAYS if n in grp})
        outside = int(ga.get("points_outside_map", 0))
        return cls(
            name=str(rf.attrs.get("name", "lap")), **arrays,
            lap_time=float(ga.get("lap_time", np.nan)), closed=bool(ga.get("closed", False)),
            ggv=ggv, friction=float(ga.get("friction", 1.0)), points_outside_map=outside,
            map_wall_time=float(ga.get("map_wall_time", 0.0)),
            lap_wall_time=float(ga.get("lap_wall_time", 0.0)),
            warnings=[outside_map_warning(arrays["U"], ggv.speeds)] if outside else [],
            config_yaml=text, config_file=str(rf.attrs.get("config_file", "")),
            differential=diff, line=str(ga.get("line", "centreline")),
        )

    def plot(self, **options: Any) -> dict[str, Any]:
        """``{"speed": ..., "map": ...}``: speed, cornering limit and accelerations against
        distance, and the track map coloured by speed (the CLI's ``<stem>_speed.png`` and
        ``<stem>_map.png``; the map draws the edges, the centreline and the line driven).
        ``title`` replaces the track name in the titles; the map needs the track's geometry
        (rebuilt from the stored config after a load)."""
        from lsd_ocp.plots import make_qss_map_figure, make_qss_speed_figure

        title = options.get("title", self.name)
        geometry = self.track.geometry
        return {"speed": make_qss_speed_figure(self, title=title),
                "map": make_qss_map_figure(self, geometry, title=title)}


def _track_of_text(text: str, config_file: str) -> Track:
    from lsd_ocp.config.track_file import build_lap_track

    if not text:
        raise InputError(f"{config_file or 'lap'}: config_yaml: the result file stores no track "
                         "config; cannot rebuild its track")
    cfg = _config_of_text(text, config_file)
    where = Path(config_file or "<lap>")
    return Track(cfg, build_lap_track(where, cfg), text, where)


def _car_of_text(text: str) -> Car:
    """The car (``vehicle:``) of the track config stored as a result file's ``config_yaml``."""
    from lsd_ocp.config.loader import dump_resolved

    vehicle = _tree(text).get("vehicle")
    return Car.from_yaml_text(dump_resolved(vehicle if isinstance(vehicle, dict) else {}))


def qss_map_speeds(track: Track | str | Path, car: Car | None = None) -> list[float]:
    """The speeds [m/s] of a QSS lap's GG-V map: the track file's ``qss.speeds``, else
    :func:`lsd_ocp.qss.pipeline.map_speeds` of the car (7 speeds from 10 m/s up to 98 % of the
    rev-limited top speed)."""
    track = _as_track(track)
    vehicle = car.config if car is not None else track.config.vehicle
    sp = track.config.qss.speeds
    return [float(v) for v in sp] if sp is not None else map_speeds(vehicle)


def qss_lap(
    track: Track | str | Path,
    *,
    car: Car | str | Path | None = None,
    friction: float | None = None,
    line: str | None = None,
    progress: Callable[[int], None] | None = None,
    check: bool = True,
) -> QSSLap:
    """The QSS lap of a track file: the car's GG-V map (thesis Ch. 5), then the speed profile
    along a line of the track over it (Sec 5.3), as ``lsd-ocp lap --method qss``.

    The line is the track file's ``qss.line`` (default: the minimum-curvature line on a closed
    circuit, the centreline on an open track; docs/tracks.md): the speed profile runs along the
    line's own curvature and arc length, and the lap's arrays stay on the centreline distance
    ``s`` with the line in ``n``, ``x``, ``y``, ``s_line``.

    The map's speeds are the track file's ``qss.speeds`` (default :func:`qss_map_speeds`),
    ``qss.points`` boundary points per envelope; an open track starts at ``qss.start_speed``
    (default: at the cornering limit).  Where the lap's speed leaves the map's speed range the
    nearest envelope is used and :attr:`QSSLap.warnings` says so (the map is not extended).

    Parameters
    ----------
    track : Track, str or Path
        The track (a track file is loaded).
    car : Car, str or Path, optional
        Replaces the track file's car (``vehicle:``).
    friction : float, optional
        Road friction scale (thesis Sec 7.3.1); default: the track file's ``friction``.
    line : {"centreline", "min_curvature"}, optional
        The line driven (``lsd-ocp lap --line``); default: the track file's ``qss.line``.
    progress : callable, optional
        ``progress(n)`` after each GG point (``n`` points done since the last call; tqdm's
        ``update``): the map is the lap's work, ``len(qss_map_speeds(track)) * qss.points``
        points.
    check : bool
        Raise :class:`~lsd_ocp.errors.SolverError` (carrying the :class:`QSSLap`) when GG
        points did not converge; with False return the lap (``converged`` False), which used
        the converged points only.

    Returns
    -------
    QSSLap

    Raises
    ------
    ConfigError, InputError
        A bad track file, car, friction or line (the one-line errors of ``lsd-ocp lap``), or a
        line the lap cannot drive.
    SolverError
        ``check`` and a GG point did not converge; the minimum-curvature QP did not solve.
    """
    from lsd_ocp.qss.line import racing_line

    track = _as_track(track)
    car = _as_car(car)
    cfg, text = _configure(track, car=car, friction=friction, method="qss", line=line)
    track = _with_config(track, cfg, text)
    vehicle = cfg.vehicle
    geometry = track.geometry
    speeds = cfg.qss.speeds if cfg.qss.speeds is not None else map_speeds(vehicle)
    t0 = time.perf_counter()
    ggv = ggv_map(vehicle, friction=cfg.friction_base, speeds=speeds, points=cfg.qss.points,
                  progress=progress)
    map_wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    kind = cfg.qss.line_on(geometry.closed)
    try:
        path = racing_line(geometry, kind)
    except RuntimeError as exc:
        raise SolverError(f"{track.path}: qss.line: {exc} (qss.line: centreline drives the "
                          "centreline)") from None
    try:
        # friction sectors scale the map (made at their base) by λμ(s) / base, s on the
        # centreline
        local = cfg.friction_at(path.s) / cfg.friction_base if cfg.friction_sectors else None
        lap = lap_on_track(ggv, path.s_line, path.kappa, closed=geometry.closed,
                           start_speed=cfg.qss.start_speed, friction=local)
    except ValueError as exc:
        raise InputError(f"{track.path}: {exc}") from None
    lap_wall = time.perf_counter() - t1
    k = lap.s.size  # a closed circuit drops its repeated last sample
    on = {n: np.asarray(getattr(path, n))[:k] for n in ("s", "n", "x", "y", "s_line")}
    res = QSSLap(
        name=cfg.name, s=on["s"], t=lap.t, U=lap.U, ax=lap.ax, ay=lap.ay, kappa=lap.kappa,
        U_limit=lap.U_limit, lap_time=lap.lap_time, closed=lap.closed,
        ggv=GGResult(car=_car_of(track, car), envelopes=ggv),
        friction=cfg.friction_base, points_outside_map=lap.outside_map, map_wall_time=map_wall,
        lap_wall_time=lap_wall,
        warnings=[outside_map_warning(lap.U, ggv.speeds)] if lap.outside_map else [],
        config_yaml=text, config_file=str(track.path), differential=vehicle.differential.type,
        line=kind, n=on["n"], x=on["x"], y=on["y"], s_line=on["s_line"], _track=track,
    )
    if check and not res.converged:
        raise SolverError(f"{res.ggv.n_failed} GG point(s) did not converge; the lap used the "
                          "converged ones only", result=res)
    return res


# --------------------------------------------------------------------------------------------
# The transient minimum-time lap
# --------------------------------------------------------------------------------------------
@register
@dataclass(eq=False)
class Lap(Result):
    """A transient minimum-time lap (thesis Ch. 7): the solution of the optimal control
    problem on the track in one differential mode.

    ``lap["U"]`` is the array ``U`` on the mesh nodes (:meth:`arrays` gives every array with
    units: states, controls, wheel speeds and forces, ``T_bias``, ``T_lock`` (Eq 7.3),
    ``lock_state``, ``wear_energy`` (Eq 7.39-7.40), the racing line ``x``, ``y``).

    Attributes
    ----------
    name : str
        The track file's name.
    result : lsd_ocp.ocp.result.TransientResult
        The solution: arrays, lap time, IPOPT status and statistics.
    mode : {"open", "locked", "optimal", "passive"}
        The differential mode solved (``passive``: the car's differential model).
    settings : TransientSettings
        The transient settings (mesh, collocation, IPOPT, ...).
    config_yaml, config_file, differential : str
        The resolved track file text (stored in the result file), the track file and the car's
        differential type.
    """

    kind: ClassVar[str] = "lap"
    savefig: ClassVar[dict[str, Any]] = SAVEFIG  # the CLI's PNGs

    name: str
    result: TransientResult
    mode: str
    settings: TransientSettings
    config_yaml: str = ""
    config_file: str = ""
    differential: str = ""
    _track: Track | None = field(default=None, repr=False)
    _car: Car | None = field(default=None, repr=False)
    _kkt: KktPoint | None = field(default=None, repr=False)
    _sensitivities: Sensitivities | None = field(default=None, repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.result[name]

    def sensitivities(self, keys: list[str] | tuple[str, ...] | None = None) -> Sensitivities:
        """Lap-time sensitivities ``dT*/dp`` to the named NLP parameters, from this solve
        (docs/sensitivities.md, :mod:`lsd_ocp.ocp.sensitivity`).

        The envelope theorem at the KKT point: ``dT*/dp = T_nom d(f + lam_g^T g)/dp`` at fixed
        ``(x*, lam_g*)``, one Function evaluation for the whole list (a local derivative: the
        same racing line and the same active constraints).  The table is kept on the lap:
        :meth:`to_result_file` writes it (HDF5 group ``sensitivities``) and :meth:`plot` draws
        it (figure ``sensitivities``).

        Parameters
        ----------
        keys : list of str, optional
            Parameter names (``friction``, ``eps_dw`` and the car's named parameters);
            default: all of them.

        Returns
        -------
        Sensitivities
            Sorted by magnitude: key, value [s per unit], unit, per-percent value [s].

        Raises
        ------
        InputError
            A key that is not a parameter (one line, listing the valid ones); a lap read from
            a file asked for keys its stored table does not have.
        SolverError
            The lap did not converge (its point is not a KKT point).
        """
        from lsd_ocp.ocp.sensitivity import lap_sensitivities

        if self._kkt is None:
            if self._sensitivities is None:
                raise InputError(f"{self.name}: sensitivities need the solved problem (a lap "
                                 "read from a file keeps only a stored sensitivities table, "
                                 "and this one has none)")
            return self._sensitivities if keys is None else self._sensitivities.subset(keys)
        try:
            sens = lap_sensitivities(self._kkt, keys, lap_time=self.lap_time)
        except SolverError as exc:
            raise SolverError(f"{self.name}: {exc}", result=self) from None
        self._sensitivities = sens
        return sens

    @property
    def lap_time(self) -> float:
        """Lap (manoeuvre) time [s], the collocation quadrature of Eq 7.22."""
        return float(self.result.lap_time)

    @property
    def converged(self) -> bool:
        """IPOPT reported success on the final mesh."""
        return bool(self.result.converged)

    @property
    def ipopt_status(self) -> str:
        """IPOPT's return status."""
        return str(self.result.ipopt_status)

    @property
    def iterations(self) -> int:
        """IPOPT iterations, all meshes, warm-start solves and homotopy steps."""
        return int(self.result.iterations)

    @property
    def solve_time(self) -> float:
        """Wall time of the IPOPT solves [s]."""
        return float(self.result.solve_time)

    @property
    def build_time(self) -> float:
        """Wall time of building model, guess, NLP and solver [s] (coarser meshes and the
        locked warm start included)."""
        return float(self.result.attrs.get("build_time", 0.0))

    @property
    def n_variables(self) -> int:
        """Decision variables of the final NLP."""
        return int(self.result.attrs.get("n_variables", 0))

    @property
    def n_constraints(self) -> int:
        """Constraints of the final NLP."""
        return int(self.result.attrs.get("n_constraints", 0))

    @property
    def estimated_error(self) -> float:
        """Estimated lap-time error of the final mesh [s] (:func:`lsd_ocp.ocp.mesh.
        interval_errors`; NaN when no estimate was made)."""
        return float(self.result.attrs.get("estimated_error", np.nan))

    @property
    def accuracy(self) -> float | None:
        """The relative lap-time tolerance the mesh was chosen for (``transient.accuracy``),
        or None on a fixed ``step``."""
        a = self.result.attrs.get("accuracy")
        return None if a is None else float(a)

    @property
    def accuracy_met(self) -> bool | None:
        """The estimated lap-time error is below ``accuracy`` times the lap time (None on a
        fixed ``step``).  False: the mesh hit ``mesh_stages`` first, and the lap is flagged."""
        a = self.result.attrs.get("accuracy_met")
        return None if a is None else bool(a)

    @property
    def mesh_stages(self) -> dict[str, np.ndarray]:
        """The mesh stages, solved in order: ``intervals``, ``iterations``, ``solve_time``
        [s], ``lap_time`` [s], ``estimated_error`` [s] and ``converged``, one entry each."""
        arr = self.result.arrays
        return {k[len("stage_"):]: np.asarray(v.data) for k, v in arr.items()
                if k.startswith("stage_")}

    @property
    def stats(self) -> dict[str, Any]:
        """``ipopt_status``, ``iterations``, ``build_time`` and ``solve_time`` [s], the NLP
        size (``n_variables``, ``n_constraints``), ``mesh_step`` [m], ``intervals``,
        ``mode``, ``estimated_error`` [s] and ``accuracy_met``."""
        a = self.result.attrs
        return {"ipopt_status": self.ipopt_status, "iterations": self.iterations,
                "build_time": self.build_time, "solve_time": self.solve_time,
                "n_variables": self.n_variables, "n_constraints": self.n_constraints,
                "mesh_step": float(a.get("mesh_step", np.nan)),
                "intervals": int(a.get("intervals", 0)), "mode": self.mode,
                "estimated_error": self.estimated_error, "accuracy_met": self.accuracy_met}

    @property
    def track(self) -> Track:
        """The track driven (after a load: rebuilt from the stored ``config_yaml``)."""
        if self._track is None:
            self._track = _track_of_text(self.config_yaml, self.config_file)
        return self._track

    @property
    def car(self) -> Car:
        """The car driven (after a load: rebuilt from the stored ``config_yaml``)."""
        if self._car is None:
            self._car = _car_of_text(self.config_yaml)
        return self._car

    def arrays(self) -> dict[str, results.Var]:
        """Every array of the solution on the mesh nodes with units (the HDF5 group ``lap``)."""
        return dict(self.result.arrays)

    def to_result_file(self) -> results.ResultFile:
        """The ``lap`` result file of ``lsd-ocp lap --method transient`` (docs/results.md)."""
        from lsd_ocp.ocp.result import GROUP

        variables, gattrs = self.result.to_group()
        groups, group_attrs = {GROUP: variables}, {GROUP: gattrs}
        if self._sensitivities is not None:  # Lap.sensitivities() was called
            groups["sensitivities"], group_attrs["sensitivities"] = \
                self._sensitivities.to_group()
        return results.ResultFile(
            kind="lap",
            groups=groups,
            group_attrs=group_attrs,
            attrs={"config_yaml": self.config_yaml, "config_file": self.config_file,
                   "name": self.name, "differential": self.differential, "mode": self.mode,
                   "transient_settings": self.settings.model_dump_json()},
        )

    @classmethod
    def matches(cls, rf: results.ResultFile) -> bool:
        """A ``lap`` file of the transient method (``lap.method == "transient"``)."""
        return rf.kind == "lap" and rf.group_attrs.get("lap", {}).get("method") == "transient"

    @classmethod
    def from_result_file(cls, rf: results.ResultFile, path: Path) -> Lap:
        """The transient lap stored in a ``lap`` result file."""
        from pydantic import ValidationError

        from lsd_ocp.ocp.result import GROUP, from_group

        grp, ga = rf.groups.get(GROUP), rf.group_attrs.get(GROUP)
        if grp is None or ga is None:
            raise InputError(f"{path}: {GROUP}: expected the group '{GROUP}' of a transient lap "
                             "result file")
        missing = [k for k in ("lap_time", "converged", "ipopt_status", "iterations",
                               "solve_time") if k not in ga]
        if missing:
            raise InputError(f"{path}: {GROUP}.{missing[0]}: expected the attribute of a "
                             "transient lap result file")
        try:
            settings = TransientSettings.model_validate_json(
                str(rf.attrs.get("transient_settings", "")))
        except ValidationError:
            raise InputError(f"{path}: transient_settings: expected the transient settings "
                             "(JSON) of a transient lap result file") from None
        result = from_group(grp, ga)
        sens = None
        if "sensitivities" in rf.groups:
            from lsd_ocp.ocp.sensitivity import Sensitivities

            try:
                sens = Sensitivities.from_group(rf.groups["sensitivities"],
                                                rf.group_attrs.get("sensitivities", {}))
            except (KeyError, ValueError):
                raise InputError(f"{path}: sensitivities: expected the datasets key, value, "
                                 "unit and per_percent of equal length") from None
        return cls(name=str(rf.attrs.get("name", "lap")), result=result,
                   mode=str(rf.attrs.get("mode", result.attrs.get("mode", ""))),
                   settings=settings, config_yaml=str(rf.attrs.get("config_yaml", "")),
                   config_file=str(rf.attrs.get("config_file", "")),
                   differential=str(rf.attrs.get("differential", "")), _sensitivities=sens)

    @property
    def title(self) -> str:
        """The figures' title: track, mode, lap time (and the IPOPT status if unconverged)."""
        t = f"{self.name}: {self.mode} differential, {self.lap_time:.3f} s"
        return t if self.converged else t + f" (NOT converged: {self.ipopt_status})"

    def plot(self, **options: Any) -> dict[str, Any]:
        """``{"map": ..., "traces": ..., "wear": ..., "mesh": ...}``: the racing line coloured
        by speed and by lock state (Fig 7.2), the speed / steer / torque / ``T_lock`` /
        wheel-speed traces (Figs 7.4-7.5), the driven-wheel wear energy (Fig 7.3) and the
        mesh density along the track with the estimated error per interval; the CLI's
        ``<stem>_map.png``, ``_traces.png``, ``_wear.png``, ``_mesh.png``.  ``title``
        replaces the title.  With a sensitivities table (:meth:`sensitivities`) also
        ``"sensitivities"``: the lap-time change per +1 % of each parameter
        (``<stem>_sensitivities.png``)."""
        figs = plot_laps([self], title=options.get("title", self.title))
        if self._sensitivities is not None:
            figs["sensitivities"] = self._sensitivities.figure(
                f"{self.name}: {self.mode} differential, {self.lap_time:.3f} s: lap-time "
                "sensitivities")
        return figs


def plot_laps(laps: list[Lap], *, title: str | None = None) -> dict[str, Any]:
    """Several transient laps in one set of figures (``{"map", "traces", "wear", "mesh"}``), each
    labelled by its mode: the first lap's racing line on its track with the others dashed,
    their traces and wear energies overlaid (for example open, locked and optimal on the
    90-degree bend, thesis Figs 7.2-7.5).  Nothing is written.

    ``title`` default: the track name and each lap's mode and time.
    """
    from lsd_ocp.ocp.plots import (
        make_map_figure,
        make_mesh_figure,
        make_traces_figure,
        make_wear_figure,
    )

    if not laps:
        raise InputError("plot_laps: expected at least one Lap")
    if title is None:
        title = f"{laps[0].name}: " + ", ".join(f"{lp.mode} {lp.lap_time:.3f} s" for lp in laps)
    res = [lp.result for lp in laps]
    geometry = laps[0].track.geometry
    return {"map": make_map_figure(res, geometry, title),
            "traces": make_traces_figure(res, title),
            "wear": make_wear_figure(res, title),
            "mesh": make_mesh_figure(res, title)}


def _split_diff(diff: Any) -> tuple[str | None, str | Path | None, Any]:
    """``(mode word, differential file, differential config)`` of :func:`min_time_lap`'s
    ``diff``."""
    if diff is None:
        return None, None, None
    if isinstance(diff, str | Path):
        if str(diff) in DIFF_MODES:
            return str(diff), None, None
        return "car", diff, None
    if isinstance(diff, BaseModel | Mapping):
        return "car", None, diff
    raise InputError(f"diff: expected {', '.join(DIFF_MODES)}, a differential file or a "
                     f"DiffConfig, got {type(diff).__name__}")


def min_time_lap(
    track: Track | str | Path,
    *,
    car: Car | str | Path | None = None,
    diff: Any = None,
    settings: TransientSettings | Mapping[str, Any] | None = None,
    friction: float | None = None,
    progress: Callable[[str], None] | None = None,
    check: bool = True,
) -> Lap:
    """The transient minimum-time lap of a track file (thesis Ch. 7), as ``lsd-ocp lap
    --method transient``: the OCP of the differential mode by direct collocation in the
    distance domain, solved with IPOPT by :func:`lsd_ocp.ocp.strategy.solve_lap` (mesh
    sequence, locked warm start, friction / ``eps_dw`` homotopy, cold retry).

    Parameters
    ----------
    track : Track, str or Path
        The track (a track file is loaded).
    car : Car, str or Path, optional
        Replaces the track file's car (``vehicle:``).
    diff : str, Path, DiffConfig or None
        None (default): the settings' ``diff`` (``"car"`` unless the track file's
        ``transient.diff`` says otherwise; what ``lsd-ocp lap`` does without ``--diff``).
        ``"car"``: the car's differential (open -> exact open, locked -> exact
        locked axle, any other -> its passive model); ``"open"``, ``"locked"``: the exact
        forms; ``"optimal"``: the bias a control (Eq 7.13-7.14); ``"passive"``: the car's
        differential model; a differential YAML file or a
        :class:`~lsd_ocp.config.differential.DiffConfig` (or a mapping of its keys): that
        differential in the car, then as ``"car"``.
    settings : TransientSettings or mapping, optional
        The transient settings, or a mapping of their keys (validated: a bad key raises
        ``<track file>: transient.<key>: ...``); default: the track file's ``transient:``.
    friction : float, optional
        Road friction scale (thesis Sec 7.3.1); default: the track file's ``friction``.
    progress : callable, optional
        ``progress(message)`` with a one-line message at each stage (mesh level, warm start,
        NLP size, each homotopy step).
    check : bool
        Raise :class:`~lsd_ocp.errors.SolverError` (carrying the :class:`Lap`) when IPOPT did
        not converge; with False return the lap (``converged`` False).

    Returns
    -------
    Lap

    Raises
    ------
    ConfigError, InputError
        Bad input, with the one-line errors of ``lsd-ocp lap``: the track file, car, settings,
        differential file, friction, a final mesh step that turns more than
        ``track.MAX_STEP_TURN`` in the tightest bend (:func:`check_mesh_step`), a linear
        solver or derivative back end that cannot be used.
    SolverError
        ``check`` and IPOPT did not converge.
    """
    from lsd_ocp.ocp.sensitivity import solve_lap_kkt
    from lsd_ocp.ocp.strategy import resolve_mode

    track = _as_track(track)
    car = _as_car(car)
    word, diff_file, diff_cfg = _split_diff(diff)
    if diff_cfg is not None:
        car = _car_of(track, car).with_diff(diff_cfg)
    cfg, text = _configure(track, car=car, diff_file=diff_file, friction=friction)
    track = _with_config(track, cfg, text)
    st = lap_settings(cfg, track.path, diff=word, settings=settings)
    mode = resolve_mode(st.diff, cfg.vehicle.differential.type)
    geometry = _with_friction(track.geometry, cfg)
    check_mesh_step(track.path, geometry, st, settings is None)
    try:
        # solve_lap's strategy, keeping the final KKT point for Lap.sensitivities()
        (result, _problem, _build), kkt = solve_lap_kkt(cfg.vehicle, geometry, st, mode=mode,
                                                        friction=cfg.friction_base,
                                                        progress=progress)
    except InputError as exc:  # a setting of the transient section
        raise InputError(f"{track.path}: {exc}") from None
    lap = Lap(name=cfg.name, result=result, mode=mode, settings=st, config_yaml=text,
              config_file=str(track.path), differential=cfg.vehicle.differential.type,
              _track=track, _car=car if car is not None and diff_file is None else None,
              _kkt=kkt)
    if check and not lap.converged:
        raise SolverError(f"{lap.name}: IPOPT did not converge ({lap.ipopt_status}, "
                          f"{lap.iterations} iterations)", result=lap)
    return lap
