"""Transient minimum-time benchmark (issue 5): build time, solve time, IPOPT iterations, NLP
size, peak RSS and IPOPT's function-evaluation timings.

Cases: ``bend`` (90-degree bend, optimal LSD, 0.5 m mesh) and ``brands`` (Brands Hatch GP,
optimal LSD, 3 m mesh, periodic); ``all`` runs these two.  Each case runs in its own process so
that the peak RSS is that case's.  Targets (issue 5): bend <= 10 s; Brands Hatch <= 60 s and
<= 1 GB on 2 cores.  Two more circuits, with the same settings, show that laps converge
without per-track tuning: ``norisring`` (2.3 km, the length of the peer's lap in issue 5) and
``spielberg`` (4.3 km).

Run: ``python benchmarks/lap.py [bend|brands|norisring|spielberg|all] [--mode optimal] [--step M]
[--derivatives auto|jit|virtual|expand] [--sequence 2.0 ...] [--degree 3]``
(prints figures; no assertions).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from _util import ROOT, peak_rss_mib

CASES = {"bend": ("bend_90", 0.5), "brands": ("brands_hatch", 3.0),
         "norisring": ("norisring", 3.0), "spielberg": ("spielberg", 3.0)}
ALL = ("bend", "brands")


def run_case(name: str, mode: str, step: float | None, derivatives: str,
             sequence: list[float] | str, degree: int = 3) -> None:
    """Solve one case in this process and print its figures."""
    from lsd_ocp.config.ocp import TransientSettings
    from lsd_ocp.config.track_file import load_lap_config
    from lsd_ocp.ocp.strategy import solve_lap as solve_transient

    track_name, default_step = CASES[name]
    step = step or default_step
    t0 = time.perf_counter()
    cfg, _ = load_lap_config(ROOT / "tracks" / f"{track_name}.yaml")
    track = cfg.source.build(cfg.name)
    st = TransientSettings(step=step, derivatives=derivatives, mesh_sequence=sequence,
                           degree=degree)
    msgs: list[str] = []
    res, prob, build = solve_transient(cfg.vehicle, track, st, mode=mode, friction=cfg.friction,
                                       progress=msgs.append)
    wall = time.perf_counter() - t0
    a = res.attrs
    print(f"{name}: {track.length:.0f} m, {mode} LSD, {prob.colloc.scheme}-{prob.colloc.degree} "
          f"at {prob.h:.2f} m ({prob.N} intervals), derivatives {a['derivatives']}, "
          f"mesh sequence {st.coarse_steps(bool(track.closed)) or 'none'} ({sequence!r})")
    print(f"  NLP: {prob.n_variables} variables, {prob.n_constraints} constraints")
    print(f"  status {res.ipopt_status}, {res.iterations} IPOPT iterations, "
          f"time {res.lap_time:.3f} s (guess: {a['guess']})")
    print(f"  build {build:.1f} s (solver {a['solver_build_time']:.1f} s), "
          f"solve {res.solve_time:.1f} s, wall {wall:.1f} s, peak RSS {peak_rss_mib():.0f} MiB")
    ev = {k.removeprefix("ipopt_t_wall_"): v for k, v in a.items()
          if k.startswith("ipopt_t_wall_") and v > 0}
    print("  last solve, function evaluations [s]: "
          + ", ".join(f"{k} {v:.2f}" for k, v in sorted(ev.items())))
    for m in msgs:
        print(f"  | {m}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="all", choices=[*CASES, "all"])
    ap.add_argument("--mode", default="optimal", choices=["open", "locked", "optimal"])
    ap.add_argument("--step", type=float, default=None, help="mesh step [m] (default per case)")
    ap.add_argument("--derivatives", default="auto", choices=["auto", "jit", "virtual", "expand"])
    ap.add_argument("--sequence", type=float, nargs="*", default=None,
                    help="coarser mesh steps solved first [m] (default: the settings' 'auto'; "
                    "no value: solve on the step directly)")
    ap.add_argument("--degree", type=int, default=3,
                    help="collocation degree (default 3, the settings' default)")
    ap.add_argument("--inproc", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case != "all" and args.inproc:
        seq = "auto" if args.sequence is None else args.sequence
        run_case(args.case, args.mode, args.step, args.derivatives, seq, args.degree)
        return
    for case in ALL if args.case == "all" else [args.case]:
        cmd = [sys.executable, __file__, case, "--mode", args.mode, "--inproc",
               "--derivatives", args.derivatives, "--degree", str(args.degree)]
        if args.sequence is not None:
            cmd += ["--sequence", *map(str, args.sequence)]  # an empty list stays empty
        if args.step:
            cmd += ["--step", str(args.step)]
        subprocess.run(cmd, check=False)


if __name__ == "__main__":
    main()
