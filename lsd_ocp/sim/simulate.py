"""Closed-loop time simulation of the 7-DOF model (thesis Ch. 4, Sec 6.3.2).

The vehicle Function takes the load-transfer accelerations ``a_lt`` as an input (see
:func:`lsd_ocp.models.vehicle.build_vehicle`).  In the time simulation they must equal the
model's own accelerations, which depend on the loads through the tyre forces: an algebraic
loop.  It is closed exactly by integrating a semi-explicit DAE with CasADi's ``idas``:

* differential states ``x = [U, V, r, omega1..4, diff states, X, Y, psi]`` (chassis, wheels,
  position and heading in the track frame, see :mod:`lsd_ocp.sim.driver`);
* algebraic states ``z = a_lt = [ax, ay]`` with ``0 = z - (ax, ay)(x, u, z)``;
* parameters ``p = [u, friction]``: the driver's inputs, held over each sample (zero-order
  hold, ``sim.step``).

Along the run the model is linearised every ``linearise_every`` seconds with the same
Function as the QSS maps (:func:`lsd_ocp.qss.linear.build_linearisation`) at the simulated
state, inputs and accelerations, and the dominant eigenvalue recorded (Fig 6.11b).  At the
``check_times`` the QSS trim at the simulated (U, ax, ay) is solved and its eigenvalue compared
(Table 6.4).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import casadi as ca
import numpy as np

from lsd_ocp import interrupt
from lsd_ocp.errors import InputError
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.linear import build_linearisation, dominant_eig, linearise_points
from lsd_ocp.sim.driver import Driver, PathFollower


@dataclass
class SimResult:
    """Time histories of one run (SI units; wheel arrays (N, 4) in order FL, FR, RL, RR)."""

    name: str
    t: np.ndarray
    U: np.ndarray
    V: np.ndarray
    r: np.ndarray
    omega: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    psi: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    delta: np.ndarray
    u_tb: np.ndarray
    U_target: np.ndarray
    e_lat: np.ndarray
    offset: np.ndarray
    s: np.ndarray
    kappa: np.ndarray
    T_bias: np.ndarray
    N_diff: np.ndarray
    t_lin: np.ndarray
    eig_max: np.ndarray
    t_check: np.ndarray = field(default_factory=lambda: np.zeros(0))
    check_U: np.ndarray = field(default_factory=lambda: np.zeros(0))
    check_ax: np.ndarray = field(default_factory=lambda: np.zeros(0))
    check_ay: np.ndarray = field(default_factory=lambda: np.zeros(0))
    eig_sim: np.ndarray = field(default_factory=lambda: np.zeros(0))
    eig_qss: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: ``"ok"`` (ran to the end), ``"left_path"`` (the car left the path or stalled) or
    #: ``"integrator_failed"`` (the DAE integrator stopped); the last two only with
    #: ``Simulator.run(..., stop_on_failure=True)``, which returns the run up to the stop.
    status: str = "ok"
    #: One line saying why the run stopped early ("" for ``"ok"``).
    message: str = ""

    UNITS: ClassVar[dict[str, str]] = {
        "t": "s", "U": "m/s", "V": "m/s", "r": "rad/s", "omega": "rad/s", "X": "m", "Y": "m",
        "psi": "rad", "ax": "m/s^2", "ay": "m/s^2", "delta": "rad", "u_tb": "1",
        "U_target": "m/s", "e_lat": "m", "offset": "m", "s": "m", "kappa": "1",
        "T_bias": "N m",
        "N_diff": "N m", "t_lin": "s", "eig_max": "1/s", "t_check": "s", "check_U": "m/s",
        "check_ax": "m/s^2", "check_ay": "m/s^2", "eig_sim": "1/s", "eig_qss": "1/s",
    }

    @property
    def difference_percent(self) -> np.ndarray:
        """|eig_sim - eig_qss| / |eig_qss| at the check times [%] (Table 6.4)."""
        return 100.0 * np.abs(self.eig_sim - self.eig_qss) / np.abs(self.eig_qss)


class Simulator:
    """The DAE integrator, the linearisation and the QSS trim solver of one car."""

    def __init__(self, car, *, friction: float = 1.0, step: float = 0.01, rtol: float = 1e-6,
                 atol: float = 1e-6, diff_inputs: np.ndarray | None = None):
        vm, tyre = build_models(car)
        if vm.bias == "input":
            raise InputError(
                "sim: an exactly locked differential has no bias law to integrate; use a plate "
                "differential with a large preload instead"
            )
        self.car, self.vm, self.friction, self.step = car, vm, float(friction), float(step)
        n_x, n_u = vm.n_x, vm.n_u
        self.n_x, self.n_u = n_x, n_u
        self.diff_inputs = np.zeros(n_u - 3) if diff_inputs is None else np.asarray(diff_inputs)
        x = ca.SX.sym("x", n_x + 3)
        z = ca.SX.sym("z", 2)
        p = ca.SX.sym("p", n_u + 1)
        out = vm.function(x=x[:n_x], u=p[:n_u], a_lt=z, friction=p[n_u])
        U, V, r, psi = x[0], x[1], x[2], x[n_x + 2]
        ode = ca.vertcat(
            out["xdot"],
            U * ca.cos(psi) - V * ca.sin(psi),
            -U * ca.sin(psi) - V * ca.cos(psi),
            r,
        )
        alg = z - ca.vertcat(out["ax"], out["ay"])
        dae = {"x": x, "z": z, "p": p, "ode": ode, "alg": alg}
        opts = {"abstol": atol, "reltol": rtol, "calc_ic": True}
        self.F = ca.integrator("sim", "idas", dae, 0.0, self.step, opts)
        # consistent a_lt for new inputs at a sample (the algebraic states jump with u)
        xp = ca.vertcat(x, p)
        g = ca.Function("alg", [z, xp], [alg])
        self.G = ca.rootfinder("alg_solve", "newton", g, {"abstol": 1e-10})
        self.out = ca.Function(
            "sim_out", [x, z, p],
            [out["ax"], out["ay"], out["kappa"], out["T_bias"], out["N_diff"]],
            ["x", "z", "p"], ["ax", "ay", "kappa", "T_bias", "N_diff"],
        )
        self.lin = build_linearisation(vm)
        self.fs = FeasibilitySolver(vm, tyre, max_sideslip=car.gg.max_sideslip,
                                    min_inside_load=car.gg.min_inside_load)

    # ---------------------------------------------------------------------------------------
    def trim(self, U: float, ax: float, ay: float):
        """The QSS trim (x, u, a_lt) at (U, ax, ay); InputError if it does not converge."""
        sol = self.fs.solve_point(U, ax, ay, self.friction)
        if not sol.success:
            raise InputError(
                f"sim: no quasi-steady state at U = {U:g} m/s, ax = {ax:g}, ay = {ay:g} m/s^2 "
                "(outside the car's envelope?)"
            )
        _, x, u, a = self.fs.point_values(sol, U, ax, ay, self.friction)
        return x, u, a

    def qss_eig(self, U: float, ax: float, ay: float) -> float:
        """Dominant eigenvalue of the QSS trim at (U, ax, ay) [1/s] (NaN if infeasible)."""
        sol = self.fs.solve_point(U, ax, ay, self.friction)
        if not sol.success:
            return float("nan")
        _, x, u, a = self.fs.point_values(sol, U, ax, ay, self.friction)
        A, _ = linearise_points(self.lin, x, u, a, self.friction)
        return float(dominant_eig(A)[0][0])

    def run(self, track, driver_settings, speed_target, duration: float, *,
            start_speed: float, linearise_every: float = 0.1,
            check_times: list[float] | None = None, name: str = "sim",
            stop_on_failure: bool = False) -> SimResult:
        """Integrate from a trimmed start at ``start_speed`` on the path's start.

        The trim is the QSS state at ax = 0 and ay = U^2 kappa(0); the driver's integral is
        initialised to the trim's u_tb so that the run starts without a jump.

        ``speed_target(t, s)`` gives the target speed [m/s] at time t [s] and path distance s
        [m].  The run stops early (InputError) if the car leaves the road by more than 20 m
        or its speed falls below 2 m/s; with ``stop_on_failure`` it returns the run up to that
        sample instead, flagged in :attr:`SimResult.status` and :attr:`SimResult.message` (as
        also when the DAE integrator fails), and the check times after the stop are left out.
        """
        path = PathFollower(track)
        ch = self.car.vehicle
        drv = Driver(driver_settings, path, ch.l, self.car.limits.max_steer)
        kappa0 = float(track.kappa_at(0.0))
        x_t, u_t, a_t = self.trim(start_speed, 0.0, start_speed**2 * kappa0)
        X0, Y0, psi0 = path.point(0.0)
        xk = np.r_[x_t, X0, Y0, psi0]
        zk = np.asarray(a_t, dtype=float)
        if driver_settings.speed_ki > 0:
            drv.integral = (u_t[1] - u_t[2]) / driver_settings.speed_ki
        n = round(duration / self.step)
        status, message = "ok", ""
        rec: dict[str, list] = {k: [] for k in (
            "t", "x", "z", "u", "U_target", "e_lat", "offset", "s", "kappa", "T_bias", "N_diff",
            "u_tb")}
        kappa = np.zeros(4)
        for k in range(n + 1):
            t = k * self.step
            U = float(xk[0])
            delta, info = drv.steer(xk[self.n_x], xk[self.n_x + 1], xk[self.n_x + 2], U)
            U_tgt = float(speed_target(t, info["s"]))
            u_tb, _ = drv.throttle_brake(U_tgt, U, kappa, self.step)
            u = np.r_[delta, max(u_tb, 0.0), max(-u_tb, 0.0), self.diff_inputs]
            pk = np.r_[u, self.friction]
            zk = np.asarray(self.G(zk, np.r_[xk, pk])).ravel()
            interrupt.check()  # a Ctrl-C that CasADi caught (lsd_ocp.interrupt)
            o = self.out(xk, zk, pk)
            kappa = np.asarray(o[2]).ravel()
            for key, val in (("t", t), ("x", xk.copy()), ("z", zk.copy()), ("u", u),
                             ("U_target", U_tgt), ("e_lat", info["e_lat"]),
                             ("offset", info["offset"]),
                             ("s", info["s"]),
                             ("kappa", kappa), ("T_bias", float(o[3])),
                             ("N_diff", float(o[4])), ("u_tb", u_tb)):
                rec[key].append(val)
            if abs(info["offset"]) > 20.0 or U < 2.0:
                message = (f"sim {name}: the car left the path at t = {t:.2f} s "
                           f"(offset {info['offset']:.1f} m, U = {U:.1f} m/s)")
                if not stop_on_failure:
                    raise InputError(message)
                status = "left_path"
                break
            if k == n:
                break
            try:
                res = self.F(x0=xk, z0=zk, p=pk)
            except RuntimeError as exc:
                if not stop_on_failure:
                    raise
                why = str(exc).strip().splitlines()
                message = (f"sim {name}: the DAE integrator failed at t = {t:.2f} s"
                           + (f" ({why[-1].strip()})" if why else ""))
                status = "integrator_failed"
                break
            xk = np.asarray(res["xf"]).ravel()
            zk = np.asarray(res["zf"]).ravel()
        t = np.array(rec["t"])
        Xs, Z, Us = np.array(rec["x"]), np.array(rec["z"]), np.array(rec["u"])
        every = max(1, round(linearise_every / self.step))
        idx = np.arange(0, len(t), every)
        A, _ = linearise_points(self.lin, Xs[idx, : self.n_x], Us[idx], Z[idx], self.friction)
        eig = dominant_eig(A)[0]
        res = SimResult(
            name=name, t=t, U=Xs[:, 0], V=Xs[:, 1], r=Xs[:, 2], omega=Xs[:, 3:7],
            X=Xs[:, self.n_x], Y=Xs[:, self.n_x + 1], psi=Xs[:, self.n_x + 2],
            ax=Z[:, 0], ay=Z[:, 1], delta=Us[:, 0], u_tb=np.array(rec["u_tb"]),
            U_target=np.array(rec["U_target"]), e_lat=np.array(rec["e_lat"]),
            offset=np.array(rec["offset"]), s=np.array(rec["s"]), kappa=np.array(rec["kappa"]),
            T_bias=np.array(rec["T_bias"]),
            N_diff=np.array(rec["N_diff"]), t_lin=t[idx], eig_max=eig, status=status,
            message=message,
        )
        if status != "ok":
            check_times = [tt for tt in check_times or [] if tt <= t[-1]]
        if check_times:
            self.check(res, check_times, Xs, Us, Z)
        return res

    def check(self, res: SimResult, times: list[float], Xs, Us, Z) -> None:
        """Table 6.4: eigenvalues of the run and of the QSS trim at the run's (U, ax, ay)."""
        tc, cu, cax, cay, es, eq = [], [], [], [], [], []
        for tt in times:
            k = int(np.argmin(np.abs(res.t - tt)))
            A, _ = linearise_points(self.lin, Xs[k, : self.n_x], Us[k], Z[k], self.friction)
            U, ax, ay = float(res.U[k]), float(res.ax[k]), float(res.ay[k])
            tc.append(res.t[k])
            cu.append(U)
            cax.append(ax)
            cay.append(ay)
            es.append(float(dominant_eig(A)[0][0]))
            eq.append(self.qss_eig(U, ax, ay))
        res.t_check, res.check_U = np.array(tc), np.array(cu)
        res.check_ax, res.check_ay = np.array(cax), np.array(cay)
        res.eig_sim, res.eig_qss = np.array(es), np.array(eq)
