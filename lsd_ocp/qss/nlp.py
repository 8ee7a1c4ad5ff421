"""Solving the small QSS NLPs: one solver built per problem, re-solved with new parameters.

A :class:`Problem` is what a builder returns (symbolic decision vector and parameters,
objective, constraints, bounds, an unpacking Function); :class:`Solver` turns it into
CasADi ``nlpsol`` objects once and solves it many times, warm-started from a previous
solution (primal and dual), and reports every solve honestly: success, status, iterations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from lsd_ocp import interrupt


@dataclass(frozen=True)
class Problem:
    """A parametric NLP ``min f(z, p) s.t. lbg <= g(z, p) <= ubg, lbz <= z <= ubz``.

    ``z`` is scaled to order one; ``unpack(z, p)`` returns the named physical quantities.
    """

    z: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    lbz: np.ndarray
    ubz: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    z_names: tuple[str, ...]
    p_names: tuple[str, ...]
    g_names: tuple[str, ...]
    unpack: ca.Function
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_z(self) -> int:
        return int(self.z.numel())

    @property
    def n_g(self) -> int:
        return int(self.g.numel())


@dataclass(frozen=True)
class Solution:
    """The outcome of one solve."""

    success: bool
    status: str
    iterations: int
    z: np.ndarray
    lam_z: np.ndarray
    lam_g: np.ndarray
    f: float
    solve_time: float


def _ipopt_options(tol: float, max_iter: int, warm: bool) -> dict[str, Any]:
    opts: dict[str, Any] = {
        "expand": True,
        "print_time": False,
        "error_on_fail": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": tol,
        "ipopt.acceptable_tol": tol * 100,
        "ipopt.acceptable_iter": 0,  # never accept 'acceptable' as converged
        "ipopt.max_iter": max_iter,
        "ipopt.linear_solver": "mumps",
    }
    if warm:
        opts.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_bound_frac": 1e-9,
                "ipopt.warm_start_slack_bound_frac": 1e-9,
                "ipopt.warm_start_slack_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.mu_init": 1e-5,
            }
        )
    return opts


def _sqp_options(tol: float, max_iter: int) -> dict[str, Any]:
    return {
        "expand": True,
        "print_time": False,
        "error_on_fail": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "hessian_approximation": "exact",
        "convexify_strategy": "eigen-clip",
        "max_iter": max_iter,
        "tol_pr": tol,
        "tol_du": tol,
        "qpsol": "qpoases",
        "qpsol_options": {"printLevel": "none", "error_on_fail": False},
    }


class Solver:
    """Solvers for one :class:`Problem`, built once (a cold and a warm-started variant)."""

    def __init__(
        self,
        problem: Problem,
        method: str = "ipopt",
        tol: float = 1e-8,
        max_iter: int = 300,
        max_iter_warm: int = 20,
    ):
        """``max_iter_warm`` caps a warm-started solve: one that needs more iterations than
        that is better restarted from another start than continued."""
        self.problem = problem
        self.method = method
        nlp = {"x": problem.z, "p": problem.p, "f": problem.f, "g": problem.g}
        if method == "ipopt":
            self._cold = ca.nlpsol("qss_cold", "ipopt", nlp, _ipopt_options(tol, max_iter, False))
            self._warm = ca.nlpsol(
                "qss_warm", "ipopt", nlp, _ipopt_options(tol, min(max_iter, max_iter_warm), True)
            )
        elif method == "sqpmethod":
            self._cold = ca.nlpsol("qss_sqp", "sqpmethod", nlp, _sqp_options(tol, max_iter))
            self._warm = self._cold
        else:
            raise ValueError(f"unknown NLP method {method!r}; expected 'ipopt' or 'sqpmethod'")

    def solve(
        self,
        z0: np.ndarray,
        p: np.ndarray,
        *,
        lam_z0: np.ndarray | None = None,
        lam_g0: np.ndarray | None = None,
        lbz: np.ndarray | None = None,
        ubz: np.ndarray | None = None,
    ) -> Solution:
        """Solve from ``z0`` with parameters ``p``; warm-started when multipliers are given."""
        pr = self.problem
        warm = lam_g0 is not None and lam_z0 is not None
        solver = self._warm if warm else self._cold
        args: dict[str, Any] = {
            "x0": z0,
            "p": p,
            "lbx": pr.lbz if lbz is None else lbz,
            "ubx": pr.ubz if ubz is None else ubz,
            "lbg": pr.lbg,
            "ubg": pr.ubg,
        }
        if warm:
            args["lam_x0"] = lam_z0
            args["lam_g0"] = lam_g0
        t0 = time.perf_counter()
        out = solver(**args)
        interrupt.check()  # CasADi swallows a Ctrl-C during the solve (lsd_ocp.interrupt)
        elapsed = time.perf_counter() - t0
        try:
            stats = solver.stats()
        except RuntimeError as exc:  # seen with sqpmethod when a QP fails inside CasADi 3.8
            stats = {"success": False, "return_status": f"stats unavailable: {exc}"}
        status = str(stats.get("return_status", "unknown"))
        z = np.asarray(out["x"]).ravel()
        ok = bool(stats.get("success", False)) and np.all(np.isfinite(z))
        if self.method == "ipopt":
            ok = ok and status in ("Solve_Succeeded",)
        return Solution(
            success=ok,
            status=status,
            iterations=int(stats.get("iter_count", -1)),
            z=z,
            lam_z=np.asarray(out["lam_x"]).ravel(),
            lam_g=np.asarray(out["lam_g"]).ravel(),
            f=float(out["f"]),
            solve_time=elapsed,
        )
