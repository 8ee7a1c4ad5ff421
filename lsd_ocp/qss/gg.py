"""GG-V envelopes: the GG NLP solved around the envelope at each speed (thesis Sec 5.1-5.2).

One solver is built per car and re-solved for every point with new parameters, warm-started
from the converged neighbour (primal and dual).  A point that fails is retried cold from its
neighbour, then from the same direction at the previous speed, then from a fresh guess; if it
still fails it is kept, flagged unconverged, and never used as if it were real.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lsd_ocp.qss.envelope import GGVMap, envelope_area
from lsd_ocp.qss.gg_problem import POINT_OUTPUTS, build_gg_problem, initial_guess
from lsd_ocp.qss.nlp import Problem, Solution, Solver


@dataclass
class Envelope:
    """The envelope at one speed: ``n`` boundary points from full traction to full braking."""

    speed: float
    theta: np.ndarray
    ax_c: float
    converged: np.ndarray
    iterations: np.ndarray
    status: list[str]
    solve_time: np.ndarray
    outputs: dict[str, np.ndarray]

    @property
    def ax(self) -> np.ndarray:
        return self.outputs["ax"]

    @property
    def ay(self) -> np.ndarray:
        return self.outputs["ay"]

    @property
    def area(self) -> float:
        """Area of the full (mirrored) envelope from its converged points, (m/s^2)^2."""
        ok = self.converged
        return envelope_area(self.ax[ok], self.ay[ok]) if ok.sum() >= 3 else float("nan")


@dataclass
class GGResult:
    """Envelopes at several speeds for one car."""

    name: str
    envelopes: list[Envelope]
    meta: dict = field(default_factory=dict)

    @property
    def speeds(self) -> np.ndarray:
        return np.array([e.speed for e in self.envelopes])

    @property
    def n_failed(self) -> int:
        return int(sum((~e.converged).sum() for e in self.envelopes))

    def ggv_map(self) -> GGVMap:
        """The GG-V map used by the QSS lap (converged points only)."""
        return GGVMap(
            self.speeds,
            np.array([e.ax for e in self.envelopes]),
            np.array([e.ay for e in self.envelopes]),
            np.array([e.converged for e in self.envelopes]),
        )

    def summary(self) -> list[dict]:
        """Per speed: area, peak ay, max and min ax, points converged."""
        rows = []
        for e in self.envelopes:
            ok = e.converged
            rows.append(
                {
                    "speed": e.speed,
                    "area": e.area,
                    "ay_peak": float(np.max(e.ay[ok])) if ok.any() else float("nan"),
                    "ax_max": float(np.max(e.ax[ok])) if ok.any() else float("nan"),
                    "ax_min": float(np.min(e.ax[ok])) if ok.any() else float("nan"),
                    "converged": int(ok.sum()),
                    "points": len(ok),
                }
            )
        return rows


class GGSolver:
    """Builds the GG NLP once for a car and computes envelopes with it."""

    def __init__(self, vm, tyre, settings):
        self.vm = vm
        self.settings = settings
        self.problem: Problem = build_gg_problem(
            vm,
            tyre,
            form=settings.form,
            max_sideslip=settings.max_sideslip,
            min_inside_load=settings.min_inside_load,
        )
        s = settings.solver
        self.solver = Solver(self.problem, method=s.method, tol=s.tol, max_iter=s.max_iter)
        self.wheelbase = vm.car.vehicle.l
        self._last_ab: tuple[Solution, Solution] | None = None  # points A and B, last speed

    @property
    def _multistart(self) -> bool:
        """Free differential inputs (the active clutch) make the NLP multi-modal: an open-like
        and a locked-like local optimum often coexist, so both are tried."""
        return self.problem.meta["n_extra"] > 0 and not self.problem.meta["locked_exact"]

    def _best_over_inputs(self, U, theta, ax_c, friction, sol: Solution) -> Solution:
        """Re-solve from ``sol`` with the diff inputs at each bound; keep the best optimum."""
        pr = self.problem
        k = slice(8, 8 + pr.meta["n_extra"])
        best = sol
        for bound in (pr.lbz[k], pr.ubz[k]):
            z0 = sol.z.copy()
            z0[k] = bound
            trial = self.solver.solve(z0, self._p(U, theta, ax_c, friction))
            if trial.success and trial.f < best.f - 1e-9:
                best = trial
        return best

    # -- one point -------------------------------------------------------------------------
    def _p(self, U: float, theta: float, ax_c: float, friction: float) -> np.ndarray:
        """The NLP's parameter vector, packed by name (:data:`.gg_problem.GG_PARAMETERS`)."""
        return self.problem.meta["parameters"].pack(U=U, theta=theta, ax_c=ax_c, friction=friction)

    def _guess(self, U: float, theta: float, ax_c: float, rho: float) -> np.ndarray:
        ax, ay = ax_c + rho * np.cos(theta), rho * np.sin(theta)
        z = initial_guess(self.problem, U, ax, ay, self.wheelbase)
        z[-1] = rho / self.problem.meta["scale"][-1]
        return z

    def solve_point(
        self, U: float, theta: float, ax_c: float, friction: float,
        starts: list[Solution | np.ndarray],
    ) -> Solution:
        """Try each start in turn (a Solution warm-starts with its multipliers)."""
        p = self._p(U, theta, ax_c, friction)
        best: Solution | None = None
        for k, start in enumerate(starts):
            if isinstance(start, Solution):
                sol = (
                    self.solver.solve(start.z, p, lam_z0=start.lam_z, lam_g0=start.lam_g)
                    if k == 0
                    else self.solver.solve(start.z, p)
                )
            else:
                sol = self.solver.solve(start, p)
            if sol.success:
                return sol
            best = sol if best is None else best
        assert best is not None
        return best

    # -- one envelope ----------------------------------------------------------------------
    def envelope(
        self,
        U: float,
        friction: float = 1.0,
        previous: Envelope | None = None,
        prev_solutions: list[Solution] | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> tuple[Envelope, list[Solution]]:
        """Envelope at speed ``U``; ``prev_solutions`` (same directions, previous speed)
        seed the first points and serve as retry starts."""
        n = self.settings.points
        polar = self.settings.form == "polar"
        # Points A and B (Eq 5.4-5.6): the polar directions 0 and pi about ax = 0.
        seeds = prev_solutions or []
        prev_a, prev_b = self._last_ab if (seeds and self._last_ab) else (None, None)
        a_starts: list = _seed(prev_a) + ([seeds[0].z] if seeds else [])
        b_starts: list = _seed(prev_b) + ([seeds[-1].z] if seeds else [])
        sol_a = self.solve_point(U, 0.0, 0.0, friction,
                                 [*a_starts, self._guess(U, 0.0, 0.0, 5.0)])
        sol_b = self.solve_point(U, np.pi, 0.0, friction,
                                 [*b_starts, self._guess(U, np.pi, 0.0, 12.0)])
        self._last_ab = (sol_a, sol_b)
        ax_a = float(self.problem.unpack(sol_a.z, self._p(U, 0.0, 0.0, friction))[0])
        ax_b = float(self.problem.unpack(sol_b.z, self._p(U, np.pi, 0.0, friction))[0])
        if not (sol_a.success and sol_b.success):
            ax_a, ax_b = (ax_a if sol_a.success else 5.0), (ax_b if sol_b.success else -12.0)
        if polar:
            ax_c = 0.5 * (ax_a + ax_b)
            thetas = np.linspace(0.0, np.pi, n)
        else:
            ax_c = 0.0
            thetas = np.linspace(ax_a, ax_b, n)  # in slice form theta holds the fixed ax
        sols: list[Solution] = []
        prev: Solution | None = sol_a
        for i, th in enumerate(thetas):
            if polar:
                th_p, c = th, ax_c
            else:
                th_p, c = 0.5 * np.pi, th
            starts: list = []
            if prev is not None and prev.success:
                starts.append(prev)  # warm start from the converged neighbour
                starts.append(prev.z)  # the same start, cold
            if prev_solutions and prev_solutions[i].success:
                starts.append(prev_solutions[i].z)
            rho0 = (0.5 * (ax_a - ax_b)) if polar else 8.0
            if prev is not None and prev.success:
                # the neighbour, pulled inside the envelope (e.g. near a steering limit)
                inner = prev.z.copy()
                inner[-1] *= 0.5
                starts.append(inner)
            starts.extend(self._guess(U, th_p, c, f * rho0) for f in (1.0, 0.5, 0.25))
            sol = self.solve_point(U, th_p, c, friction, starts)
            if self._multistart and sol.success:
                sol = self._best_over_inputs(U, th_p, c, friction, sol)
            sols.append(sol)
            prev = sol if sol.success else prev
            if progress is not None:
                progress(1)
        # Second chance for failed points: from the converged neighbour on the other side.
        for i in range(n - 2, -1, -1):
            if not sols[i].success and sols[i + 1].success:
                th_p, c = (thetas[i], ax_c) if polar else (0.5 * np.pi, thetas[i])
                inner = sols[i + 1].z.copy()
                inner[-1] *= 0.5
                retry = self.solve_point(U, th_p, c, friction, [sols[i + 1], sols[i + 1].z, inner])
                if retry.success:
                    sols[i] = retry
        outs = {k: [] for k in POINT_OUTPUTS}
        for i, sol in enumerate(sols):
            th_p, c = (thetas[i], ax_c) if polar else (0.5 * np.pi, thetas[i])
            vals = self.problem.unpack(sol.z, self._p(U, th_p, c, friction))
            for k, v in zip(POINT_OUTPUTS, vals, strict=True):
                outs[k].append(np.asarray(v).ravel())
        outputs = {k: _stack(v) for k, v in outs.items()}
        env = Envelope(
            speed=float(U),
            theta=np.asarray(thetas, dtype=float),
            ax_c=float(ax_c),
            converged=np.array([s.success for s in sols]),
            iterations=np.array([s.iterations for s in sols]),
            status=[s.status for s in sols],
            solve_time=np.array([s.solve_time for s in sols]),
            outputs=outputs,
        )
        return env, sols

    def compute(
        self,
        speeds,
        friction: float = 1.0,
        name: str = "car",
        progress: Callable[[int], None] | None = None,
    ) -> GGResult:
        """Envelopes at every speed, each seeded from the previous speed's solutions."""
        envelopes, prev_sols = [], None
        for U in speeds:
            env, prev_sols = self.envelope(
                float(U), friction, prev_solutions=prev_sols, progress=progress
            )
            envelopes.append(env)
        return GGResult(
            name=name,
            envelopes=envelopes,
            meta={
                "form": self.settings.form,
                "points": self.settings.points,
                "friction": friction,
                "n_z": self.problem.n_z,
                "n_g": self.problem.n_g,
                "method": self.solver.method,
            },
        )


def _seed(sol: Solution | None) -> list:
    """Starts from the same point (A or B) at the previous speed: warm, then cold."""
    return [sol, sol.z] if sol is not None and sol.success else []


def _stack(values: list[np.ndarray]) -> np.ndarray:
    arr = np.array(values)
    return arr[:, 0] if arr.ndim == 2 and arr.shape[1] == 1 else arr
