"""Wall time and peak RSS of the two commands issue 16 must not slow down, before and after.

The commands are ``lsd-ocp gg configs/rwd_touring_car.yaml`` (the README's first command) and
a transient bend lap, ``lsd-ocp lap tracks/bend_90.yaml --method transient --diff optimal``.
Each run is a fresh process, which is what a user waits for. Each source tree runs once
untimed first, so that its JIT-compiled model objects are in ``~/.cache/lsd_ocp/jit``. The
timed repeats then measure the cached case, and the untimed run's time is printed as "first".

Every ``--ref REV`` is exported with ``git archive`` into a temporary directory and run from
there (``PYTHONPATH`` ahead of the installed package). The current working tree runs as
``HEAD+``, so one script shows before and after: ``python benchmarks/cli_wall.py --ref
4c75d84``. Run it on a quiet machine. It prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _util import ROOT

COMMANDS = {
    "gg": ["gg", "configs/rwd_touring_car.yaml", "-o", "{out}/gg.h5"],
    "bend transient optimal": ["lap", "tracks/bend_90.yaml", "--method", "transient",
                               "--diff", "optimal", "-o", "{out}/bend.h5"],
}
RUNNER = "import sys; from lsd_ocp.cli import main; sys.argv[0] = 'lsd-ocp'; main()"


def run_once(src: Path, args: list[str], out: Path) -> tuple[float, float, int]:
    """(wall s, peak RSS MiB, exit code) of one CLI run from the source tree ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1"}
    argv = [sys.executable, "-c", RUNNER, *(a.format(out=out) for a in args)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=src, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss / 1024.0, proc.returncode


def export(ref: str, into: Path) -> Path:
    """The tree of commit ``ref`` in ``into`` (``git archive``)."""
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "archive", ref], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ref", action="append", default=[], help="a commit to compare (repeat)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per command and tree")
    ap.add_argument("--only", choices=sorted(COMMANDS), help="one command only")
    args = ap.parse_args()
    commands = {args.only: COMMANDS[args.only]} if args.only else COMMANDS
    with tempfile.TemporaryDirectory() as tmp:
        trees = [(ref, export(ref, Path(tmp) / f"src{i}")) for i, ref in enumerate(args.ref)]
        trees.append(("HEAD+", ROOT))
        for label, args_ in commands.items():
            print(f"{label}: lsd-ocp {' '.join(a for a in args_ if '{out}' not in a)}")
            for ref, src in trees:
                out = Path(tempfile.mkdtemp(dir=tmp))
                first, _, code = run_once(src, args_, out)
                runs = [run_once(src, args_, out) for _ in range(args.repeat)]
                walls = sorted(r[0] for r in runs)
                rss = max(r[1] for r in runs)
                codes = {code, *(r[2] for r in runs)}
                median = walls[len(walls) // 2]
                print(f"  {ref:>10}: first {first:6.2f} s; cached median {median:6.2f} s "
                      f"(min {walls[0]:.2f}, max {walls[-1]:.2f}, {args.repeat} runs); "
                      f"peak RSS {rss:.0f} MiB; exit {sorted(codes)}")


if __name__ == "__main__":
    main()
