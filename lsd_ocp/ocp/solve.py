"""Solve an :class:`~lsd_ocp.ocp.problem.OcpProblem` with IPOPT (exact Hessian, MUMPS).

The solver (``nlpsol`` on the MX graph of the mapped point model; ``expand=True`` expands it to
one SX graph first, see :mod:`lsd_ocp.ocp.backend`) is built once per problem structure and
cached within the process (namespace ``ocp_solver`` of :data:`lsd_ocp.cache.CACHE`), so a
re-solve after a parameter change (friction, ``eps_dw``) costs only the IPOPT iterations.

Threads: the OpenBLAS bundled with CasADi (used by MUMPS) is limited to one thread before
each solve (``openblas_set_num_threads(1)`` through ctypes; ``OMP_NUM_THREADS=1`` is also set
for processes that import this module before CasADi).  Several BLAS threads add system time
without speeding up these banded KKT systems (issue 5's measurements), and made the iteration
count vary from run to run here.  ``LSD_OCP_BLAS_THREADS`` overrides the count.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import ctypes
import functools
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp import interrupt
from lsd_ocp.cache import CACHE

__all__ = ["HSL_SOLVERS", "SolveOutcome", "build_solver", "check_linear_solver", "clear_cache",
           "limit_blas_threads", "linear_solver_available", "solve"]

#: IPOPT return statuses that count as converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: IPOPT linear solvers from the (licensed) HSL library, which IPOPT loads at run time.
HSL_SOLVERS = ("ma27", "ma57", "ma86", "ma97")


@dataclass
class SolveOutcome:
    """What one IPOPT run returned.

    Attributes
    ----------
    v : numpy.ndarray
        Scaled decision vector at the last iterate.
    lam_x, lam_g : numpy.ndarray
        Multipliers (for warm starts).
    f : float
        Objective.
    converged : bool
        IPOPT status in :data:`CONVERGED`.
    status : str
        IPOPT ``return_status``.
    iterations : int
        IPOPT iterations.
    solve_time : float
        Wall time of the solve [s].
    build_time : float
        Wall time to build the solver [s] (0 when it came from the cache).
    stats : dict
        CasADi/IPOPT statistics (timings per function, call counts).
    """

    v: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    f: float
    converged: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    stats: dict = field(default_factory=dict)


@functools.cache
def limit_blas_threads() -> bool:
    """Limit CasADi's bundled OpenBLAS to ``LSD_OCP_BLAS_THREADS`` (default 1) threads.

    Returns True when the library was found and set.
    """
    n = int(os.environ.get("LSD_OCP_BLAS_THREADS", "1"))
    from pathlib import Path

    for lib in sorted(Path(ca.__file__).parent.glob("libcasadi-tp-openblas*")):
        try:
            handle = ctypes.CDLL(str(lib))
            handle.openblas_set_num_threads(ctypes.c_int(n))
            return True
        except (OSError, AttributeError):
            continue
    return False


#: Child-process probe of a linear solver: solves min |x - 1|^2 s.t. 0 <= x1 + x2 <= 1 (the
#: solution is x = (0.5, 0.5)) and prints the status and x before leaving without cleanup.
_PROBE = """
import os, sys
import casadi as ca
name, lib = sys.argv[1], sys.argv[2]
x = ca.MX.sym("x", 2)
opts = {"linear_solver": name, "print_level": 0, "sb": "yes"}
if lib:
    opts["hsllib"] = lib
try:
    S = ca.nlpsol("probe", "ipopt", {"x": x, "f": ca.sumsqr(x - 1), "g": x[0] + x[1]},
                  {"print_time": False, "ipopt": opts})
    r = S(x0=0, lbg=0, ubg=1)
    print(S.stats()["return_status"], *[float(v) for v in r["x"].full().ravel()], flush=True)
except RuntimeError:
    print("error", flush=True)
