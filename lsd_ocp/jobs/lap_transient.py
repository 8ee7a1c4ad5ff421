"""``lsd-ocp lap --method transient``: the minimum-time OCP of thesis Chapter 7 on a track file.

Steps: load the track file (:func:`lsd_ocp.jobs.lap.load_lap_config`), build the Chapter 7
model for the differential mode, take the initial guess (QSS lap or point-mass profile),
transcribe (:mod:`lsd_ocp.ocp.problem`), solve with IPOPT (:mod:`lsd_ocp.ocp.solve`, with the
optional friction / ``eps_dw`` homotopy), then write the HDF5 group ``lap`` and the PNGs.
A failed solve still writes its file (``converged = False``) and then raises
:class:`~lsd_ocp.errors.SolverError`; every file is written atomically, so an interrupted run
leaves no partial file.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.errors import InputError, SolverError

__all__ = ["TransientJob", "resolve_mode", "run_transient", "solve_transient"]

_MODE_WORDS = ("open", "locked", "optimal")
_MODEL_CACHE: dict[tuple, Any] = {}
#: The last locked solution per (car, track, settings, friction): the optimal mode's warm
#: start, reused when the same locked problem was solved before in this process.
_SOLUTION_CACHE: dict[tuple, tuple] = {}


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


def resolve_mode(setting: str, diff_type: str) -> str:
    """The OCP mode from the ``diff`` setting and the car's differential type."""
    if setting != "car":
        return setting
    if diff_type in ("open", "locked"):
        return diff_type
    return "passive"


def _models(car: Any, mode: str, settings: Any) -> Any:
    """The OCP model for ``car`` and ``mode`` (cached within the process)."""
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.transient import build_transient_vehicle
    from lsd_ocp.models.tyre import build_tyre_function
    from lsd_ocp.ocp.problem import build_ocp_model

    backend = _backend(settings)
    key = (car.model_dump_json(), mode, settings.max_bias, settings.max_wheel_torque,
           settings.min_speed, settings.clutch_law, backend == "jit")
    hit = _MODEL_CACHE.get(key)
    if hit is not None:
        return hit
    tm = build_transient_vehicle(car, build_tyre_function(car.tyre))
    diff = build_differential(car.differential, dynamic=True) if mode == "passive" else None
    try:
        model = build_ocp_model(tm, mode, settings, diff, jit=backend == "jit")
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if len(_MODEL_CACHE) > 8:
        _MODEL_CACHE.clear()
    _MODEL_CACHE[key] = model
    return model


def _backend(settings: Any) -> str:
    """The evaluation back end of ``settings.derivatives`` (:mod:`lsd_ocp.ocp.backend`)."""
    from lsd_ocp.ocp.backend import resolve

    try:
        return resolve(settings.derivatives)
    except ValueError as exc:
        raise InputError(f"transient.{exc}") from None


def solve_transient(car: Any, track: Any, settings: Any, *, mode: str, friction: float = 1.0,
                    progress: Callable[[str], None] | None = None):
    """Build and solve one transient problem; returns ``(result, problem, build_time)``.

    ``mode`` is ``open``, ``locked``, ``optimal`` or ``passive`` (the car's differential
    model).  In the optimal mode with ``warm_start: locked`` the locked problem is solved
    first and its solution starts the optimal one (its build and solve times are included).
    Nothing is written and nothing is raised on solver failure.
    """
    from lsd_ocp.ocp.solve import check_linear_solver

    try:
        check_linear_solver(settings.ipopt)
    except ValueError as exc:
        raise InputError(f"transient.{exc}") from None
    result, problem, _, build_time = _solve(car, track, settings, mode, friction,
                                            progress or (lambda _msg: None))
    return result, problem, build_time


def _solution_key(car: Any, track: Any, settings: Any, mode: str, friction: float) -> tuple:
    # the locked problem does not depend on the car's differential or the diff setting
    car_json = json.dumps(car.model_dump(mode="json", exclude={"differential"}), sort_keys=True)
    st_json = settings.model_copy(update={"diff": "locked"}).model_dump_json()
    return (car_json, track.name, float(track.length), bool(track.closed),
            float(track.kappa.sum()), st_json, mode, float(friction))


