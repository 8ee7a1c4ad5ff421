"""The feasibility region inside the GG envelope (thesis Sec 6.1, Eq 6.1-6.6).

At every point of a regular (ax, ay) grid inside the envelope at speed U, the quasi-steady
state of the car is found by the GG problem of :mod:`lsd_ocp.qss.gg_problem` with *both*
accelerations fixed (``U_dot = a_xj``, ``U r = a_yi``, Eq 6.1-6.2) instead of maximising one of
them.  The decision vector is Eq 6.3 (steer, wheel speeds, u_tb, V, plus the yaw rate, which
the equality ``U r = a_y`` fixes, and the differential's own inputs); the constraints are those of
Eq 5.9 / 6.4-6.6 unchanged.  For a passive differential the system is square and the objective
is zero (a pure feasibility problem, Eq 6.5-6.6); with free diff inputs (the active clutch
pressure) a small regularisation ``EPS_REG * sum(z_diff^2)`` picks the least pressure that makes
the point feasible, unless the caller fixes the inputs through their bounds.

The NLP is built once per car (parameters :data:`FEASIBILITY_PARAMETERS`: ``U``, ``ax``, ``ay``,
``friction``, read and packed by name) and warm-started along
each grid row (constant ax, ay increasing), each row seeded from its neighbour row.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from lsd_ocp import interrupt
from lsd_ocp.models.parameters import ParameterLayout
from lsd_ocp.qss.envelope import GGVMap
from lsd_ocp.qss.gg_problem import (
    GG_PARAMETERS,
    POINT_OUTPUTS,
    build_gg_problem,
    initial_guess,
)
from lsd_ocp.qss.nlp import Problem, Solution, Solver
from lsd_ocp.smooth import EPS_UNIT, smooth_relu

#: Parameters of the feasibility NLP: speed U [m/s], the fixed accelerations ax and ay
#: [m/s^2], road friction scale friction (λμ, Sec 7.3.1) [-].
FEASIBILITY_PARAMETERS = ParameterLayout((("U", 1), ("ax", 1), ("ay", 1), ("friction", 1)))
#: Weight of the regularisation on free differential inputs (scaled to order one), -.
EPS_REG = 1e-4


def build_feasibility_problem(
    vm,
    tyre: ca.Function,
    *,
    max_sideslip: float = np.radians(8.0),
    min_inside_load: float = 100.0,
) -> Problem:
    """The feasibility NLP of Eq 6.1-6.6 for the static 7-DOF model ``vm``.

    Built from :func:`~lsd_ocp.qss.gg_problem.build_gg_problem` in its slice form (``ax = ax_c``,
    ``ay = rho``) by substituting ``rho = ay`` and ``ax_c = ax`` as parameters, so the equalities,
    inequalities, bounds and scaling are exactly those of the envelope.

    Returns
    -------
    Problem
        Decision vector: the GG vector without ``rho``; parameters
        :data:`FEASIBILITY_PARAMETERS` (``U``, ``ax``, ``ay``, ``friction``) [m/s, m/s^2,
        m/s^2, -]; ``meta["parameters"]`` is that layout.  ``unpack(z, p)`` returns
        :data:`POINT_OUTPUTS` and ``meta["trim"]`` is a Function ``trim(z, p) -> (x, u, a_lt)``
        giving the vehicle Function's inputs at the trimmed point (``x = [U, V, r, omega1..4]``,
        ``u = [delta, throttle, brake, diff inputs or T_bias]``, ``a_lt = [ax, ay]``).
    """
    base = build_gg_problem(
        vm, tyre, form="slice", max_sideslip=max_sideslip, min_inside_load=min_inside_load
    )
    scale = base.meta["scale"]
    n = base.n_z - 1
    z = ca.SX.sym("z", n)
    layout = FEASIBILITY_PARAMETERS
    p = ca.SX.sym("p", layout.size)
    U, ax, ay, friction = (layout.get(p, name) for name in ("U", "ax", "ay", "friction"))
    z_full = ca.vertcat(z, ay / scale[-1])
    # theta is unused in the slice form
    p_full = GG_PARAMETERS.stack(U=U, theta=0.0, ax_c=ax, friction=friction)
    g = ca.substitute(base.g, ca.vertcat(base.z, base.p), ca.vertcat(z_full, p_full))
    n_extra = base.meta["n_extra"]
    extra_z = z[8 : 8 + n_extra]
    f = EPS_REG * ca.sumsqr(extra_z) if (n_extra and not base.meta["locked_exact"]) else 0 * z[0]
    outs = base.unpack(z_full, p_full)
    unpack = ca.Function("feas_point", [z, p], list(outs), ["z", "p"], list(POINT_OUTPUTS))

    w = z * scale[:-1]
    throttle = smooth_relu(w[7], EPS_UNIT)
    brake = smooth_relu(-w[7], EPS_UNIT)
    ch = vm.car.vehicle
    R = np.array([ch.rolling_radius_front] * 2 + [ch.rolling_radius_rear] * 2)
    x = ca.vertcat(U, w[1], w[2], w[3:7] * U / R)
    u = ca.vertcat(w[0], throttle, brake, w[8 : 8 + n_extra])
    trim = ca.Function(
        "trim", [z, p], [x, u, ca.vertcat(ax, ay)], ["z", "p"], ["x", "u", "a_lt"]
    )
    for fn in (unpack, trim):
        if fn.has_free():
            raise RuntimeError(f"{fn.name()} has free symbols: {fn.get_free()}")
    return Problem(
        z=z,
        p=p,
        f=f,
        g=g,
        lbz=base.lbz[:-1],
        ubz=base.ubz[:-1],
        lbg=base.lbg,
        ubg=base.ubg,
        z_names=base.z_names[:-1],
        p_names=layout.names,
        g_names=base.g_names,
        unpack=unpack,
        meta={**base.meta, "parameters": layout, "scale": scale[:-1], "trim": trim,
              "form": "feasibility", "gg_problem": base},
    )


@dataclass
class GridResult:
    """The feasibility grid at one speed.

    Arrays are indexed ``[i_ax, j_ay]``; ``ax`` and ``ay`` are the grid lines [m/s^2].
    ``inside`` marks the points inside the envelope (the ones solved); ``feasible`` those whose
    NLP converged.  ``x``, ``u``, ``a_lt`` hold the trimmed vehicle inputs (NaN elsewhere) and
    ``outputs`` the named point outputs of :data:`POINT_OUTPUTS` (NaN where not feasible).
    """

    speed: float
    step: float
    ax: np.ndarray
    ay: np.ndarray
    inside: np.ndarray
    feasible: np.ndarray
    x: np.ndarray
    u: np.ndarray
    a_lt: np.ndarray
    outputs: dict[str, np.ndarray]
    iterations: np.ndarray
    solve_time: np.ndarray
    z: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    edge_ax: np.ndarray = field(default_factory=lambda: np.zeros(0))
    edge_ay: np.ndarray = field(default_factory=lambda: np.zeros(0))
    friction: float = 1.0

    @property
    def n_points(self) -> int:
        """Number of grid points inside the envelope."""
        return int(self.inside.sum())

    @property
    def n_feasible(self) -> int:
        """Number of converged points."""
        return int(self.feasible.sum())


class FeasibilitySolver:
    """Builds the feasibility NLP once for a car and solves grids and single points with it."""

    def __init__(
        self,
        vm,
        tyre,
        *,
        max_sideslip: float = np.radians(8.0),
        min_inside_load: float = 100.0,
        tol: float = 1e-8,
        max_iter: int = 200,
    ):
        self.vm = vm
        self.problem = build_feasibility_problem(
            vm, tyre, max_sideslip=max_sideslip, min_inside_load=min_inside_load
        )
        self.solver = Solver(self.problem, method="ipopt", tol=tol, max_iter=max_iter)
        self.trim = self.problem.meta["trim"]
        self.wheelbase = vm.car.vehicle.l
        self.n_extra = int(self.problem.meta["n_extra"])
        self._newton = self._build_newton(tol)
        self.newton_solves = 0

    def _build_newton(self, tol: float):
        """For a square system (passive or exactly locked diff: as many equalities as unknowns)
        a Newton rootfinder on the equalities, tried before IPOPT along the grid rows; its root
        is accepted only if it also satisfies the bounds and the inequalities (then it is the
        point IPOPT would find: the feasibility objective is zero).  None otherwise."""
        pr = self.problem
        eq = np.nonzero(pr.lbg == pr.ubg)[0]
        if len(eq) != pr.n_z:
            return None
        g_eq = pr.g[eq.tolist()]
        rf = ca.rootfinder("feas_newton", "newton", {"x": pr.z, "p": pr.p, "g": g_eq},
                           {"abstol": 1e-10, "max_iter": 15, "error_on_fail": False,
                            "expand": True})
        g_all = ca.Function("feas_g", [pr.z, pr.p], [pr.g, g_eq])
        return rf, g_all, tol

    def _try_newton(self, z0: np.ndarray, p: np.ndarray) -> Solution | None:
        if self._newton is None:
            return None
        rf, g_all, _ = self._newton
        pr = self.problem
        t0 = time.perf_counter()
        z = np.asarray(rf(z0, p)).ravel()
        interrupt.check()  # a Ctrl-C that CasADi caught (lsd_ocp.interrupt)
        g, geq = (np.asarray(v).ravel() for v in g_all(z, p))
        dt = time.perf_counter() - t0
        ok = (np.all(np.isfinite(z)) and np.max(np.abs(geq)) < 1e-8
              and np.all(z >= pr.lbz - 1e-9) and np.all(z <= pr.ubz + 1e-9)
              and np.all(g >= pr.lbg - 1e-8) and np.all(g <= pr.ubg + 1e-8))
        if not ok:
            return None
        self.newton_solves += 1
        return Solution(True, "Newton_Succeeded", 0, z, np.zeros(pr.n_z), np.zeros(pr.n_g), 0.0,
                        dt)

    def parameters(self, U: float, ax: float, ay: float, friction: float = 1.0) -> np.ndarray:
        """The NLP's parameter vector at (U, ax, ay, friction), packed by name."""
        return self.problem.meta["parameters"].pack(U=U, ax=ax, ay=ay, friction=friction)

    def guess(self, U: float, ax: float, ay: float) -> np.ndarray:
        """A cold start from the GG problem's plausible initial guess."""
        return initial_guess(self.problem.meta["gg_problem"], U, ax, ay, self.wheelbase)[:-1]

    def solve_point(
        self,
        U: float,
        ax: float,
        ay: float,
        friction: float = 1.0,
        starts: list | None = None,
        *,
        lbz: np.ndarray | None = None,
        ubz: np.ndarray | None = None,
    ) -> Solution:
        """Solve one point, trying each start (a :class:`Solution` warm-starts with its
        multipliers), then a cold guess.  Returns the first converged solution, else the first
        attempt."""
        p = self.parameters(U, ax, ay, friction)
        tries = [*list(starts or []), self.guess(U, ax, ay)]
        lo = self.problem.lbz if lbz is None else lbz
        hi = self.problem.ubz if ubz is None else ubz
        first: Solution | None = None
        for k, s in enumerate(tries):
            if isinstance(s, Solution):
                z0 = np.clip(s.z, lo, hi)
                sol = (
                    self.solver.solve(z0, p, lam_z0=s.lam_z, lam_g0=s.lam_g, lbz=lbz, ubz=ubz)
                    if k == 0
                    else self.solver.solve(z0, p, lbz=lbz, ubz=ubz)
                )
            else:
                sol = self.solver.solve(np.clip(s, lo, hi), p, lbz=lbz, ubz=ubz)
            if sol.success:
                return sol
            first = first or sol
        assert first is not None
        return first

    def point_values(self, sol: Solution, U: float, ax: float, ay: float, friction: float = 1.0):
        """(outputs dict, x, u, a_lt) of a solved point."""
        p = self.parameters(U, ax, ay, friction)
        vals = self.problem.unpack(sol.z, p)
        outs = {k: np.asarray(v).ravel() for k, v in zip(POINT_OUTPUTS, vals, strict=True)}
        x, u, a = (np.asarray(v).ravel() for v in self.trim(sol.z, p))
        return outs, x, u, a

    def grid(
        self,
        ggv: GGVMap,
        U: float,
        step: float,
        friction: float = 1.0,
        *,
        edge_margin: float = 0.0,
        progress=None,
    ) -> GridResult:
        """Solve every grid point inside the envelope of ``ggv`` at speed ``U``.

        Grid lines are the multiples of ``step`` (so ``ax = ay = 0`` is always a point).
        Rows of constant ax are swept outwards from ax = 0 (up, then down), each point
        warm-started from its converged neighbour in the row, each row's first point from the
        neighbouring row's first point.
        """
        if not (np.isfinite(step) and step > 0):
            raise ValueError(f"grid step must be a positive number of m/s^2, got {step}")
        j = int(np.argmin(np.abs(ggv.speeds - U)))
        ok = np.asarray(ggv.converged[j], dtype=bool)
        edge_ax, edge_ay = np.asarray(ggv.ax[j])[ok], np.asarray(ggv.ay[j])[ok]
        ay_peak = float(ggv.ay_peak(U))
        hi, lo = ggv.ax_limits(U, 0.0)
        ax_max = max(float(np.max(edge_ax)), hi)
        ax_min = min(float(np.min(edge_ax)), lo)
        k0, k1 = int(np.ceil(ax_min / step - 1e-9)), int(np.floor(ax_max / step + 1e-9))
        ax_g = np.arange(k0, k1 + 1) * step
        ay_g = np.arange(0, int(np.floor(ay_peak / step + 1e-9)) + 1) * step
        nx, ny = len(ax_g), len(ay_g)
        inside = np.zeros((nx, ny), dtype=bool)
        for i, a in enumerate(ax_g):
            for jj, b in enumerate(ay_g):
                inside[i, jj] = ggv.contains(U, a, b, tol=-edge_margin if edge_margin else 1e-6)
        feasible = np.zeros((nx, ny), dtype=bool)
        n_x, n_u = self.vm.n_x, self.vm.n_u
        X = np.full((nx, ny, n_x), np.nan)
        Uu = np.full((nx, ny, n_u), np.nan)
        A = np.full((nx, ny, 2), np.nan)
        Z = np.full((nx, ny, self.problem.n_z), np.nan)
        iters = np.zeros((nx, ny), dtype=int)
        times = np.zeros((nx, ny))
        outs: dict[str, np.ndarray] = {}
        i0 = int(np.argmin(np.abs(ax_g)))
        order = list(range(i0, nx)) + list(range(i0 - 1, -1, -1))
        row_seed: dict[tuple[int, int], Solution] = {}
        for i in order:
            neighbour = i - 1 if i > i0 else i + 1
            prev: Solution | None = None
            for jj in range(ny):
                if not inside[i, jj]:
                    continue
                starts: list = []
                if prev is not None:
                    starts += [prev, prev.z]
                nb = row_seed.get((neighbour, jj)) if i != i0 else None
                if nb is not None:
                    starts.append(nb.z if prev is not None else nb)
                sol = None
                p_pt = self.parameters(U, ax_g[i], ay_g[jj], friction)
                for st in starts[:1] + starts[2:]:
                    sol = self._try_newton(st.z if isinstance(st, Solution) else st, p_pt)
                    if sol is not None:
                        break
                if sol is None:
                    sol = self.solve_point(U, ax_g[i], ay_g[jj], friction, starts)
                iters[i, jj], times[i, jj] = sol.iterations, sol.solve_time
                if progress is not None:
                    progress(1)
                if not sol.success:
                    continue
                feasible[i, jj] = True
                row_seed[(i, jj)] = sol
                prev = sol
                o, x, u, a = self.point_values(sol, U, ax_g[i], ay_g[jj], friction)
                X[i, jj], Uu[i, jj], A[i, jj], Z[i, jj] = x, u, a, sol.z
                for k, v in o.items():
                    if k not in outs:
                        outs[k] = np.full((nx, ny, *v.shape), np.nan)
                    outs[k][i, jj] = v
        outs = {k: (v[..., 0] if v.ndim == 3 and v.shape[2] == 1 else v) for k, v in outs.items()}
        return GridResult(
            speed=float(U),
            step=float(step),
            ax=ax_g,
            ay=ay_g,
            inside=inside,
            feasible=feasible,
            x=X,
            u=Uu,
            a_lt=A,
            outputs=outs,
            iterations=iters,
            solve_time=times,
            z=Z,
            edge_ax=edge_ax,
            edge_ay=edge_ay,
            friction=float(friction),
        )
