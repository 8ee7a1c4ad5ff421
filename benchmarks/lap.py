"""Transient minimum-time benchmark (issues 5 and 18): wall time (build included), IPOPT
iterations per mesh stage, NLP size, peak RSS, lap time, the estimated lap-time error of the
error-controlled mesh and, with ``--reference``, its true error.

Cases: the tracks of ``tracks/`` (``bend`` the 90-degree bend and ``lane`` the lane change,
open; ``brands``, ``norisring``, ``spielberg``, ``oschersleben``, ``montreal``, closed
circuits), each solved with the track's defaults: the mesh chosen by ``transient.accuracy``
(1e-4 of the lap time) unless ``--step`` fixes a uniform one.  ``all`` runs every case, each in
its own process so that the peak RSS is that case's.

``--reference`` then solves the case once more, in the same process and after its figures are
printed (so the RSS and wall time above are the adaptive lap's), on a fine uniform mesh: half
the default step (0.25 m open, 1.5 m closed), degree 3, and prints the adaptive lap's true
error against it.  Targets (issue 18, this 2-core machine, quiet): Brands Hatch optimal
within 1e-4 of the reference, wall <= 60 s, <= 1 GB; the bend <= 10 s with the JIT objects
cached; every circuit <= 300 IPOPT iterations in all stages together.

Run: ``python benchmarks/lap.py [CASE|all] [--mode optimal] [--accuracy 1e-4] [--step M]
[--degree 3] [--reference]`` (prints figures; no assertions).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from _util import ROOT, peak_rss_mib

CASES = {"bend": "bend_90", "lane": "lane_change", "brands": "brands_hatch",
         "norisring": "norisring", "spielberg": "spielberg", "oschersleben": "oschersleben",
         "montreal": "montreal"}


def _settings(args: argparse.Namespace) -> dict:
    st: dict = {"degree": args.degree}
    if args.step:
        st["step"] = args.step
    else:
        st["accuracy"] = args.accuracy
    return st


def run_case(name: str, args: argparse.Namespace) -> None:
    """Solve one case in this process and print its figures."""
    import numpy as np

    import lsd_ocp

    path = ROOT / "tracks" / f"{CASES[name]}.yaml"
    t0 = time.perf_counter()
    lap = lsd_ocp.min_time_lap(path, diff=args.mode, settings=_settings(args),
                               progress=lambda m: print(f"  | {m}", flush=True))
    wall = time.perf_counter() - t0
    rss = peak_rss_mib()
    st = lap.mesh_stages
    h = np.diff(lap["mesh_edges"])
    print(f"{name}: {lap.track.geometry.length:.0f} m, {args.mode} LSD, degree {args.degree}, "
          + (f"uniform {args.step:g} m" if args.step else f"accuracy {args.accuracy:g}"))
    print(f"  final mesh: {h.size} intervals, {h.min():.2f}-{h.max():.2f} m; NLP "
          f"{lap.n_variables} variables x {lap.n_constraints} constraints")
    print(f"  status {lap.ipopt_status}, converged {lap.converged}, accuracy met "
          f"{lap.accuracy_met}, lap time {lap.lap_time:.6f} s, estimated error "
          f"{lap.estimated_error:.2e} s")
    print(f"  iterations {lap.iterations} (all stages), wall {wall:.1f} s (build "
          f"{lap.build_time:.1f} s, solve {lap.solve_time:.1f} s), peak RSS {rss:.0f} MiB")
    print("  stages: intervals / iterations / solve s / lap time s / estimated error s")
    for i in range(st["intervals"].size):
        print(f"    {i}: {int(st['intervals'][i]):6d} {int(st['iterations'][i]):5d} "
              f"{st['solve_time'][i]:7.1f} {st['lap_time'][i]:12.6f} "
              f"{st['estimated_error'][i]:9.2e}")
    if args.reference:
        closed = bool(lap.track.geometry.closed)
        ref_step = 1.5 if closed else 0.25
        t1 = time.perf_counter()
        ref = lsd_ocp.min_time_lap(path, diff=args.mode,
                                   settings={"step": ref_step, "degree": 3})
        true = abs(lap.lap_time - ref.lap_time)
        print(f"  reference: uniform {ref_step:g} m, degree 3: {ref.lap_time:.6f} s "
              f"({ref.ipopt_status}, {ref.iterations} iterations, "
              f"{time.perf_counter() - t1:.1f} s); true error {true:.2e} s = "
              f"{true / ref.lap_time:.1e} of the lap (estimated {lap.estimated_error:.2e} s, "
              f"true / estimated {true / max(lap.estimated_error, 1e-300):.2f})")
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="all", choices=[*CASES, "all"])
    ap.add_argument("--mode", default="optimal", choices=["open", "locked", "optimal"])
    ap.add_argument("--accuracy", type=float, default=1e-4,
                    help="relative lap-time tolerance of the mesh (default 1e-4)")
    ap.add_argument("--step", type=float, default=None,
                    help="a fixed uniform mesh step [m] instead of the accuracy")
    ap.add_argument("--degree", type=int, default=3, help="collocation degree (default 3)")
    ap.add_argument("--reference", action="store_true",
                    help="also solve on the fine uniform mesh and print the true error")
    ap.add_argument("--inproc", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case != "all" and args.inproc:
        run_case(args.case, args)
        return
    for case in CASES if args.case == "all" else [args.case]:
        cmd = [sys.executable, __file__, case, "--inproc", "--mode", args.mode,
               "--accuracy", str(args.accuracy), "--degree", str(args.degree)]
        if args.step:
            cmd += ["--step", str(args.step)]
        if args.reference:
            cmd.append("--reference")
        subprocess.run(cmd, check=False)


if __name__ == "__main__":
    main()
