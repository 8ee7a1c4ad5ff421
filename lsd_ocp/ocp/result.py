"""The result of one transient run: named arrays with units, status and statistics.

:func:`make_result` evaluates the solution on the mesh nodes (states, controls, model outputs,
time, lock state and wear energy); :meth:`TransientResult.to_group` / :func:`from_group`
convert to and from the HDF5 group ``lap`` of :mod:`lsd_ocp.results`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lsd_ocp import results
from lsd_ocp.models.differential import LOCK_THRESHOLD
from lsd_ocp.ocp.problem import OUTPUT_NAMES as OUTPUT_UNITS
from lsd_ocp.ocp.problem import point_parameters

__all__ = ["GROUP", "TransientResult", "from_group", "make_result", "wear_energy"]

#: Name of the HDF5 group.
GROUP = "lap"


@dataclass
class TransientResult:
    """One solved (or failed) transient problem.

    Attributes
    ----------
    arrays : dict
        Name -> :class:`lsd_ocp.results.Var` (data, units, dims, description) on the nodes.
    lap_time : float
        Manoeuvre / lap time [s] (the collocation quadrature of Eq 7.22).
    converged : bool
        IPOPT reported success.
    ipopt_status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations (all homotopy steps).
    solve_time : float
        Wall time of the IPOPT solves [s].
    attrs : dict
        Further scalar attributes (mode, mesh, build time, wear totals ...).
    """

    arrays: dict[str, results.Var]
    lap_time: float
    converged: bool
    ipopt_status: str
    iterations: int
    solve_time: float
    attrs: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return np.asarray(self.arrays[name].data)

    @property
    def success(self) -> bool:
        """Alias of ``converged`` (SciPy ``OptimizeResult`` style)."""
        return self.converged

    def to_group(self) -> tuple[dict[str, results.Var], dict[str, Any]]:
        """The ``lap`` group's variables and attributes."""
        attrs = {
            "lap_time": float(self.lap_time),
            "converged": bool(self.converged),
            "ipopt_status": str(self.ipopt_status),
            "iterations": int(self.iterations),
            "solve_time": float(self.solve_time),
            "method": "transient",
            **self.attrs,
        }
        return dict(self.arrays), attrs


def from_group(variables: dict[str, results.Var], attrs: dict[str, Any]) -> TransientResult:
    """Rebuild a :class:`TransientResult` from a ``lap`` group read by ``results.read``."""
    attrs = dict(attrs)
    core = {k: attrs.pop(k) for k in ("lap_time", "converged", "ipopt_status", "iterations",
                                      "solve_time")}
    attrs.pop("method", None)
    return TransientResult(
        arrays=dict(variables),
        lap_time=float(core["lap_time"]),
        converged=bool(core["converged"]),
        ipopt_status=str(core["ipopt_status"]),
        iterations=int(core["iterations"]),
        solve_time=float(core["solve_time"]),
        attrs=attrs,
    )


def wear_energy(s: np.ndarray, Fx: np.ndarray, slip: np.ndarray, Fz: np.ndarray,
                Fz_ref: float) -> np.ndarray:
    """Cumulative longitudinal wear energy of one tyre, Eq 7.39 [J].

    ``W_f(s) = int_0^s |F_x kappa| F_z / F_zref ds'`` by the trapezoid rule on the nodes.
    """
    f = np.abs(np.asarray(Fx) * np.asarray(slip)) * np.asarray(Fz) / Fz_ref
    return np.r_[0.0, np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(s))]


