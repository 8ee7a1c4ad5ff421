"""Lap-time sensitivities from one solve: the envelope theorem at the KKT point of the OCP.

The transient NLP (:mod:`lsd_ocp.ocp.problem`) is ``min_x f(x, p)`` subject to
``lbg <= g(x, p) <= ubg`` and ``lbx <= x <= ubx``, with the objective
``f = T / T_nom (+ the rate regularisation)`` (Eq 7.22 by collocation quadrature, divided by the
parameter ``nominal_time``).  At a converged KKT point ``(x*, lam_g*, lam_x*)`` with a strictly
complementary, unchanged active set, the optimal value ``f*(p)`` is differentiable and its
derivative is the partial derivative of the Lagrangian at the fixed primal-dual point
(envelope theorem; e.g. Fiacco, *Introduction to Sensitivity and Stability Analysis in
Nonlinear Programming*, 1983, Theorem 3.4.1)::

    d f*/d p = d/dp [ f(x, p) + lam_g^T g(x, p) ]   at (x*, lam_g*),

the bound term ``lam_x^T x`` does not depend on ``p``.  CasADi's Lagrangian has this sign
convention (``lam_g > 0`` on an active upper bound), so IPOPT's multipliers enter as they come.
The lap-time sensitivity is ``dT*/dp = T_nom d f*/d p`` [s per unit of ``p``] (``T_nom`` is held
fixed: it only scales the objective).

One CasADi Function ``(x, p, lam_g) -> T_nom d L / d p`` over the model's named parameters
(:func:`sensitivity_function`: one reverse sweep of the NLP graph, cached per problem structure)
gives the whole list at once; its cost is that of a few constraint evaluations, far below one
IPOPT iteration (docs/sensitivities.md gives the measured costs).

The regularisation term does not depend on ``p`` but it is part of ``f``: the derivative is that
of ``T* + T_nom * regularisation(x*)``; with the default weight (1e-4 of the mean squared scaled
rates) the difference to the lap time's own derivative is far below the finite-difference
tolerance of the tests.

:func:`finite_difference` re-solves the same problem at ``p (1 +- rel)`` from the KKT point (a
primal-dual warm start of the built solver) and returns the central difference of the lap times:
the check of every number here (tests/test_sensitivity.py, benchmarks/setup_opt.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from lsd_ocp.cache import CACHE
from lsd_ocp.errors import InputError, SolverError

if TYPE_CHECKING:
    from lsd_ocp.ocp.problem import OcpProblem
    from lsd_ocp.ocp.strategy import StrategyOutcome

__all__ = [
    "PARAMETER_UNITS",
    "KktPoint",
    "Sensitivities",
    "Sensitivity",
    "check_keys",
    "finite_difference",
    "known_keys",
    "lap_sensitivities",
    "lap_time_of",
    "parameter_keys",
    "sensitivity_function",
    "solve_lap_kkt",
]

#: Units of the named model parameters that are not car parameters
#: (:data:`lsd_ocp.ocp.parameters.MODEL_PARAMETERS`); the car's come with their table.
PARAMETER_UNITS: dict[str, str] = {"friction": "1", "eps_dw": "rad/s"}

#: NLP parameters that describe the mesh, not the car or the road: no sensitivity of them.
MESH_PARAMETERS = ("h", "nominal_time", "kappa", "kappa_start", "h_ratio", "friction_profile",
                   "friction_start")


def _units() -> dict[str, str]:
    """Units of every named parameter: :data:`PARAMETER_UNITS` and the car's
    (:data:`lsd_ocp.ocp.car_parameters.CAR_PARAMETERS`, the unit of each car key)."""
    from lsd_ocp.ocp.car_parameters import CAR_PARAMETERS

    return {**PARAMETER_UNITS, **{name: p.unit for name, p in CAR_PARAMETERS.items()}}


def parameter_keys(problem: OcpProblem) -> tuple[str, ...]:
    """The named scalar parameters of ``problem`` whose lap-time sensitivity is defined: the
    model's parameters (road friction, ``eps_dw`` and the car's), in layout order."""
    layout = problem.model.parameters
    return tuple(n for n, size in layout.entries if size == 1 and n not in MESH_PARAMETERS)


def known_keys() -> tuple[str, ...]:
    """The named scalar model parameters of the transient OCP: those of
    :data:`lsd_ocp.ocp.parameters.MODEL_PARAMETERS` (``friction``, ``eps_dw``) and every car
    parameter of :data:`lsd_ocp.ocp.car_parameters.CAR_PARAMETERS` (all differential types):
    the keys a sensitivity can be asked for before a problem is built (the CLI checks
    ``--sensitivities`` against them; a solved lap then has the subset of its mode and
    differential, :func:`parameter_keys`)."""
    from lsd_ocp.ocp.car_parameters import CAR_PARAMETERS
    from lsd_ocp.ocp.parameters import MODEL_PARAMETERS

    return tuple(n for n, size in MODEL_PARAMETERS.entries
                 if size == 1 and n not in MESH_PARAMETERS) + tuple(CAR_PARAMETERS)


def check_keys(keys: Iterable[str] | None, valid: Sequence[str]) -> tuple[str, ...]:
    """``keys`` (all of ``valid`` for None) in the given order, without repeats; a key that is
    not in ``valid`` raises :class:`InputError` naming it and listing the valid ones."""
    if keys is None:
        return tuple(valid)
    out: list[str] = []
    for key in keys:
        key = str(key).strip()
        if key not in valid:
            raise InputError(f"sensitivities: {key!r} is not a parameter of the transient "
                             f"problem; expected one of {', '.join(valid)}")
        if key not in out:
            out.append(key)
    if not out:
        raise InputError(f"sensitivities: expected at least one key of {', '.join(valid)}")
    return tuple(out)


@dataclass(frozen=True)
class Sensitivity:
    """The lap-time sensitivity to one named parameter.

    Attributes
    ----------
    key : str
        Parameter name (``friction`` = λμ of Sec 7.3.1, ...).
    value : float
        ``dT*/dp`` [s per unit of the parameter].
    unit : str
        The parameter's unit (the value's is ``s/<unit>``).
    per_percent : float
        ``dT*/dp * p / 100``: the lap-time change [s] for a 1 % increase of the parameter.
    parameter : float
        The parameter's value at the solution.
    """

    key: str
    value: float
    unit: str
    per_percent: float
    parameter: float

    @property
    def value_unit(self) -> str:
        """The unit of :attr:`value`."""
        if self.unit in ("", "1", "-"):
            return "s"
        return f"s/({self.unit})" if "/" in self.unit or " " in self.unit else f"s/{self.unit}"


@dataclass(frozen=True)
class Sensitivities:
    """Lap-time sensitivities of one converged lap, sorted by ``|per_percent|`` (largest first;
    ``|value|`` breaks ties).

    Attributes
    ----------
    entries : tuple of Sensitivity
    lap_time : float
        The lap time [s] they are derivatives of.
    cost : float
        Wall time of evaluating them [s] (0 for a table read from a file).
    solve_time : float
        Wall time of the lap's IPOPT solves [s] (for the cost ratio).
    """

    entries: tuple[Sensitivity, ...]
    lap_time: float = float("nan")
    cost: float = 0.0
    solve_time: float = float("nan")

    def __post_init__(self) -> None:
        order = sorted(self.entries, key=lambda e: (-abs(e.per_percent), -abs(e.value), e.key))
        object.__setattr__(self, "entries", tuple(order))

    def __iter__(self):
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, key: str) -> Sensitivity:
        for e in self.entries:
            if e.key == key:
                return e
        raise KeyError(f"no sensitivity {key!r} (have {', '.join(self.keys)})")

    @property
    def keys(self) -> tuple[str, ...]:
        """Parameter names, in table order."""
        return tuple(e.key for e in self.entries)

    def value(self, key: str) -> float:
        """``dT*/dp`` of ``key`` [s per unit]."""
        return self[key].value

    def subset(self, keys: Iterable[str]) -> Sensitivities:
        """The entries of ``keys`` only (InputError for a key not in the table)."""
        chosen = check_keys(keys, self.keys)
        return Sensitivities(tuple(self[k] for k in chosen), self.lap_time, self.cost,
                             self.solve_time)

    def to_group(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The HDF5 group ``sensitivities`` of a lap file (docs/results.md): datasets ``key``,
        ``value`` [s per unit], ``unit`` (the parameter's), ``per_percent`` [s], ``parameter``
        (the parameter's value), one row per parameter in table order; attributes
        ``lap_time``, ``cost``, ``solve_time`` [s]."""
        from lsd_ocp import results

        V = results.Var
        e = self.entries
        dims = ("parameter_index",)
        group = {
            "key": V(np.array([x.key for x in e], dtype=object), "1", dims, "parameter name"),
            "value": V(np.array([x.value for x in e], dtype=float), "s/unit", dims,
                       "dT/dp at the optimum (envelope theorem), s per unit of the parameter"),
            "unit": V(np.array([x.unit for x in e], dtype=object), "1", dims,
                      "the parameter's unit"),
            "per_percent": V(np.array([x.per_percent for x in e], dtype=float), "s", dims,
                             "lap-time change for +1 % of the parameter"),
            "parameter": V(np.array([x.parameter for x in e], dtype=float), "unit", dims,
                           "the parameter's value at the solution"),
        }
        attrs = {"lap_time": float(self.lap_time), "cost": float(self.cost),
                 "solve_time": float(self.solve_time),
                 "method": "envelope theorem at the KKT point"}
        return group, attrs

    @classmethod
    def from_group(cls, group: dict[str, Any], attrs: dict[str, Any]) -> Sensitivities:
        """The table stored by :meth:`to_group`."""
        def col(name: str) -> np.ndarray:
            return np.atleast_1d(np.asarray(group[name].data))

        keys, units = col("key"), col("unit")
        values, pct = col("value").astype(float), col("per_percent").astype(float)
        pars = col("parameter").astype(float) if "parameter" in group else np.full(
            keys.size, np.nan)
        entries = tuple(Sensitivity(str(k), float(v), str(u), float(q), float(a))
                        for k, v, u, q, a in zip(keys, values, units, pct, pars, strict=True))
        return cls(entries, lap_time=float(attrs.get("lap_time", np.nan)),
                   cost=float(attrs.get("cost", 0.0)),
                   solve_time=float(attrs.get("solve_time", np.nan)))

    def figure(self, title: str = "") -> Any:
        """Bar chart of the lap-time change per +1 % of each parameter [ms], largest on top
        (the CLI's ``<stem>_sensitivities.png``).  Nothing is written."""
        import matplotlib.pyplot as plt

        e = self.entries[::-1]
        fig, ax = plt.subplots(figsize=(8, 1.2 + 0.45 * max(len(e), 1)))
        vals = np.array([x.per_percent * 1e3 for x in e])
        colours = ["tab:red" if v > 0 else "tab:blue" for v in vals]
        ax.barh(np.arange(len(e)), vals, color=colours)
        ax.set_yticks(np.arange(len(e)), [x.key for x in e])
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel("lap-time change for +1 % of the parameter [ms] (red: slower)")
        for i, x in enumerate(e):
            right = vals[i] >= 0
            ax.annotate(f"{x.value:.3g} {x.value_unit}", (vals[i], i),
                        xytext=(4 if right else -4, 0), textcoords="offset points",
                        ha="left" if right else "right", va="center", fontsize=8)
        lim = max(float(np.abs(vals).max()) if vals.size else 1.0, 1e-9) * 1.6
        ax.set_xlim(-lim, lim)
        ax.set_title(title or "lap-time sensitivities at the optimum")
        fig.tight_layout()
        return fig

    def table(self) -> str:
        """The printed table: key, parameter value, dT/dp, unit, dT per 1 %."""
        k = max([22, *(len(e.key) for e in self.entries)])  # car keys run to 35 characters
        u = max([12, *(len(e.value_unit) for e in self.entries)])
        rows = [f"{'parameter':<{k}} {'value':>12} {'dT/dp':>13} {'unit':<{u}} "
                f"{'dT per +1 %':>12}"]
        for e in self.entries:
            rows.append(f"{e.key:<{k}} {e.parameter:>12.6g} {e.value:>13.5e} "
                        f"{e.value_unit:<{u}} {e.per_percent * 1e3:>9.3f} ms")
        return "\n".join(rows)


