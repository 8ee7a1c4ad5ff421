"""Initial guesses of the transient OCP: a speed profile on the centreline, dressed as states.

Two speed profiles:

* :func:`qss_profile` -- the QSS lap (thesis Sec 5.3) over the car's GG-V map
  (:mod:`lsd_ocp.qss.pipeline`, kept per car and friction in :data:`lsd_ocp.cache.CACHE`);
* :func:`simple_profile` -- a point-mass profile: cornering limit ``sqrt(mu g / |kappa|)``,
  forward pass with ``min(mu g, P_max / (m U))`` and backward pass with ``mu g``
  (``mu = SIMPLE_MU * friction``, ``friction`` the road friction scale λμ of Sec 7.3.1).

:func:`guess_from_profile` turns ``U(s)``, ``ax(s)`` into every OCP state on the mesh: on the
centreline (``n = psi = V = 0``), ``r = U kappa``, free-rolling wheel speeds of the corner
velocities, quasi-static loads, kinematic steer ``delta = l kappa`` and the wheel torque
``gamma_t = (m ax + F_drag) R``; the control rates are the time derivatives of the controls.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lsd_ocp.models.loads import load_params, normal_loads
from lsd_ocp.models.vehicle import chassis_params
from lsd_ocp.qss.line import (  # the line's QP lives with the QSS lap that drives it
    LINE_MARGIN,
    bounded_least_squares,
    curvature_operator,
    line_problem,
    min_curvature_line,
)

__all__ = [
    "GUESS_MAP_POINTS",
    "LINE_MARGIN",
    "SIMPLE_MU",
    "SIMPLE_V_MAX",
    "Profile",
    "bounded_least_squares",
    "car_ggv_map",
    "curvature_operator",
    "guess_from_profile",
    "line_problem",
    "min_curvature_line",
    "qss_profile",
    "simple_profile",
]

#: Friction coefficient of the point-mass guess (below the slick's ~1.5 peak: a guess should
#: be feasible rather than optimal), -.
SIMPLE_MU = 1.2
#: Top speed of the point-mass guess, m/s.
SIMPLE_V_MAX = 70.0
#: Initial bias magnitude T_mag of the optimal-LSD guess, Nm (small: tanh(dw/eps) ~ 0 anyway).
GUESS_T_MAG = 100.0
#: Boundary points per envelope of the guess's GG-V map (at the 7 speeds of
#: :func:`lsd_ocp.qss.pipeline.map_speeds`).
GUESS_MAP_POINTS = 37


@dataclass(frozen=True)
class Profile:
    """A speed profile along the centreline: ``s`` [m], ``U`` [m/s], ``ax`` [m/s^2], time [s];
    optionally on a racing line: offset ``n`` [m, + right], heading ``psi`` [rad] and the
    line's curvature ``kappa`` [1/m] at the same samples (None: the centreline)."""

    s: np.ndarray
    U: np.ndarray
    ax: np.ndarray
    time: float
    source: str
    n: np.ndarray | None = None
    psi: np.ndarray | None = None
    kappa: np.ndarray | None = None


def simple_profile(track: Any, car: Any, friction: float = 1.0) -> Profile:
    """Point-mass speed profile on ``track``'s samples (see the module docstring)."""
    s = np.asarray(track.s, dtype=float)
    kap = np.asarray(track.kappa, dtype=float)
    g = 9.81
    mu = SIMPLE_MU * friction
    m = float(car.vehicle.mass)
    P = float(car.limits.max_power)
    vlim = np.minimum(np.sqrt(mu * g / np.maximum(np.abs(kap), 1e-6)), SIMPLE_V_MAX)
    ds = np.diff(s)

    def passes(v0: float) -> np.ndarray:
        v = vlim.copy()
        v[0] = min(v[0], v0)
        for k in range(len(ds)):  # forward: traction and power
            a = min(mu * g, P / (m * max(v[k], 1.0)))
            v[k + 1] = min(v[k + 1], np.sqrt(v[k] ** 2 + 2 * a * ds[k]))
        for k in range(len(ds) - 1, -1, -1):  # backward: braking
            v[k] = min(v[k], np.sqrt(v[k + 1] ** 2 + 2 * mu * g * ds[k]))
        return v

    if track.closed:
        v = passes(float(vlim.min()))
        v = passes(float(v[-1]))  # periodic: start from the end speed of the first sweep
    else:
        v = passes(SIMPLE_V_MAX)
    ax = np.gradient(v**2 / 2.0, s)
    t = float(np.sum(2.0 * ds / (v[1:] + v[:-1])))
    return Profile(s=s, U=v, ax=ax, time=t, source="simple")


