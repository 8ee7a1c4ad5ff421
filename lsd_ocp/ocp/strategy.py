"""How one transient minimum-time problem is solved: the strategy around the NLP.

:func:`solve_lap` builds (or takes from :data:`lsd_ocp.cache.CACHE`) the Chapter 7 OCP model
of the differential mode, takes the initial guess (QSS lap or point-mass profile,
:mod:`lsd_ocp.ocp.guess`), transcribes (:mod:`lsd_ocp.ocp.problem`) and solves with IPOPT
(:mod:`lsd_ocp.ocp.solve`).  Around that single solve:

* **error-controlled mesh** (``settings.adaptive``: ``accuracy`` set, ``step`` not, the
  default): the coarsest mesh level is solved (with the locked warm start below), the lap-time
  error of each interval is estimated (:func:`~lsd_ocp.ocp.mesh.interval_errors`), the mesh is
  split and merged (:func:`~lsd_ocp.ocp.mesh.refine_edges`) and solved again from the
  interpolated solution and its multipliers, until the estimated error (the larger of the
  mesh's own estimate and the lap-time change from the previous mesh; never the first mesh)
  is below ``accuracy`` times the lap time or ``mesh_stages`` refined meshes were solved
  (``accuracy_met``);
* **mesh sequence** (``settings.coarse_steps``, a fixed ``step``): the problem is first
  solved on the coarser meshes, coarsest first, and each converged solution is interpolated
  onto the next mesh (:func:`~lsd_ocp.ocp.guess.guess_from_mesh`) with its multipliers
  (:func:`~lsd_ocp.ocp.warm.transfer_multipliers`) as a primal-dual warm start;
* **locked warm start** (optimal or passive mode with ``warm_start: locked``): the exactly
  locked axle is solved first and its solution, mapped onto the differential's states
  (:func:`~lsd_ocp.ocp.guess.guess_from_solution`), starts the problem;
* **homotopy**: the ``homotopy_friction`` steps, then (optimal mode) the ``homotopy_eps_dw``
  steps, then the target ``(friction, eps_dw)``, each started from the last;
* **cold retry**: a primal-dual warm start that does not converge is solved again from the
  same primal point with IPOPT's default start;
* **reuse**: the OCP model per car, mode and settings (namespace ``ocp_model``) and the last
  converged locked solution (namespace ``locked_solution``) are kept in the process, as are
  the NLP graphs and IPOPT solvers per mesh structure (``ocp_nlp``, ``ocp_solver``), so a
  second solve of the same car re-solves the built solver.

Nothing is written here and a solver failure is not raised: the result says ``converged``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from lsd_ocp.cache import CACHE
from lsd_ocp.errors import InputError

if TYPE_CHECKING:
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.ocp import TransientSettings
    from lsd_ocp.ocp.problem import OcpModel, OcpProblem
    from lsd_ocp.ocp.result import TransientResult
    from lsd_ocp.track import Track

__all__ = ["StrategyOutcome", "derivative_backend", "ocp_model", "resolve_mode", "solve_lap",
           "solve_lap_outcome"]


class StrategyOutcome(NamedTuple):
    """What :func:`solve_lap` returns (also unpacks as ``result, problem, build_time``).

    Attributes
    ----------
    result : TransientResult
        The solution on the final mesh (``converged`` False if IPOPT failed).
    problem : OcpProblem
        The final problem (``n_variables``, ``n_constraints``, parameters).
    build_time : float
        Wall time of building the model, guess, NLP and solver [s], including that of the
        coarser meshes or the locked warm start solved first.
    """

    result: TransientResult
    problem: OcpProblem
    build_time: float


def resolve_mode(setting: str, diff_type: str) -> str:
    """The OCP mode from the ``diff`` setting and the car's differential type."""
    if setting != "car":
        return setting
    if diff_type in ("open", "locked"):
        return diff_type
    return "passive"


def derivative_backend(settings: TransientSettings) -> str:
    """The evaluation back end of ``settings.derivatives`` (:mod:`lsd_ocp.ocp.backend`); an
    unusable setting raises :class:`~lsd_ocp.errors.InputError` naming
    ``transient.derivatives``."""
    from lsd_ocp.ocp.backend import resolve

    try:
        return resolve(settings.derivatives)
    except ValueError as exc:
        raise InputError(f"transient.{exc}") from None