@dataclass(frozen=True, eq=False)
class KktPoint:
    """A solved problem's primal-dual point: what :func:`lap_sensitivities` and
    :func:`finite_difference` need.

    Attributes
    ----------
    problem : OcpProblem
        The final problem (its ``p0`` at the solution: copied into :attr:`p`).
    v, lam_x, lam_g : numpy.ndarray
        IPOPT's scaled decision vector and multipliers.
    p : numpy.ndarray
        The parameter vector of the solve.
    converged : bool
    solve_time : float
        Wall time of the lap's IPOPT solves [s], all stages.
    ipopt : Any
        The IPOPT settings of the solve (for the re-solves).
    expand : bool
        The solver's derivative back end expanded the NLP to SX.
    """

    problem: OcpProblem
    v: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    p: np.ndarray
    converged: bool
    solve_time: float
    ipopt: Any = None
    expand: bool = False

    @property
    def keys(self) -> tuple[str, ...]:
        """The named parameters of the problem (:func:`parameter_keys`)."""
        return parameter_keys(self.problem)


def solve_lap_kkt(car: Any, track: Any, settings: Any, *, mode: str, friction: float = 1.0,
                  progress: Callable[[str], None] | None = None
                  ) -> tuple[StrategyOutcome, KktPoint]:
    """:func:`lsd_ocp.ocp.strategy.solve_lap` that also returns the final KKT point.

    The same strategy (:func:`~lsd_ocp.ocp.strategy.solve_lap_outcome` hands back the final
    IPOPT outcome that :func:`~lsd_ocp.ocp.strategy.solve_lap` drops).
    """
    from lsd_ocp.ocp import strategy

    result, problem, outcome, build_time = strategy.solve_lap_outcome(
        car, track, settings, mode=mode, friction=friction, progress=progress)
    kkt = KktPoint(problem=problem, v=np.array(outcome.v), lam_x=np.array(outcome.lam_x),
                   lam_g=np.array(outcome.lam_g), p=np.array(problem.p0),
                   converged=bool(outcome.converged), solve_time=float(result.solve_time),
                   ipopt=settings.ipopt,
                   expand=strategy.derivative_backend(settings) == "expand")
    return strategy.StrategyOutcome(result, problem, build_time), kkt


