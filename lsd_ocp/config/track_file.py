"""Track files: load and validate one (with command-line overrides), and build its geometry.

:func:`build_lap_track` is the one place a track file's geometry is built (``lap`` with either
method, ``check``, sweeps and the API's :class:`lsd_ocp.api.Track` call it), so whatever
``lap`` rejects, ``check`` rejects too; its errors name the YAML file and the key of the track
source (``source.file``, ``source.closed``, ...), via :func:`located`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lsd_ocp.cache import CACHE
from lsd_ocp.config.lap import check_sectors
from lsd_ocp.config.loader import Source, dump_resolved, load_data, validate
from lsd_ocp.errors import InputError
from lsd_ocp.track import Track, TrackError, _where

__all__ = ["build_lap_track", "build_source_track", "load_lap_config", "located",
           "track_method"]


def load_lap_config(
    path: str | Path,
    *,
    diff: str | Path | None = None,
    friction: float | None = None,
    method: str | None = None,
    line: str | None = None,
):
    """The validated track file (with command-line overrides: ``line`` sets ``qss.line``) and
    its resolved YAML text."""
    from lsd_ocp.config.lap import LapConfig

    data, src = load_data(path)
    CACHE.put("track_source", str(Path(path).resolve()), src)  # key lines, for geometry errors
    if isinstance(data, dict):
        if diff is not None:
            ddata = {"type": str(diff)} if str(diff) in ("open", "locked") else load_data(diff)[0]
            from lsd_ocp.config.loader import expect_kind

            expect_kind(ddata, diff, "differential", "--diff")
            vehicle = data.get("vehicle")
            if isinstance(vehicle, dict):
                data["vehicle"] = {**vehicle, "differential": ddata}
                src.files[("vehicle", "differential")] = Path(diff).resolve()
        if friction is not None:  # a number replaces a number; multiplies friction sectors
            key = "friction_scale" if isinstance(data.get("friction"), list) else "friction"
            data[key] = friction
        if method is not None:
            data["method"] = method
        if line is not None:
            qss = data.get("qss")
            data["qss"] = {**qss, "line": line} if isinstance(qss, dict) else {"line": line}
    return validate(data, LapConfig, src), dump_resolved(data)


#: Default key of a track source's data, by source type (its file or its segment list).
_DATA_KEY = {"csv": "file", "logged": "file", "segments": "segments"}


def located(
    path: str | Path, key: tuple[str | int, ...], message: str, src: Source | None = None
) -> InputError:
    """An error ``file:line: key.path: message`` for a key of the track file ``path``."""
    try:
        src = (src or CACHE.get("track_source", str(Path(path).resolve()))
               or load_data(path)[1])
        f, line = src.locate(key)
    except Exception:  # the file loaded a moment ago; fall back to naming it
        f, line = Path(path), None
    where = f"{_where(Path(f))}{f':{line}' if line else ''}"
    name = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in key).lstrip(".")
    return InputError(f"{where}: {name}: {message}")


def build_lap_track(path: str | Path, cfg: Any, src: Source | None = None) -> Track:
    """The track of a validated track file ``cfg`` (read from ``path``), as ``lap`` drives it.

    Also checks the lap settings that need the file or the track: an empty ``qss.speeds`` is
    an error (it would silently become the default speeds), ``sectors`` must lie inside the
    lap (:func:`lsd_ocp.config.lap.check_sectors`), and so must the start of every friction
    sector (one beyond the end would silently change nothing).

    Raises
    ------
    InputError
        Naming the YAML file holding the key (the track file or its source file) and the key.
    """
    speeds = cfg.qss.speeds
    if speeds is not None and len(speeds) == 0:
        raise located(
            path, ("qss", "speeds"),
            "expected a list of increasing speeds in m/s for the GG-V map, got an empty list "
            "(leave the key out for the default speeds)", src,
        )
    track = build_source_track(path, cfg.source, cfg.name, src=src)
    check_sectors(getattr(cfg, "sectors", None), track.length, path)
    if isinstance(cfg.friction, list):
        for i, sec in enumerate(cfg.friction):
            if sec.from_m >= track.length:
                raise located(
                    path, ("friction", i, "from_m"),
                    f"expected a sector that starts on the track, before its end at "
                    f"{track.length:.6g} m (the centreline length), got {sec.from_m:g} m", src,
                )
    return track


def build_source_track(
    path: str | Path,
    source: Any,
    name: str,
    prefix: tuple[str, ...] = ("source",),
    src: Source | None = None,
) -> Track:
    """``source.build(name)``, its errors located at ``prefix + (key,)`` of the file ``path``."""
    try:
        return source.build(name)
    except TrackError as exc:
        key = exc.key or _DATA_KEY.get(source.type, "file")
        if key in ("width_left", "width_right") and getattr(source, "width", None):
            key = "width"
        msg = str(exc)
        if msg.startswith(f"{name}: "):  # the track name: the file says it better
            msg = msg[len(name) + 2 :]
        raise located(path, (*prefix, key), msg, src) from None


def track_method(path: str | Path) -> str:
    """The method a track file asks for (``qss`` or ``transient``)."""
    cfg, _ = load_lap_config(path)
    return cfg.method