def ocp_model(car: CarConfig, mode: str, settings: TransientSettings) -> OcpModel:
    """The OCP model for ``car`` and ``mode`` (namespace ``ocp_model`` of the cache), keyed by
    the car without its named parameters (:mod:`lsd_ocp.ocp.car_parameters`): a cached model
    is rebound to ``car`` and re-solved with its values, not rebuilt."""
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.transient import build_transient_vehicle
    from lsd_ocp.models.tyre import build_tyre_function
    from lsd_ocp.ocp.car_parameters import bind, model_fields, structure_key
    from lsd_ocp.ocp.problem import build_ocp_model

    backend = derivative_backend(settings)
    key = (structure_key(car, mode), mode, settings.max_bias, settings.max_wheel_torque,
           settings.min_speed, settings.clutch_law, backend == "jit")
    hit = CACHE.get("ocp_model", key)
    if hit is not None:
        return bind(hit, car)
    v_fields, d_fields = model_fields(car, mode)
    tm = build_transient_vehicle(car, build_tyre_function(car.tyre), parameters=v_fields)
    diff = (build_differential(car.differential, dynamic=True, parameters=d_fields)
            if mode == "passive" else None)
    try:
        model = build_ocp_model(tm, mode, settings, diff, jit=backend == "jit")
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return CACHE.put("ocp_model", key, model)


def solve_lap(car: CarConfig, track: Track, settings: TransientSettings, *, mode: str,
              friction: float = 1.0,
              progress: Callable[[str], None] | None = None) -> StrategyOutcome:
    """Build and solve one transient minimum-time problem (see the module docstring).

    Parameters
    ----------
    car : CarConfig
        The car (its differential is used in the passive mode).
    track : Track
        Open or closed track.
    settings : TransientSettings
        The ``transient:`` settings.
    mode : {"open", "locked", "optimal", "passive"}
        Differential mode (:func:`resolve_mode` maps a ``diff`` setting onto it).  In the
        optimal (passive) mode with ``warm_start: locked`` the locked problem is solved first
        and its solution starts this one (its build and solve times are included).
    friction : float
        Road friction scale λμ (Sec 7.3.1).
    progress : callable, optional
        Receives one-line progress messages.

    Returns
    -------
    StrategyOutcome

    Raises
    ------
    InputError
        A setting cannot be used here (``transient.ipopt.linear_solver``,
        ``transient.derivatives``, or a differential the mode cannot take).
    """
    result, problem, _outcome, build_time = solve_lap_outcome(
        car, track, settings, mode=mode, friction=friction, progress=progress)
    return StrategyOutcome(result, problem, build_time)


def solve_lap_outcome(car: CarConfig, track: Track, settings: TransientSettings, *, mode: str,
                      friction: float = 1.0, progress: Callable[[str], None] | None = None
                      ) -> tuple:
    """:func:`solve_lap` that also hands back the final IPOPT outcome (for the KKT point of
    :mod:`lsd_ocp.ocp.sensitivity`): ``(result, problem, outcome, build_time)``."""
    from lsd_ocp.ocp.solve import check_linear_solver

    try:
        check_linear_solver(settings.ipopt)
    except ValueError as exc:
        raise InputError(f"transient.{exc}") from None
    say = progress or (lambda _msg: None)
    if settings.adaptive:
        return _solve_adaptive(car, track, settings, mode, friction, say)
    result, problem, outcome, build_time = _solve(car, track, settings, mode, friction, say)
    row = {**_stage_row(result, None), "iterations": int(result.iterations),
           "solve_time": float(result.solve_time)}  # one row: all its solves
    _attach_mesh(result, problem, outcome, track, None, [row])
    return result, problem, outcome, build_time


def _stage_row(result: Any, estimate: float | None) -> dict:
    """One row of the mesh-stage table of a result."""
    return {"intervals": int(result.attrs.get("intervals", 0)),
            "iterations": int(result.attrs.get("stage_iterations", result.iterations)),
            "solve_time": float(result.attrs.get("stage_solve_time", result.solve_time)),
            "lap_time": float(result.lap_time),
            "estimated_error": float("nan") if estimate is None else float(estimate),
            "converged": bool(result.converged)}


