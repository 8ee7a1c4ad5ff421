"""The GG-V map -> QSS lap pipeline, written once (thesis Sec 5.1-5.3).

``gg``, ``lap --method qss``, the ``sim`` speed target, the sweep metrics and the transient
OCP's QSS guess all go the same way, each with its own points and speeds:

1. :func:`gg_solver`: the car's models and GG NLP, built once per car and settings and kept
   in :data:`lsd_ocp.cache.CACHE` (namespace ``gg_solver``), so a second map of the same car
   (another speed set, another friction) reuses the solver;
2. :func:`ggv_map`: the envelopes at the given speeds and road ``friction``
   (:meth:`~lsd_ocp.qss.gg.GGSolver.compute`); with ``reuse=True`` the result itself is kept
   (namespace ``ggv_map``) for callers that ask for the same map again (the transient guess);
3. :func:`lap_on_track`: the QSS speed profile (:func:`lsd_ocp.qss.lap.qss_lap`) along a line
   sampled as a :class:`~lsd_ocp.track.Track` is.

:func:`map_speeds` is the default speed set of the lap's map: 7 speeds from 10 m/s up to 98 %
of the car's rev-limited top speed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from lsd_ocp.cache import CACHE
from lsd_ocp.qss.envelope import GGVMap
from lsd_ocp.qss.gg import GGResult, GGSolver
from lsd_ocp.qss.lap import QSSLap, qss_lap

__all__ = ["gg_settings", "gg_solver", "ggv_map", "lap_on_track", "map_speeds"]


def map_speeds(car: Any) -> list[float]:
    """10 m/s up to 98 % of the rev-limited top speed (top gear at the rev limit), 7 speeds
    [m/s]: the GG-V map speeds of a QSS lap whose file gives none."""
    gb = car.drivetrain.gearbox
    driven_r = (
        car.vehicle.rolling_radius_rear
        if car.drivetrain.layout == "rwd"
        else car.vehicle.rolling_radius_front
    )
    top = car.drivetrain.engine.max_speed * driven_r / gb.ratios[-1]
    return [float(v) for v in np.linspace(10.0, 0.98 * top, 7)]


def gg_settings(car: Any, *, points: int | None = None, settings: Any = None) -> Any:
    """The GG settings of a map: ``settings`` (default: the car's ``gg`` section), with
    ``points`` boundary points per envelope when given."""
    s = car.gg if settings is None else settings
    return s if points is None else s.model_copy(update={"points": int(points)})


def _solver_key(car: Any, settings: Any) -> tuple[str, str, str]:
    """The car, its ``.tir`` numbers (an MF tyre's config holds only the file's path, so a
    file edited between two loads is a different car) and the settings except the speeds
    (an argument of every compute, not part of the solver)."""
    tir = getattr(car.tyre, "tir_data", None)
    tyre = "" if tir is None else repr(
        (tir.family, tir.fnomin, sorted(tir.coefficients.items())))
    return car.model_dump_json(), tyre, settings.model_dump_json(exclude={"speeds"})


def gg_solver(car: Any, *, points: int | None = None, settings: Any = None) -> GGSolver:
    """The GG solver of ``car`` (see :func:`gg_settings`), built once per car and settings
    (:data:`lsd_ocp.cache.CACHE`, namespace ``gg_solver``)."""
    s = gg_settings(car, points=points, settings=settings)

    def build() -> GGSolver:
        from lsd_ocp.models.build import build_models

        vm, tyre = build_models(car)
        return GGSolver(vm, tyre, s)

    return CACHE.get_or_build("gg_solver", _solver_key(car, s), build)


def ggv_map(
    car: Any,
    *,
    friction: float = 1.0,
    speeds: Sequence[float] | None = None,
    points: int | None = None,
    settings: Any = None,
    name: str | None = None,
    progress: Callable[[int], None] | None = None,
    reuse: bool = False,
) -> GGResult:
    """The GG-V map of ``car``: its envelopes at ``speeds`` [m/s] (default: the settings'
    speeds) on a road of friction scale ``friction`` [-], ``points`` per envelope (default:
    the settings'), named ``name`` (default: the car's); ``meta["diff"]`` is the car's
    differential type.  ``progress(1)`` is called after each point.

    ``reuse=True`` keeps the result in :data:`lsd_ocp.cache.CACHE` (namespace ``ggv_map``)
    and returns the kept one when the same car, settings, speeds, friction and name are asked
    for again; a kept result is shared, so its caller must not change it.
    """
    s = gg_settings(car, points=points, settings=settings)
    sp = [float(v) for v in (s.speeds if speeds is None else speeds)]
    label = car.name if name is None else name

    def build() -> GGResult:
        res = gg_solver(car, settings=s).compute(sp, friction=float(friction), name=label,
                                                 progress=progress)
        res.meta["diff"] = car.differential.type
        return res

    if not reuse:
        return build()
    key = (*_solver_key(car, s), tuple(sp), float(friction), label)
    return CACHE.get_or_build("ggv_map", key, build)


def lap_on_track(
    ggv: GGResult | GGVMap,
    s: np.ndarray,
    kappa: np.ndarray,
    *,
    closed: bool,
    start_speed: float | None = None,
    friction: np.ndarray | None = None,
) -> QSSLap:
    """The QSS lap over the map ``ggv`` (a :class:`GGResult` or its :class:`GGVMap`) along a
    line sampled as a :class:`~lsd_ocp.track.Track` is: distance ``s`` [m] and curvature
    ``kappa`` [1/m]; on a ``closed`` circuit the last sample repeats the first and is dropped.
    ``start_speed`` [m/s]: open tracks only, the speed at ``s[0]`` (None: at the limit).
    ``friction`` [-]: the road friction scale relative to the map's at each sample (None: 1).

    Raises ValueError for a line the lap cannot drive (see :func:`lsd_ocp.qss.lap.qss_lap`).
    """
    gmap = ggv.ggv_map() if isinstance(ggv, GGResult) else ggv
    s, kappa = np.asarray(s, dtype=float), np.asarray(kappa, dtype=float)
    if friction is not None:
        friction = np.asarray(friction, dtype=float)
    if closed:
        s, kappa = s[:-1], kappa[:-1]
        friction = None if friction is None else friction[:-1]
    return qss_lap(gmap, s, kappa, closed=closed, v_start=start_speed, friction=friction)
