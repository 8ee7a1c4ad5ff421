"""``lsd-ocp lap --method transient``: the minimum-time OCP of thesis Chapter 7 on a track file.

Steps: load the track file (:func:`lsd_ocp.config.track_file.load_lap_config`, with ``--diff``
and ``--friction``), check the outputs, build the geometry, solve with the study API
(:func:`lsd_ocp.api.lap.min_time_lap`: the strategy of :func:`lsd_ocp.ocp.strategy.solve_lap`,
model, initial guess, mesh sequence or locked warm start, IPOPT with the optional friction /
``eps_dw`` homotopy), then write the HDF5 group ``lap`` and the PNGs.
A failed solve still writes its file (``converged = False``) and then raises
:class:`~lsd_ocp.errors.SolverError`; every file is written atomically, so an interrupted run
leaves no partial file."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.errors import SolverError

__all__ = ["TransientJob", "run_transient"]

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
    lap: Any = None
    sensitivities: Any = None


def run_transient(
    path: str | Path,
    *,
    diff: str | Path | None = None,
    friction: float | None = None,
    output: Path | None = None,
    progress: Callable[[str], None] | None = None,
    settings: Any = None,
    sensitivities: bool | list[str] | tuple[str, ...] | None = None,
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
    sensitivities : bool or list of str, optional
        True: the lap-time sensitivities to every named parameter, a list: to those
        (:meth:`lsd_ocp.api.lap.Lap.sensitivities`), stored as the HDF5 group
        ``sensitivities`` and drawn as ``<stem>_sensitivities.png``; an unknown key raises
        InputError before the solve.  Not computed for an unconverged lap.

    Returns
    -------
    TransientJob

    Raises
    ------
    SolverError
        IPOPT did not converge (raised after the file, marked unconverged, is written).
    """
    from lsd_ocp.api.lap import lap_settings, min_time_lap
    from lsd_ocp.api.track import Track
    from lsd_ocp.config.track_file import build_lap_track, load_lap_config
    from lsd_ocp.jobs.common import check_outputs, default_output
    from lsd_ocp.ocp.sensitivity import check_keys, known_keys
    from lsd_ocp.ocp.strategy import resolve_mode

    sens_keys = None
    if sensitivities is not None and sensitivities is not False:
        sens_keys = check_keys(None if sensitivities is True else sensitivities, known_keys())
    mode_word = str(diff) if diff is not None and str(diff) in _MODE_WORDS else None
    diff_file = None if (diff is None or mode_word is not None) else diff
    cfg, text = load_lap_config(path, diff=diff_file, friction=friction)
    # the differential file is in the car now: its mode is the car's ("car")
    api_diff = mode_word if mode_word is not None else ("car" if diff_file is not None else None)
    st = lap_settings(cfg, path, diff=api_diff, settings=settings)
    mode = resolve_mode(st.diff, cfg.vehicle.differential.type)
    out = Path(output) if output is not None else (
        default_output(cfg.name, f"_transient_{mode}.h5", "track")
    )
    pngs = ("map", "traces", "wear", "mesh") + (("sensitivities",) if sens_keys else ())
    check_outputs(out, [Path(f"{out.with_suffix('')}_{k}.png") for k in pngs],
                  inputs=[path, diff_file])
    track = Track(cfg, build_lap_track(path, cfg), text, Path(path))
    lap = min_time_lap(track, diff=api_diff, settings=settings, progress=progress, check=False)
    job = TransientJob(
        name=cfg.name, lap_time=lap.lap_time, converged=lap.converged,
        ipopt_status=lap.ipopt_status, iterations=lap.iterations, build_time=lap.build_time,
        solve_time=lap.solve_time, n_variables=lap.n_variables,
        n_constraints=lap.n_constraints, result=lap.result, lap=lap,
    )
    if sens_keys and lap.converged:  # written with the lap (group and PNG)
        # without KEYs: every named parameter of this lap's problem (its mode and diff type)
        job.sensitivities = lap.sensitivities(None if sensitivities is True else list(sens_keys))
    job.files.append(lap.to_hdf5(out))
    job.files.extend(lap.save_plots(out.with_suffix("")))
    if not lap.converged:
        raise SolverError(
            f"{cfg.name}: IPOPT did not converge ({lap.ipopt_status}, "
            f"{lap.iterations} iterations); wrote {out} marked unconverged", result=lap
        )
    return job