def _attach_mesh(result: Any, problem: Any, outcome: Any, track: Any, accuracy: float | None,
                 stages: list[dict], error: Any = None, estimate: float | None = None) -> Any:
    """Store the final mesh, its error estimate and the mesh stages in ``result`` (arrays
    ``mesh_edges``, ``interval_error``, ``stage_*``; attributes ``estimated_error`` (``estimate``,
    default the final mesh's own estimate), and for an accuracy-driven mesh ``accuracy`` and
    ``accuracy_met``)."""
    from lsd_ocp import results
    from lsd_ocp.ocp.mesh import interval_errors

    if error is None and outcome is not None and outcome.lam_g is not None:
        error = interval_errors(problem, outcome.v, outcome.lam_g, track)
    V = results.Var
    arr = result.arrays
    arr["mesh_edges"] = V(np.asarray(problem.s_nodes, dtype=float), "m", ("mesh_node",),
                          "interval edges of the final mesh")
    if error is not None:
        arr["interval_error"] = V(error.eta, "s", ("interval",),
                                  "refinement indicator of each interval: its share of the "
                                  "estimated lap-time error (ocp/mesh.py)")
        if estimate is None:
            estimate = float(error.total)
            stages[-1]["estimated_error"] = estimate
    units = {"intervals": "1", "iterations": "1", "solve_time": "s", "lap_time": "s",
             "estimated_error": "s", "converged": "1", "check": "1"}
    for k, unit in units.items():
        data = np.array([row.get(k, False) for row in stages])
        flag = k in ("converged", "check")
        arr[f"stage_{k}"] = V(data.astype(np.int8) if flag else data, unit, ("mesh_stage",),
                              "1: the check of a candidate mesh on its halved mesh"
                              if k == "check" else f"{k.replace('_', ' ')} of each mesh stage")
    est = float(estimate) if estimate is not None else float("nan")
    result.attrs["estimated_error"] = est
    result.attrs["mesh"] = "adaptive" if accuracy is not None else "uniform"
    if accuracy is not None:
        result.attrs["accuracy"] = float(accuracy)
        result.attrs["accuracy_met"] = bool(est <= accuracy * result.lap_time)
    return result


def _solve_adaptive(car: Any, track: Any, settings: Any, mode: str, friction: float,
                    say: Callable[[str], None]) -> tuple:
    """The error-controlled mesh (module docstring): ``(result, problem, outcome,
    build_time)``."""
    from lsd_ocp.config.ocp import AUTO_MESH_LEVELS
    from lsd_ocp.ocp.guess import guess_from_mesh
    from lsd_ocp.ocp.mesh import interval_errors, refine_edges
    from lsd_ocp.ocp.problem import build_problem, mesh
    from lsd_ocp.ocp.result import make_result
    from lsd_ocp.ocp.solve import build_solver, solve
    from lsd_ocp.ocp.warm import transfer_multipliers
    from lsd_ocp.track import MAX_STEP_TURN

    start = AUTO_MESH_LEVELS[bool(track.closed)][0]
    first = settings.model_copy(update={"step": start, "mesh_sequence": [], "accuracy": None})
    say(f"{mode}: error-controlled mesh to a relative lap-time accuracy of "
        f"{settings.accuracy:g}, starting from {start:g} m")
    res, prob, out, build = _solve(car, track, first, mode, friction, say)
    first_attrs = {k: res.attrs[k] for k in ("derivatives", "threads", "guess", "guess_time",
                                             "homotopy_steps") if k in res.attrs}
    err = interval_errors(prob, out.v, out.lam_g, track)
    estimate = float(err.total)  # a first mesh is never accepted (ocp/mesh.py)
    stages = [{**_stage_row(res, estimate), "check": False}]
    stages[0]["iterations"] = int(res.iterations)  # the coarse stage with its warm starts
    stages[0]["solve_time"] = float(res.solve_time)
    total_iter, total_time = res.iterations, res.solve_time
    backend = derivative_backend(settings)
    expand = backend == "expand"
    T_nom = prob.parameter("nominal_time")
    failed = verified = False
    for stage in range(1, settings.mesh_stages + 1):
        tol = settings.accuracy * res.lap_time
        say(f"{mode}: mesh stage {stage - 1}: {prob.N} intervals, lap time {res.lap_time:.6f} s, "
            f"estimated error {estimate:.3g} s (tolerance {tol:.3g} s)")
        if not res.converged or verified:
            break
        check = stage > 1 and estimate <= tol  # a candidate: verify it on the halved mesh
        if check:
            e = np.asarray(prob.s_nodes, dtype=float)
            edges = np.sort(np.r_[e, 0.5 * (e[:-1] + e[1:])])
            say(f"{mode}: the estimate is below the tolerance; checking on the mesh with every "
                f"interval halved ({2 * prob.N} intervals)")
        else:
            edges = refine_edges(prob.s_nodes, err.eta, max_step=start,
                                 kappa=track.kappa_at, max_turn=MAX_STEP_TURN)
        s_nodes, s_c, _ = mesh(track, settings, edges)
        guess = guess_from_mesh(prob, out.v, s_nodes, s_c, res.lap_time)
        t0 = time.perf_counter()
        nprob = build_problem(prob.model, track, settings, guess, friction=friction, edges=edges)
        nprob.set_parameters(nominal_time=T_nom)  # one objective scale for every stage
        _, solver_build = build_solver(nprob, settings.ipopt, expand=expand, warm=True)
        build += time.perf_counter() - t0
        lam_x, lam_g = transfer_multipliers(prob, out.lam_x, out.lam_g, nprob)
        nout = solve(nprob, settings.ipopt, x0=nprob.x0, lam_x0=lam_x, lam_g0=lam_g,
                     expand=expand, warm=True)
        iters, stime = nout.iterations, nout.solve_time
        if not nout.converged:
            failed = True
            say(f"{mode}: the warm start did not converge ({nout.status}); solving again "
                "from the same point with IPOPT's default start")
            nout = solve(nprob, settings.ipopt, x0=nprob.x0, expand=expand)
            iters, stime = iters + nout.iterations, stime + nout.solve_time
        total_iter += iters
        total_time += stime
        say(f"{mode}: mesh stage {stage} ({nprob.N} intervals): {nout.status}, {iters} "
            f"iterations, {stime:.1f} s")
        attrs = {**first_attrs, "build_time": build, "solver_build_time": solver_build,
                 "warm_start": f"mesh stage {stage - 1}", "stage_iterations": iters,
                 "stage_solve_time": stime, "warm_start_failed": failed,
                 **{f"ipopt_{k}": v for k, v in nout.stats.items()
                    if k.startswith(("t_wall_", "n_call_"))}}
        res = make_result(nprob, nout.v, {
            "converged": nout.converged, "status": nout.status, "iterations": total_iter,
            "solve_time": total_time, "attrs": attrs}, track)
        prob, out = nprob, nout
        err = interval_errors(prob, out.v, out.lam_g, track)
        # the larger of the mesh's own estimate and the change from the previous mesh
        change = abs(res.lap_time - stages[-1]["lap_time"])
        estimate = max(float(err.total), change)
        verified = check and res.converged and estimate <= settings.accuracy * res.lap_time
        stages.append({**_stage_row(res, estimate), "check": check})
    met = verified
    if res.converged and not met:
        say(f"{mode}: the estimated lap-time error {estimate:.3g} s is still above the "
            f"tolerance after {settings.mesh_stages} refined meshes (mesh_stages)")
    _attach_mesh(res, prob, out, track, settings.accuracy, stages, err, estimate)
    res.attrs["accuracy_met"] = bool(met)
    res.attrs["mesh_stages"] = len(stages)
    return res, prob, out, build