def car_ggv_map(car: Any, friction: float = 1.0) -> Any:
    """The car's GG-V map behind :func:`qss_profile` (the ``gg`` settings at
    :data:`GUESS_MAP_POINTS` points, the speeds of the QSS lap job; IPOPT, about 4 s), kept per
    car and friction in the process (:func:`lsd_ocp.qss.pipeline.ggv_map`, ``reuse=True``)."""
    from lsd_ocp.qss.pipeline import ggv_map, map_speeds

    return ggv_map(car, friction=friction, speeds=map_speeds(car), points=GUESS_MAP_POINTS,
                   reuse=True).ggv_map()


def qss_profile(track: Any, car: Any, friction: float = 1.0,
                start_speed: float | None = None, on_line: bool = False) -> Profile:
    """The QSS lap over the car's GG-V map (7 speeds x 37 points; kept per car and friction),
    on the centreline or (``on_line``) on the minimum-curvature line (:func:`min_curvature_line`).
    """
    from lsd_ocp.qss.pipeline import lap_on_track

    ggv = car_ggv_map(car, friction)
    s, kappa = track.s, track.kappa
    line = min_curvature_line(track) if on_line else None
    s_q, k_q = (line[3], line[2]) if line is not None else (s, kappa)
    lap = lap_on_track(ggv, s_q, k_q, closed=bool(track.closed), start_speed=start_speed)
    if track.closed:
        s = s[:-1]
    U, ax = np.asarray(lap.U), np.asarray(lap.ax)
    if track.closed:  # repeat the first sample at s = length
        U, ax, s = np.r_[U, U[0]], np.r_[ax, ax[0]], np.r_[s, track.length]
    if line is None:
        return Profile(s=np.asarray(s), U=U, ax=ax, time=float(lap.lap_time), source="qss")
    return Profile(s=np.asarray(s), U=U, ax=ax, time=float(lap.lap_time), source="qss_line",
                   n=line[0], psi=line[1], kappa=line[2])


def guess_from_profile(model: Any, profile: Profile, track: Any, s_nodes: np.ndarray,
                       s_colloc: np.ndarray) -> dict:
    """OCP states and rates on the mesh from a speed profile (see the module docstring).

    Returns
    -------
    dict
        ``Zn`` (n_z, N+1), ``Zc`` (n_z, N d), ``W`` (n_w, N) in physical units and ``time``
        (the profile's time, s).
    """
    car = model.transient.car
    s_all = np.concatenate([s_nodes, s_colloc.ravel()])
    Z = _states_at(model, car, profile, track, s_all)
    n_nodes = s_nodes.size
    Zn, Zc = Z[:, :n_nodes], Z[:, n_nodes:]
    # rates: d(control)/dt = d(control)/ds * U, per interval from the node values
    N = n_nodes - 1
    h = np.diff(s_nodes)
    U_mid = 0.5 * (Zn[0, 1:] + Zn[0, :-1])
    W = np.zeros((model.n_w, N))
    for i, name in enumerate(model.w_names):
        k = model.index(name.removesuffix("_rate"))
        W[i] = np.clip((Zn[k, 1:] - Zn[k, :-1]) / h * U_mid, -0.95 * model.w_scale[i],
                       0.95 * model.w_scale[i])
    return {"Zn": Zn, "Zc": Zc, "W": W, "time": profile.time}