def _solve(car: Any, track: Any, settings: Any, mode: str, friction: float,
           say: Callable[[str], None]) -> tuple:
    from lsd_ocp.ocp.guess import (
        guess_from_mesh,
        guess_from_profile,
        guess_from_solution,
        qss_profile,
        simple_profile,
    )
    from lsd_ocp.ocp.problem import build_problem, mesh
    from lsd_ocp.ocp.result import make_result
    from lsd_ocp.ocp.solve import build_solver, solve
    from lsd_ocp.ocp.warm import transfer_multipliers

    if mode == "locked":
        hit = _SOLUTION_CACHE.get(_solution_key(car, track, settings, mode, friction))
        if hit is not None:
            say("locked solution reused from this process")
            return hit
    t0 = time.perf_counter()
    pre_iter, pre_time, pre_build = 0, 0.0, 0.0
    model = _models(car, mode, settings)
    s_nodes, s_c, _ = mesh(track, settings)
    source = settings.guess
    prof = None
    if source in ("qss", "qss_line"):
        try:
            prof = qss_profile(track, car, friction, on_line=source == "qss_line")
        except Exception as exc:  # the QSS map is only a guess: fall back, and say so
            say(f"QSS guess failed ({exc}); using the point-mass profile")
            source = "simple"
    if prof is None:
        prof = simple_profile(track, car, friction)
    guess = guess_from_profile(model, prof, track, s_nodes, s_c)
    warm = None  # (problem, outcome) of a converged solve whose multipliers start this one
    sequence = settings.coarse_steps(bool(track.closed))
    if sequence:
        coarse = settings.model_copy(update={"step": sequence[-1],
                                             "mesh_sequence": sequence[:-1]})
        say(f"{mode}: solving on a {sequence[-1]:g} m mesh first (mesh sequence)")
        cres, cprob, cout, cbuild = _solve(car, track, coarse, mode, friction, say)
        pre_iter, pre_time, pre_build = cres.iterations, cres.solve_time, cbuild
        if cres.converged:
            guess = guess_from_mesh(cprob, cout.v, s_nodes, s_c, cres.lap_time)
            source = f"{sequence[-1]:g} m solution"
            warm = (cprob, cout)
        t0 = time.perf_counter()
    elif mode in ("optimal", "passive") and settings.warm_start == "locked":
        say(f"{mode} differential: solving the locked axle first (warm start)")
        key = _solution_key(car, track, settings, "locked", friction)
        hit = _SOLUTION_CACHE.get(key)
        if hit is None:
            hit = _solve(car, track, settings, "locked", friction, say)
        else:
            say("locked solution reused from this process")
        lres, lprob, lout, lbuild = hit
        pre_iter, pre_time, pre_build = lres.iterations, lres.solve_time, lbuild
        if lres.converged:
            Zn, Zc, W = (np.array(a, dtype=float) for a in lprob.unpack(lout.v))
            d = lprob.colloc.degree
            Tc = np.array(lprob.model.outputs.map(Zc.shape[1])(
                Zc, np.repeat(W, d, axis=1), track.kappa_at(lprob.s_colloc.ravel())[None, :],
                lprob.p0[:2])[1], dtype=float).ravel()
            guess = {**guess_from_solution(model, lprob.model, Zn, Zc, W, lres["T_bias"], Tc,
                                           settings.eps_dw, settings.clutch_law == "stick_slip"),
                     "time": lres.lap_time}
            source = "locked solution"
            warm = (lprob, lout)
        t0 = time.perf_counter()
    start_friction = settings.homotopy_friction[0] if settings.homotopy_friction else friction
    problem = build_problem(model, track, settings, guess, friction=start_friction)
    say(f"{mode}: NLP of {problem.n_variables} variables, {problem.n_constraints} constraints")
    backend = _backend(settings)
    expand = backend == "expand"
    _, solver_build = build_solver(problem, settings.ipopt, expand=expand, warm=warm is not None)
    build_time = time.perf_counter() - t0 + pre_build
    steps: list[tuple[float, float]] = [(f, settings.eps_dw) for f in settings.homotopy_friction]
    if mode == "optimal":
        steps += [(friction, e) for e in settings.homotopy_eps_dw]
    steps.append((friction, settings.eps_dw))
    x0, lam_x, lam_g = None, None, None
    if warm is not None:
        x0 = problem.x0
        lam_x, lam_g = transfer_multipliers(warm[0], warm[1].lam_x, warm[1].lam_g, problem)
    total_iter, total_time, outcome = pre_iter, pre_time, None
    warm_failed = False
    for k, (fr, eps) in enumerate(steps):
        problem.set_parameters(friction=fr, eps_dw=eps)
        outcome = solve(problem, settings.ipopt, x0=x0, lam_x0=lam_x, lam_g0=lam_g,
                        expand=expand, warm=lam_x is not None)
        total_iter += outcome.iterations
        total_time += outcome.solve_time
        say(f"{mode} step {k + 1}/{len(steps)} (friction {fr:g}, eps_dw {eps:g}): "
            f"{outcome.status}, {outcome.iterations} iterations, {outcome.solve_time:.1f} s")
        if not outcome.converged and lam_x is not None:
            # a primal-dual warm start that fails is retried cold from the same primal point
            warm_failed = True
            say(f"{mode}: the warm start did not converge ({outcome.status}); solving again "
                "from the same point with IPOPT's default start")
            outcome = solve(problem, settings.ipopt, x0=x0, expand=expand)
            total_iter += outcome.iterations
            total_time += outcome.solve_time
            say(f"{mode} step {k + 1}/{len(steps)} (cold): {outcome.status}, "
                f"{outcome.iterations} iterations, {outcome.solve_time:.1f} s")
        x0, lam_x, lam_g = outcome.v, outcome.lam_x, outcome.lam_g
    assert outcome is not None
    result = make_result(problem, outcome.v, {
        "converged": outcome.converged, "status": outcome.status, "iterations": total_iter,
        "solve_time": total_time,
        "attrs": {"build_time": build_time, "solver_build_time": solver_build,
                  "derivatives": backend, "threads": int(settings.threads),
                  "guess": source, "guess_time": float(guess["time"]),
                  "homotopy_steps": len(steps),
                  "warm_start": "none" if warm is None else source,
                  "stage_iterations": total_iter - pre_iter,
                  "warm_start_failed": warm_failed,
                  **{f"ipopt_{k}": v for k, v in outcome.stats.items()
                     if k.startswith(("t_wall_", "n_call_"))}},
    }, track)
    if mode == "locked" and outcome.converged:
        _SOLUTION_CACHE.clear()
        _SOLUTION_CACHE[_solution_key(car, track, settings, mode, friction)] = (
            result, problem, outcome, build_time)
    return result, problem, outcome, build_time


def check_mesh_step(path: str | Path, track: Any, st: Any, from_file: bool = True) -> None:
    """The OCP's final mesh step may turn the heading by at most ``track.MAX_STEP_TURN`` in
    the tightest bend, as the track grid may (a coarser mesh steps over the bend); the error
    names ``transient.step`` of the track file.  The coarser warm-start levels are exempt."""
    import numpy as np

    from lsd_ocp.jobs.lap import _located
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
        Road friction scale lambda_mu (Sec 7.3.1); default: the track file's ``friction``.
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
    from lsd_ocp.jobs.common import check_outputs, default_output
    from lsd_ocp.jobs.lap import build_lap_track, load_lap_config
    from lsd_ocp.ocp import plots as ocp_plots
    from lsd_ocp.ocp.result import GROUP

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
        result, problem, build_time = solve_transient(cfg.vehicle, track, st, mode=mode,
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