def sensitivity_function(problem: OcpProblem) -> ca.Function:
    """``"lap_sensitivity"``: inputs ``x`` (scaled decision vector), ``p``, ``lam_g``; output
    ``dT_dp`` = ``nominal_time * d(f + lam_g^T g)/dp`` over :func:`parameter_keys` [s per unit].

    Built on the problem's own NLP graph (``problem.nlp``: nothing is rebuilt), one reverse
    sweep; cached per problem structure (namespace ``ocp_nlp`` of :data:`lsd_ocp.cache.CACHE`,
    beside the graph it differentiates).
    """
    keys = parameter_keys(problem)
    entry = ("lap_sensitivity", keys)
    hit = CACHE.get("ocp_nlp", entry, group=problem.key)
    if hit is not None and hit[0] is problem.model:
        return hit[1]
    nlp = problem.nlp
    x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
    lam = ca.MX.sym("lam_g", g.numel())
    lagrangian = f + ca.dot(lam, g)
    grad = ca.gradient(lagrangian, p)
    layout = problem.parameters
    rows = [layout.slice(k).start for k in keys]
    t_nom = layout.get(p, "nominal_time")
    fn = ca.Function("lap_sensitivity", [x, p, lam], [t_nom * grad[rows]],
                     ["x", "p", "lam_g"], ["dT_dp"])
    CACHE.put("ocp_nlp", entry, (problem.model, fn), group=problem.key,
              size=problem.n_variables)
    return fn