def make_result(problem: Any, v: np.ndarray, outcome_like: dict, track: Any) -> TransientResult:
    """Evaluate the solution ``v`` (scaled decision vector) of ``problem`` on its nodes.

    ``outcome_like`` holds ``converged``, ``status``, ``iterations``, ``solve_time`` and
    optional extra attributes under ``attrs``.
    """
    model = problem.model
    Zn, Zc, W = (np.array(a, dtype=float) for a in problem.unpack(v))
    N = problem.N
    s = problem.s_nodes
    params = problem.model_parameters
    W_nodes = np.concatenate([W, W[:, -1:]], axis=1)  # the rate held over each interval
    kap_n = track.kappa_at(s)
    outs = model.outputs.map(N + 1)(Zn, W_nodes, kap_n[None, :],
                                    point_parameters(model.parameters, params,
                                                     track.friction_at(s)))
    O = {k: np.array(outs[i], dtype=float) for i, k in enumerate(model.outputs.name_out())}
    # time: collocation quadrature of Sf per interval
    Sf_c = np.array(model.rhs.map(N * problem.colloc.degree)(
        Zc, np.repeat(W, problem.colloc.degree, axis=1),
        track.kappa_at(problem.s_colloc.ravel())[None, :],
        point_parameters(model.parameters, params,
                         track.friction_at(problem.s_colloc.ravel())))[1],
        dtype=float).ravel()
    steps = np.asarray(getattr(problem, "steps", np.full(N, problem.h)), dtype=float)
    dt = steps * (Sf_c.reshape(N, -1) @ problem.colloc.B)
    t = np.r_[0.0, np.cumsum(dt)]
    V = results.Var
    d1 = ("s",)
    arr: dict[str, results.Var] = {
        "s": V(s, "m", d1, "distance along the centreline"),
        "t": V(t, "s", d1, "time"),
        "kappa": V(kap_n, "1/m", d1, "centreline curvature, + right-hand turn"),
    }
    for i, (name, unit) in enumerate(zip(model.z_names, model.z_units, strict=True)):
        arr[name] = V(Zn[i], unit, d1)
    omega = O["omega"]
    for i in range(4):
        arr[f"omega{i + 1}"] = V(omega[i], "rad/s", d1, f"wheel {i + 1} speed")
    for i, (name, unit) in enumerate(zip(model.w_names, model.w_units, strict=True)):
        arr[name] = V(W_nodes[i], unit, d1, "time rate, constant over each interval")
    arr["T_bias"] = V(O["T_bias"].ravel(), "Nm", d1, "T_left - T_right of the driven axle")
    arr["T_lock"] = V(0.5 * O["T_bias"].ravel(), "Nm",
                      d1, "thesis Ch 7 locking torque (T3 - T4) / 2 (Eq 7.3)")
    arr["dw"] = V(O["dw"].ravel(), "rad/s", d1, "omega_left - omega_right, driven axle")
    lock = np.abs(O["dw"].ravel()) < LOCK_THRESHOLD
    arr["lock_state"] = V(lock.astype(np.int8), "1", d1,
                          f"1 where |omega_L - omega_R| < {LOCK_THRESHOLD} rad/s")
    arr["speed"] = V(np.hypot(Zn[0], Zn[1]), "m/s", d1, "sqrt(U^2 + V^2)")
    for k in ("N_diff", "ax", "ay", "power", "n_front", "n_rear", "T_cap"):
        arr[k] = V(O[k].ravel(), OUTPUT_UNITS[k], d1)
    d2 = ("wheel", "s")
    for k in ("Fx", "Fy", "Fz_ss", "slip_ratio", "slip_angle", "T_wheel"):
        arr[k] = V(O[k], OUTPUT_UNITS[k], d2)
    arr["wheel"] = V(np.arange(1, 5), "1", ("wheel",), "1 FL, 2 FR, 3 RL, 4 RR")
    # wear energy of the driven wheels, Eq 7.39-7.40
    car = model.transient.car
    fz_ref = float(car.vehicle.mass) * 9.81 / 4.0
    driven = (2, 3) if model.transient.layout == "rwd" else (0, 1)
    Fz = np.stack([Zn[model.index(f"Fz{i + 1}")] for i in range(4)])
    wear = np.stack([wear_energy(s, O["Fx"][i], O["slip_ratio"][i], Fz[i], fz_ref)
                     for i in driven])
    arr["wear_energy"] = V(wear, "J", ("driven_wheel", "s"),
                           "cumulative longitudinal wear energy, Eq 7.39 (F_zref = m g / 4)")
    arr["driven_wheel"] = V(np.array([i + 1 for i in driven]), "1", ("driven_wheel",))
    if track is not None:
        x, y = track.to_xy(s, Zn[model.index("n")])
        arr["x"] = V(x, "m", d1, "racing line, global x")
        arr["y"] = V(y, "m", d1, "racing line, global y")
    attrs = {
        "mode": model.mode,
        "intervals": N,
        "mesh_step": problem.h,
        "collocation": f"{problem.colloc.scheme}-{problem.colloc.degree}",
        "closed": problem.closed,
        "n_variables": problem.n_variables,
        "n_constraints": problem.n_constraints,
        "friction": problem.parameter("friction"),
        "eps_dw": problem.parameter("eps_dw"),
        "wear_energy_total": float(wear[:, -1].sum()),
        "locked_fraction": float(lock.mean()),
        **outcome_like.get("attrs", {}),
    }
    return TransientResult(
        arrays=arr,
        lap_time=float(t[-1]),
        converged=bool(outcome_like["converged"]),
        ipopt_status=str(outcome_like["status"]),
        iterations=int(outcome_like["iterations"]),
        solve_time=float(outcome_like["solve_time"]),
        attrs=attrs,
    )

