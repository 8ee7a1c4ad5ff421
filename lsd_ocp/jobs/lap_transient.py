"""``lsd-ocp lap --method transient``: the minimum-time OCP of thesis Chapter 7 on a track file.

Steps: load the track file (:func:`lsd_ocp.config.track_file.load_lap_config`), solve the
transient problem of the differential mode (:func:`lsd_ocp.ocp.strategy.solve_lap`: model,
initial guess, mesh sequence or locked warm start, IPOPT with the optional friction /
``eps_dw`` homotopy), then write the HDF5 group ``lap`` and the PNGs.
A failed solve still writes its file (``converged = False``) and then raises
:class:`~lsd_ocp.errors.SolverError`; every file is written atomically, so an interrupted run
leaves no partial file."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp import results
from lsd_ocp.errors import InputError, SolverError

__all__ = ["TransientJob", "check_mesh_step", "run_transient"]

_MODE_WORDS = ("open", "locked", "optimal")


@dataclass
class TransientJob:
    """What one transient run produced."""

    name: str
    lap_time: float
    converged: bool
    ipopt_status: str
    iterations: int
    build_time: float
    solve_time: float
    n_variables: int
    n_constraints: int
    files: list[Path] = field(default_factory=list)
    result: Any = None


def check_mesh_step(path: str | Path, track: Any, st: Any, from_file: bool = True) -> None:
    """The OCP's final mesh step may turn the heading by at most ``track.MAX_STEP_TURN`` in
    the tightest bend, as the track grid may (a coarser mesh steps over the bend); the error
    names ``transient.step`` of the track file.  The coarser warm-start levels are exempt."""
    import numpy as np

    from lsd_ocp.config.track_file import located as _located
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
        raise _located(path, ("transient", "step"), msg)
    raise InputError(f"{path}: transient.step: {msg}")


def run_transient(
    path: str | Path,
    *,
    diff: str | Path | None = None,
    friction: float | None = None,
    output: Path | None = None,
    progress: Callable[[str], None] | None = None,
    settings: Any = None,
) -> TransientJob:
    """Solve the transient minimum-time problem of a track file and write its results.

    Parameters
    ----------
    path : str or Path
        Track file (``LapConfig``).
    diff : {"open", "locked", "optimal"} or path, optional
        Differential mode, or a differential YAML file (then passive with that model, or the
        exact open / locked forms for ``type: open`` / ``type: locked``).  Default: the track
        file's ``transient.diff`` setting.
    friction : float, optional
        Road friction scale λμ (Sec 7.3.1); default: the track file's ``friction``.
    output : Path, optional
        HDF5 file; default ``results/<name>_transient_<mode>.h5``.  PNGs are written beside it.
    progress : callable, optional
        Receives one-line progress messages.
    settings : TransientSettings, optional
        Replaces the track file's ``transient:`` section (default: that section).

    Returns
    -------
    TransientJob

    Raises
    ------
    SolverError
        IPOPT did not converge (raised after the file, marked unconverged, is written).
    """
    from lsd_ocp.config.ocp import TransientSettings
    from lsd_ocp.config.track_file import build_lap_track, load_lap_config
    from lsd_ocp.jobs.common import check_outputs, default_output
    from lsd_ocp.ocp import plots as ocp_plots
    from lsd_ocp.ocp.result import GROUP
    from lsd_ocp.ocp.strategy import resolve_mode, solve_lap

    mode_word = str(diff) if diff is not None and str(diff) in _MODE_WORDS else None
    diff_file = None if (diff is None or mode_word is not None) else diff
    cfg, text = load_lap_config(path, diff=diff_file, friction=friction)
    st = settings if settings is not None else (
        getattr(cfg, "transient", None) or TransientSettings()
    )
    if mode_word is not None:
        st = st.model_copy(update={"diff": mode_word})
    elif diff_file is not None:
        st = st.model_copy(update={"diff": "car"})
    mode = resolve_mode(st.diff, cfg.vehicle.differential.type)
    out = Path(output) if output is not None else (
        default_output(cfg.name, f"_transient_{mode}.h5", "track")
    )
    check_outputs(out, [Path(f"{out.with_suffix('')}_{k}.png") for k in ("map", "traces", "wear")],
                  inputs=[path, diff_file])
    track = build_lap_track(path, cfg)
    check_mesh_step(path, track, st, settings is None)
    try:
        result, problem, build_time = solve_lap(cfg.vehicle, track, st, mode=mode,
                                                friction=cfg.friction, progress=progress)
    except InputError as exc:  # a setting of the track file's transient section
        raise InputError(f"{path}: {exc}") from None
    variables, gattrs = result.to_group()
    rf = results.ResultFile(
        kind="lap",
        groups={GROUP: variables},
        group_attrs={GROUP: gattrs},
        attrs={"config_yaml": text, "config_file": str(path), "name": cfg.name,
               "differential": cfg.vehicle.differential.type, "mode": mode,
               "transient_settings": st.model_dump_json()},
    )
    job = TransientJob(
        name=cfg.name, lap_time=result.lap_time, converged=result.converged,
        ipopt_status=result.ipopt_status, iterations=result.iterations, build_time=build_time,
        solve_time=result.solve_time, n_variables=problem.n_variables,
        n_constraints=problem.n_constraints, result=result,
    )
    job.files.append(results.write(out, rf))
    title = f"{cfg.name}: {mode} differential, {result.lap_time:.3f} s"
    if not result.converged:
        title += f" (NOT converged: {result.ipopt_status})"
    stem = out.with_suffix("")
    job.files.append(ocp_plots.track_map([result], track, Path(f"{stem}_map.png"), title))
    job.files.append(ocp_plots.traces([result], Path(f"{stem}_traces.png"), title))
    job.files.append(ocp_plots.wear([result], Path(f"{stem}_wear.png"), title))
    if not result.converged:
        raise SolverError(
            f"{cfg.name}: IPOPT did not converge ({result.ipopt_status}, "
            f"{result.iterations} iterations); wrote {out} marked unconverged"
        )
    return job