os._exit(0)
"""


@functools.cache
def linear_solver_available(name: str, hsllib: str | None = None) -> bool:
    """True when IPOPT loads the linear solver ``name`` here and solves a small QP with it.

    MUMPS and SPRAL ship with CasADi; the HSL solvers are loaded at run time from ``hsllib``
    (or IPOPT's default ``libhsl.so`` on the library path), and IPOPT answers
    ``Invalid_Option`` without it.  The probe runs in a child process (about a second, once
    per solver and library): with no HSL library, CasADi 3.7's IPOPT crashes this process
    while releasing a solver that asked for ``ma97``.
    """
    import subprocess
    import sys

    try:
        run = subprocess.run([sys.executable, "-c", _PROBE, name, hsllib or ""],
                             capture_output=True, text=True, timeout=120, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return False
    words = run.stdout.split()
    if len(words) != 3 or words[0] != "Solve_Succeeded":
        return False
    return bool(np.allclose([float(words[1]), float(words[2])], 0.5, atol=1e-6))


def check_linear_solver(ipopt: Any) -> None:
    """Raise ``ValueError`` (naming the setting) when IPOPT cannot load ``ipopt.linear_solver``.

    Only the HSL solvers are probed; MUMPS and SPRAL come with CasADi.
    """
    name = ipopt.linear_solver
    if name not in HSL_SOLVERS or linear_solver_available(name, ipopt.hsllib):
        return
    where = f"from ipopt.hsllib = {ipopt.hsllib!r}" if ipopt.hsllib else (
        "(no ipopt.hsllib given, and IPOPT found no libhsl.so on the library path)")
    raise ValueError(
        f"ipopt.linear_solver: IPOPT cannot load the HSL solver {name!r} {where}; the HSL "
        "library is licensed and not installed with lsd-ocp: set ipopt.hsllib to its path, or "
        "use 'mumps' (the default) or 'spral', which ship with CasADi")


def _options(ipopt: Any, expand: bool, warm: bool = False) -> dict:
    opts = {
        "expand": bool(expand),
        "print_time": False,
        "ipopt": {
            "hessian_approximation": "exact",
            "linear_solver": ipopt.linear_solver,
            "mu_strategy": ipopt.mu_strategy,
            "max_iter": int(ipopt.max_iter),
            "tol": float(ipopt.tol),
            "acceptable_tol": float(ipopt.acceptable_tol),
            "acceptable_iter": 10,
            "acceptable_obj_change_tol": float(ipopt.acceptable_obj_change_tol),
            "print_level": int(ipopt.print_level),
            "sb": "yes",
            "print_timing_statistics": "yes" if ipopt.print_timing_statistics else "no",
            "bound_relax_factor": 1e-8,
        },
    }
    if ipopt.hsllib:
        opts["ipopt"]["hsllib"] = str(ipopt.hsllib)
    if warm:
        from lsd_ocp.ocp.warm import WARM_START_OPTIONS

        opts["ipopt"].update(WARM_START_OPTIONS)
        opts["ipopt"]["mu_init"] = float(ipopt.warm_start_mu_init)
    return opts


def build_solver(problem: Any, ipopt: Any, *, expand: bool = False,
                 warm: bool = False) -> tuple[ca.Function, float]:
    """The IPOPT ``nlpsol`` of ``problem`` (cached by structure and options) and its build
    time [s] (0 from the cache).  ``expand`` expands the MX graph to SX first
    (:mod:`lsd_ocp.ocp.backend`); ``warm`` adds the primal-dual warm-start options
    (:data:`lsd_ocp.ocp.warm.WARM_START_OPTIONS`)."""
    entry = (ipopt.model_dump_json(), bool(expand), bool(warm))
    hit = CACHE.get("ocp_solver", entry, group=problem.key)
    if hit is not None and hit[2] is problem.model:
        return hit[0], 0.0
    t0 = time.perf_counter()
    solver = ca.nlpsol("ocp", "ipopt", problem.nlp, _options(ipopt, expand, warm))
    dt = time.perf_counter() - t0
    # a few structures (the meshes of a mesh sequence), cold and warm options of each, the
    # structure weighed by its decision variables (namespace "ocp_solver" of lsd_ocp.cache);
    # the entry holds the model, whose id() is part of the structure key, so that the id
    # cannot be reused by another model while the solver is kept
    CACHE.put("ocp_solver", entry, (solver, dt, problem.model), group=problem.key,
              size=problem.n_variables)
    return solver, dt


def clear_cache() -> None:
    """Forget the built solvers (namespace ``ocp_solver`` of :data:`lsd_ocp.cache.CACHE`)."""
    CACHE.clear("ocp_solver")


def solve(problem: Any, ipopt: Any, *, x0: np.ndarray | None = None,
          lam_x0: np.ndarray | None = None, lam_g0: np.ndarray | None = None,
          expand: bool = False, warm: bool = False) -> SolveOutcome:
    """Run IPOPT on ``problem`` from ``x0`` (default ``problem.x0``) with ``problem.p0``.

    ``warm``: a primal-dual warm start from ``x0``, ``lam_x0`` and ``lam_g0`` (all needed) at
    the small barrier parameter ``ipopt.warm_start_mu_init`` (:mod:`lsd_ocp.ocp.warm`).

    The status is reported as IPOPT gives it; nothing is raised on failure (the caller decides:
    the transient job writes the file marked unconverged, then raises ``SolverError``).
    """
    if warm and (x0 is None or lam_x0 is None or lam_g0 is None):
        raise ValueError("a warm start needs x0, lam_x0 and lam_g0")
    limit_blas_threads()
    solver, build_time = build_solver(problem, ipopt, expand=expand, warm=warm)
    args = {
        "x0": problem.x0 if x0 is None else x0,
        "p": problem.p0,
        "lbx": problem.lbx,
        "ubx": problem.ubx,
        "lbg": problem.lbg,
        "ubg": problem.ubg,
    }
    if lam_x0 is not None:
        args["lam_x0"] = lam_x0
    if lam_g0 is not None:
        args["lam_g0"] = lam_g0
    t0 = time.perf_counter()
    sol = solver(**args)
    interrupt.check()  # CasADi swallows a Ctrl-C during the solve (lsd_ocp.interrupt)
    dt = time.perf_counter() - t0
    stats = dict(solver.stats())
    status = str(stats.get("return_status", "unknown"))
    return SolveOutcome(
        v=np.array(sol["x"], dtype=float).ravel(),
        lam_x=np.array(sol["lam_x"], dtype=float).ravel(),
        lam_g=np.array(sol["lam_g"], dtype=float).ravel(),
        f=float(sol["f"]),
        converged=status in CONVERGED,
        status=status,
        iterations=int(stats.get("iter_count", -1)),
        solve_time=dt,
        build_time=build_time,
        stats={k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)},
    )