def _states_at(model: Any, car: Any, prof: Profile, track: Any, s: np.ndarray) -> np.ndarray:
    cp = chassis_params(car)
    lp = load_params(car)
    sw = np.asarray(s, dtype=float)
    if track.closed:
        sw = np.mod(sw, track.length)
    U = np.interp(sw, prof.s, prof.U)
    ax = np.interp(sw, prof.s, prof.ax)
    kap = track.kappa_at(sw) if prof.kappa is None else np.interp(sw, prof.s, prof.kappa)
    n_g = 0.0 * U if prof.n is None else np.interp(sw, prof.s, prof.n)
    psi_g = 0.0 * U if prof.psi is None else np.interp(sw, prof.s, prof.psi)
    r = U * kap
    ay = U * r
    # free-rolling wheel speeds of the corner velocities U -/+ r t/2 (Eq 4.38-4.41)
    om = [(U + r * cp.t_f / 2) / cp.R_f, (U - r * cp.t_f / 2) / cp.R_f,
          (U + r * cp.t_r / 2) / cp.R_r, (U - r * cp.t_r / 2) / cp.R_r]
    Fz = [np.array([float(v) for v in np.atleast_1d(f)]) for f in
          _loads(ax, ay, U, lp)]
    drag = 0.5 * cp.C_d * cp.rho * cp.A_f * U**2
    gamma = (cp.m * ax + drag) * cp.R_r
    lim = car.limits
    gamma = np.minimum(gamma, 0.98 * lim.max_power / np.maximum(U / cp.R_r, 1.0))
    delta = np.clip((cp.a + cp.b) * kap, -0.9 * lim.max_steer, 0.9 * lim.max_steer)
    values = {
        "U": U, "V": 0.0 * U, "r": r, "omega1": om[0], "omega2": om[1], "omega3": om[2],
        "omega4": om[3], "omega34": 0.5 * (om[2] + om[3]), "omega12": 0.5 * (om[0] + om[1]),
        "Fz1": Fz[0], "Fz2": Fz[1], "Fz3": Fz[2], "Fz4": Fz[3], "n": n_g, "psi": psi_g,
        "delta": delta, "gamma_t": gamma, "T_mag": np.full_like(U, GUESS_T_MAG),
    }
    out = np.zeros((model.n_z, s.size))
    diff = model.diff
    for i, name in enumerate(model.z_names):
        if name in values:
            out[i] = values[name]
        elif diff is not None and name in diff.x_names:
            out[i] = float(diff.x0[list(diff.x_names).index(name)])
    return out


def _loads(ax: np.ndarray, ay: np.ndarray, U: np.ndarray, lp: Any) -> list:
    import casadi as ca

    res = normal_loads(ca.DM(ax), ca.DM(ay), ca.DM(U), lp)
    return [np.array(f, dtype=float).ravel() for f in res]


#: Margin of the bias magnitude over the locked axle's bias when an optimal-LSD guess is made
#: from a locked solution: T_mag = LOCKED_MARGIN_FACTOR |T_bias| + LOCKED_MARGIN_NM, Nm.
LOCKED_MARGIN_FACTOR = 1.25
LOCKED_MARGIN_NM = 50.0


def passive_capacity(model: Any, gamma_t: np.ndarray) -> np.ndarray:
    """Static clutch capacity [Nm] of a passive model's differential at ``gamma_t`` [Nm]
    (locked, ``dw = 0``; the driven axle's share of ``gamma_t`` is the input torque, as in
    :func:`lsd_ocp.ocp.problem.build_ocp_model`)."""
    from lsd_ocp.models.differential import build_differential
    from lsd_ocp.models.transient import driven_axle_torque

    tm = model.transient
    static = build_differential(tm.car.differential, dynamic=False)
    g = np.asarray(gamma_t, dtype=float).ravel()
    T_in = np.asarray(driven_axle_torque(g, tm.k_drive, tm.k_brake, tm.layout, tm.eps_gamma),
                      dtype=float).ravel()
    out = static.function.map(g.size)(T_in[None, :], np.zeros((1, g.size)),
                                      np.zeros((0, g.size)), np.zeros((0, g.size)))
    return np.array(out[1], dtype=float).ravel()