def lap_sensitivities(kkt: KktPoint, keys: Iterable[str] | None = None, *,
                      lap_time: float = float("nan")) -> Sensitivities:
    """``dT*/dp`` of the named parameters ``keys`` (default: all, :func:`parameter_keys`) at the
    KKT point, by the envelope theorem (module docstring), in one Function evaluation.

    Raises
    ------
    SolverError
        The lap did not converge: its point is not a KKT point, the derivative means nothing.
    InputError
        A key is not a parameter of the problem (the message lists the valid ones).
    """
    valid = kkt.keys
    chosen = check_keys(keys, valid)
    if not kkt.converged:
        raise SolverError("sensitivities: the lap did not converge, so its point is not a KKT "
                          "point of the NLP; no sensitivities are computed")
    t0 = time.perf_counter()
    fn = sensitivity_function(kkt.problem)
    dT = np.array(fn(kkt.v, kkt.p, kkt.lam_g), dtype=float).ravel()
    cost = time.perf_counter() - t0
    units = _units()
    layout = kkt.problem.parameters
    entries = []
    for key in chosen:
        value = float(dT[valid.index(key)])
        par = float(kkt.p[layout.slice(key).start])
        entries.append(Sensitivity(key=key, value=value, unit=units.get(key, "1"),
                                   per_percent=value * par / 100.0, parameter=par))
    return Sensitivities(tuple(entries), lap_time=lap_time, cost=cost,
                         solve_time=kkt.solve_time)


