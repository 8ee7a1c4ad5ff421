"""Where the transient solve's time floor is: the same collocation NLP solved by IPOPT with its
bundled linear solvers and by fatrop, the structure-exploiting OCP solver bundled with CasADi.

One stage of the transient lap (issue 5): the locked-axle problem on an open track, solved
cold from the QSS guess (default: the 90-degree bend at 2 m, 124 intervals, degree 3).  For
each solver the script prints iterations, wall time of the solve, the time spent in function
evaluations and the rest (the linear algebra of the search direction), the time per
iteration and per interval, the objective, and how far its solution is from IPOPT+MUMPS'.
It also lists which of IPOPT's optional linear solvers can be loaded on this machine
(HSL's MA27/57/86/97 need a licensed library that plain ``pip`` cannot install).

fatrop needs the NLP in stage order (x_k, then the interval's collocation states and rates;
per interval the continuity rows ``x_{k+1} - F(x_k, u_k)``, then the defects and path rows).
The permutation below is only a benchmark: fatrop cannot take the periodic boundary
condition of a closed circuit (it couples the first and the last stage; carrying a copy of
x_0 along every stage and asking ``x_N = copy`` at the last made fatrop 1.1.8 stall inside its
second iteration on the skid pan at 24 m, while the same problem without that last equality
converged in 57 iterations), and CasADi's fatrop interface does not accept initial
multipliers, so the primal-dual warm starts of the mesh sequence (docs/ocp.md) are not
available with it.  On a closed track the script runs the IPOPT solvers only.

Run: ``python benchmarks/solvers.py [--track bend_90] [--step 2] [--mode locked]
[--max-iter N] [--spral]`` (prints figures; no assertions).  ``--max-iter`` caps every solver
at the same iteration count (for per-iteration costs on larger meshes).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from _util import ROOT, peak_rss_mib


def stage_order(prob) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """Permutations that put ``prob``'s variables and constraints in fatrop's stage order.

    Returns ``(var, row, equality)``: the new decision vector is ``v[var]``, the new
    constraint vector ``g[row]``, and ``equality[i]`` tags new row ``i`` as an equality.
    """
    if prob.closed:
        raise ValueError("fatrop cannot take the periodic boundary condition of a closed track")
    nz, nw, N, d = prob.model.n_z, prob.model.n_w, prob.N, prob.colloc.degree
    i0, i1 = nz * (N + 1), nz * (N + 1) + nz * N * d
    var: list[int] = []
    for k in range(N):
        var += range(k * nz, (k + 1) * nz)                      # node state x_k
        var += range(i0 + k * nz * d, i0 + (k + 1) * nz * d)    # collocation states
        var += range(i1 + k * nw, i1 + (k + 1) * nw)            # rates
    var += range(N * nz, (N + 1) * nz)                          # x_N
    b = prob.g_blocks
    n_path = (b["path"].stop - b["path"].start) // (N * d)
    row: list[int] = []
    eq: list[bool] = []
    for k in range(N):
        blocks = [(b["continuity"].start + k * nz, nz, True),
                  (b["defect"].start + k * nz * d, nz * d, True),
                  (b["path"].start + k * n_path * d, n_path * d, False)]
        if k == 0:  # open track: the quasi-static initial loads depend on x_0 only
            blocks.append((b["boundary"].start, b["boundary"].stop - b["boundary"].start, True))
        for start, size, is_eq in blocks:
            row += range(start, start + size)
            eq += [is_eq] * size
    return np.asarray(var), np.asarray(row), eq


def eval_time(stats: dict) -> float:
    """Wall time of the NLP function evaluations in CasADi's solver statistics [s]."""
    return sum(v for k, v in stats.items()
               if k.startswith("t_wall_nlp_") and isinstance(v, float))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--track", default="bend_90",
                    help="track under tracks/ (no .yaml); fatrop only on open tracks")
    ap.add_argument("--step", type=float, default=2.0, help="mesh step [m]")
    ap.add_argument("--mode", default="locked", choices=["open", "locked", "optimal"])
    ap.add_argument("--max-iter", type=int, default=3000)
    ap.add_argument("--spral", action="store_true", help="also IPOPT with SPRAL (slow)")
    args = ap.parse_args()

    import casadi as ca

    from lsd_ocp.config.ocp import TransientSettings
    from lsd_ocp.config.track_file import load_lap_config
    from lsd_ocp.ocp.guess import guess_from_profile, qss_profile
    from lsd_ocp.ocp.problem import build_problem, mesh
    from lsd_ocp.ocp.solve import (
        HSL_SOLVERS,
        limit_blas_threads,
        linear_solver_available,
        solve,
    )
    from lsd_ocp.ocp.strategy import ocp_model as _models

    cfg, _ = load_lap_config(ROOT / "tracks" / f"{args.track}.yaml")
    track = cfg.source.build(cfg.name)
    st = TransientSettings(step=args.step, mesh_sequence=[])
    st = st.model_copy(update={"ipopt": st.ipopt.model_copy(update={"max_iter": args.max_iter})})
    model = _models(cfg.vehicle, args.mode, st)
    s_nodes, s_c, _ = mesh(track, st)
    guess = guess_from_profile(model, qss_profile(track, cfg.vehicle, cfg.friction), track,
                               s_nodes, s_c)
    prob = build_problem(model, track, st, guess, friction=cfg.friction)
    print(f"{args.track}, {args.mode}, {prob.h:.2f} m ({prob.N} intervals), "
          f"{prob.colloc.scheme}-{prob.colloc.degree}: {prob.n_variables} variables, "
          f"{prob.n_constraints} constraints; cold start from the QSS guess")
    limit_blas_threads()

    def report(name: str, status: str, its: int, wall: float, t_eval: float, f: float,
               v: np.ndarray, ref: np.ndarray | None, t_la: float | None = None) -> None:
        la = wall - t_eval if t_la is None else t_la
        dev = "" if ref is None else f", max |v - v_mumps| {np.max(np.abs(v - ref)):.1e}"
        print(f"  {name:14s} {status}, {its} iterations, solve {wall:.2f} s "
              f"(functions {t_eval:.2f} s, linear algebra and the rest {la:.2f} s: "
              f"{1e3 * la / max(its, 1):.1f} ms per iteration, "
              f"{1e6 * la / max(its, 1) / prob.N:.0f} us per interval), objective {f:.9f}{dev}")

    runs = [("mumps", st.ipopt)]
    if args.spral:
        runs.append(("spral", st.ipopt.model_copy(update={"linear_solver": "spral"})))
    ref = None
    for name, ip in runs:
        out = solve(prob, ip)
        report(f"IPOPT+{name.upper()}", out.status, out.iterations, out.solve_time,
               eval_time(out.stats), out.f, out.v, ref)
        ref = out.v if ref is None else ref

    avail = [f"{name} {'yes' if linear_solver_available(name) else 'no'}"
             for name in HSL_SOLVERS]
    print("  IPOPT linear solvers loadable here: " + ", ".join(avail))
    if prob.closed:
        print("  fatrop: not run (closed track: periodic boundary condition)")
        print(f"  peak RSS {peak_rss_mib():.0f} MiB")
        return
    var, row, eq = stage_order(prob)
    inv = np.empty_like(var)
    inv[var] = np.arange(var.size)
    nlp = prob.nlp
    F = ca.Function("nlp_stage_order", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    vs = ca.MX.sym("v", var.size)
    f_, g_ = F(vs[inv.tolist()], nlp["p"])
    t0 = time.perf_counter()
    fat = ca.nlpsol("fat", "fatrop", {"x": vs, "p": nlp["p"], "f": f_, "g": g_[row.tolist()]},
                    {"structure_detection": "auto", "equality": eq, "print_time": False,
                     "fatrop": {"tol": float(st.ipopt.tol), "max_iter": args.max_iter,
                                "mu_init": 0.1, "print_level": 0}})
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = fat(x0=prob.x0[var], p=prob.p0, lbx=prob.lbx[var], ubx=prob.ubx[var],
              lbg=prob.lbg[row], ubg=prob.ubg[row])
    wall = time.perf_counter() - t0
    s = fat.stats()
    fs = s.get("fatrop", {})
    status = "Solve_Succeeded" if s.get("success") else f"not converged ({s.get('return_status')})"
    report("fatrop", status, int(s.get("iter_count", -1)), wall, eval_time(s),
           float(sol["f"]), np.asarray(sol["x"]).ravel()[inv], ref,
           t_la=float(fs.get("compute_sd_time", np.nan)))
    print(f"  fatrop: structure N {s.get('N')}, nx {sorted(set(s.get('nx', [])))}, "
          f"nu {sorted(set(s.get('nu', [])))}; build {t_build:.1f} s; its search directions "
          f"{fs.get('compute_sd_time', float('nan')):.2f} s")

    print(f"  peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