def guess_from_solution(model: Any, src_model: Any, Zn: np.ndarray, Zc: np.ndarray,
                        W: np.ndarray, T_bias_n: np.ndarray, T_bias_c: np.ndarray,
                        eps_dw: float, stick: bool = True) -> dict:
    """Map a solution of ``src_model`` (same mesh) onto the states of ``model``, by name.

    A locked solution becomes an optimal-LSD guess that reproduces it: the driven wheels
    split around the axle speed by ``dw = -eps_dw atanh(T_bias / T_mag)`` with the magnitude
    ``T_mag = LOCKED_MARGIN_FACTOR |T_bias| + LOCKED_MARGIN_NM``, so that
    ``-T_mag tanh(dw / eps_dw)`` equals the locked bias.  ``T_bias_n`` / ``T_bias_c`` are the
    source's bias at the nodes / collocation points [Nm].  With the stick-slip clutch law
    (``stick``) the wheels stay together (``dw = 0``), which that law maps to the locked bias
    as long as it is within the capacity.  For a passive model the magnitude
    is the clutch's static capacity (:func:`passive_capacity`) and the lagged capacity state
    starts at it; where the locked bias exceeds it the guess slips (``dw`` clipped at
    ``eps_dw atanh(0.999)``).
    """

    caps: tuple = (None, None)
    if model.mode == "passive":  # one evaluation of the clutch for nodes and points
        g_idx = src_model.z_names.index("gamma_t")
        cap = passive_capacity(model, np.concatenate([Zn[g_idx], Zc[g_idx]]))
        caps = (cap[:Zn.shape[1]], cap[Zn.shape[1]:])

    def convert(Z: np.ndarray, T_bias: np.ndarray, T_cap: np.ndarray | None) -> np.ndarray:
        src = {name: Z[i] for i, name in enumerate(src_model.z_names)}
        if T_cap is not None:
            # the clutch decides: the split that gives the locked bias where the capacity
            # allows it, a slipping axle (|dw| of a few eps_dw) where it does not
            T_mag = T_cap + 1e-6
            for i, name in enumerate(model.diff.x_names):
                src[name] = T_mag if model.diff.x_units[i] == "Nm" else np.full_like(
                    T_mag, float(model.diff.x0[i]))
        elif stick:
            # on the edge of sticking: the locked bias is kept, and the capacity's gradient
            # says at once where letting the wheels slip would pay
            T_mag = np.abs(T_bias)
        else:
            T_mag = LOCKED_MARGIN_FACTOR * np.abs(T_bias) + LOCKED_MARGIN_NM
        if stick:  # the stick-slip law holds the locked bias with the wheels together
            dw = np.zeros_like(T_bias)
        else:
            dw = -eps_dw * np.arctanh(np.clip(T_bias / T_mag, -0.999, 0.999))
        for pair, (a, b) in (("omega34", ("omega3", "omega4")),
                             ("omega12", ("omega1", "omega2"))):
            if pair in src:
                src[a], src[b] = src[pair] + 0.5 * dw, src[pair] - 0.5 * dw
        src.setdefault("T_mag", T_mag)
        out = np.zeros((model.n_z, Z.shape[1]))
        for i, name in enumerate(model.z_names):
            if name not in src:
                raise ValueError(f"cannot map the {src_model.mode} solution: no {name}")
            out[i] = src[name]
        return out

    Zn_o, Zc_o = convert(Zn, T_bias_n, caps[0]), convert(Zc, T_bias_c, caps[1])
    Wo = np.zeros((model.n_w, W.shape[1]))
    for i, name in enumerate(model.w_names):
        if name in src_model.w_names:
            Wo[i] = W[src_model.w_names.index(name)]
    return {"Zn": Zn_o, "Zc": Zc_o, "W": Wo}


def guess_from_mesh(problem: Any, v: np.ndarray, s_nodes: np.ndarray, s_colloc: np.ndarray,
                    time: float) -> dict:
    """A solution on ``problem``'s mesh, interpolated onto another mesh (mesh sequencing).

    States are interpolated linearly in ``s`` through the source's nodes and collocation
    points (periodically on a closed track); each target interval takes the rate of the source
    interval that contains its midpoint.  ``time`` [s] is the source's time.
    """
    Zn, Zc, W = (np.array(a, dtype=float) for a in problem.unpack(v))
    s_src = np.concatenate([problem.s_nodes, problem.s_colloc.ravel()])
    Z_src = np.concatenate([Zn, Zc], axis=1)
    order = np.argsort(s_src, kind="stable")
    s_src, Z_src = s_src[order], Z_src[:, order]
    s_src, first = np.unique(s_src, return_index=True)
    Z_src = Z_src[:, first]
    L = float(problem.s_nodes[-1])
    period = L if problem.closed else None

    def at(s: np.ndarray) -> np.ndarray:
        return np.vstack([np.interp(s, s_src, z, period=period) for z in Z_src])

    mid = 0.5 * (s_nodes[1:] + s_nodes[:-1])
    k = np.clip(np.searchsorted(problem.s_nodes, mid, side="right") - 1, 0, problem.N - 1)
    return {"Zn": at(s_nodes), "Zc": at(np.asarray(s_colloc).ravel()), "W": W[:, k],
            "time": float(time)}