def lap_time_of(problem: OcpProblem, v: np.ndarray, p: np.ndarray | None = None) -> float:
    """The lap time [s] of the scaled decision vector ``v``: the collocation quadrature of
    ``S_f`` (Eq 7.22), as :func:`lsd_ocp.ocp.result.make_result` computes it."""
    from lsd_ocp.ocp.problem import point_parameters

    p = problem.p0 if p is None else p
    _, Zc, W = (np.array(a, dtype=float) for a in problem.unpack(v))
    d = problem.colloc.degree
    layout = problem.parameters
    kap = np.asarray(p[layout.slice("kappa")], dtype=float)[None, :]
    mp = problem.model.parameters
    params = point_parameters(mp, np.asarray(p[layout.prefix(mp)], dtype=float),
                              np.asarray(p[layout.slice("friction_profile")], dtype=float))
    Sf = np.array(problem.model.rhs.map(Zc.shape[1])(Zc, np.repeat(W, d, axis=1), kap,
                                                      params)[1], dtype=float).ravel()
    steps = np.asarray(getattr(problem, "steps", None) if getattr(problem, "steps", None)
                       is not None else np.full(problem.N, problem.h), dtype=float).ravel()
    return float((steps * (Sf.reshape(problem.N, -1) @ problem.colloc.B)).sum())


@dataclass(frozen=True)
class FiniteDifference:
    """A central difference of two warm-started re-solves (:func:`finite_difference`)."""

    key: str
    value: float
    t_plus: float
    t_minus: float
    step: float
    converged: bool
    solve_time: float
    iterations: int


def finite_difference(kkt: KktPoint, key: str, *, rel: float = 0.01) -> FiniteDifference:
    """``(T(p (1 + rel)) - T(p (1 - rel))) / (2 rel p)`` [s per unit]: two re-solves of the
    same built problem from the KKT point (primal-dual warm start), the parameter restored
    afterwards.  ``converged`` says both re-solves converged."""
    from lsd_ocp.ocp.solve import solve

    check_keys([key], kkt.keys)
    problem = kkt.problem
    saved = problem.p0.copy()
    sl = problem.parameters.slice(key)
    p_value = float(kkt.p[sl.start])
    times, ok, wall, iters = [], True, 0.0, 0
    try:
        for sign in (1.0, -1.0):
            problem.p0[:] = kkt.p
            problem.p0[sl] = p_value * (1.0 + sign * rel)
            out = solve(problem, kkt.ipopt, x0=kkt.v, lam_x0=kkt.lam_x, lam_g0=kkt.lam_g,
                        expand=kkt.expand, warm=True)
            ok = ok and out.converged
            wall += out.solve_time
            iters += out.iterations
            times.append(lap_time_of(problem, out.v, problem.p0))
    finally:
        problem.p0[:] = saved
    step = 2.0 * rel * p_value
    return FiniteDifference(key=key, value=(times[0] - times[1]) / step, t_plus=times[0],
                            t_minus=times[1], step=step, converged=ok, solve_time=wall,
                            iterations=iters)