def _solution_key(car: Any, track: Any, settings: Any, mode: str, friction: float) -> tuple:
    # the locked problem does not depend on the car's differential or the diff setting
    car_json = json.dumps(car.model_dump(mode="json", exclude={"differential"}), sort_keys=True)
    st_json = settings.model_copy(update={"diff": "locked"}).model_dump_json()
    return (car_json, track.name, float(track.length), bool(track.closed),
            float(track.kappa.sum()), track.friction_at(track.s).tobytes(), st_json, mode,
            float(friction))


def _solve(car: Any, track: Any, settings: Any, mode: str, friction: float,
           say: Callable[[str], None]) -> tuple:
    """One level of the strategy: ``(result, problem, outcome, build_time)``."""
    from lsd_ocp.ocp.guess import (
        guess_from_mesh,
        guess_from_profile,
        guess_from_solution,
        qss_profile,
        simple_profile,
    )
    from lsd_ocp.ocp.problem import build_problem, mesh, point_parameters
    from lsd_ocp.ocp.result import make_result
    from lsd_ocp.ocp.solve import build_solver, solve
    from lsd_ocp.ocp.warm import transfer_multipliers

    if mode == "locked":
        hit = CACHE.get("locked_solution", _solution_key(car, track, settings, mode, friction))
        if hit is not None:
            say("locked solution reused from this process")
            return hit
    t0 = time.perf_counter()
    pre_iter, pre_time, pre_build = 0, 0.0, 0.0
    model = ocp_model(car, mode, settings)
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
        hit = CACHE.get("locked_solution", key)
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
                point_parameters(lprob.model.parameters, lprob.model_parameters,
                                 track.friction_at(lprob.s_colloc.ravel())))[1],
                dtype=float).ravel()
            guess = {**guess_from_solution(model, lprob.model, Zn, Zc, W, lres["T_bias"], Tc,
                                           settings.eps_dw, settings.clutch_law == "stick_slip"),
                     "time": lres.lap_time}
            source = "locked solution"
            warm = (lprob, lout)
        t0 = time.perf_counter()
    start_friction = settings.homotopy_friction[0] if settings.homotopy_friction else friction
    problem = build_problem(model, track, settings, guess, friction=start_friction)
    say(f"{mode}: NLP of {problem.n_variables} variables, {problem.n_constraints} constraints")
    backend = derivative_backend(settings)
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
        # the last one only (budget 1): the optimal mode's warm start of the same problem
        CACHE.put("locked_solution", _solution_key(car, track, settings, mode, friction),
                  (result, problem, outcome, build_time))
    return result, problem, outcome, build_time
