"""Every command of the README's tour and examples, and every command docs/*.md tells a user to
run, runs here as a user would (issue 21).

The commands are read from the files, not copied: the README's tour table (rows whose first
cell is a backticked ``lsd-ocp ...``), the command lines of its fenced blocks (the examples and
the set-up line) and the command lines of the fenced blocks of ``docs/*.md``.  Each one is

* a **usage pattern** (placeholders such as ``CONFIG``, ``TRACK.yaml`` or ``[--opts]``): it must
  be covered by commands run here with the same subcommand, every one of them with the
  pattern's required options and, together, with each of its bracketed options;
* a **concrete command**: it is run, in the order of ``STEPS`` (README order: later commands
  read earlier results, e.g. ``results/active.h5``), with ``cwd`` in a temporary copy of
  configs/, tracks/, docs/ and README.md; the test may append options to make it quick
  (``--speeds 20``), never drop one.  A command that cannot run in the suite is listed in
  ``NOT_RUNNABLE`` with the reason.

A command in the README or the docs that is neither run nor listed fails
``test_every_documented_command_is_run_or_listed``; so does an entry of ``STEPS`` or
``NOT_RUNNABLE`` whose line is no longer in the docs.  Each step asserts its documented exit
code, no exception and no traceback, and that every file it says it wrote exists.  Commands run
in process through click's ``CliRunner``, except the ``gg`` -> ``fit-passive --verify`` chain
of issue 21 (a traceback after the table, exit 1) and the sweeps (their worker processes print
to the real stderr), which run as real ``lsd-ocp`` processes.

Runtime on the shared 2-core development machine: 150 s wall at a load average of 3-5 from
others' test runs, 265-280 s at a load average of 9; 100-120 s of CPU (user + sys, pytest and
its child processes), so about 2 minutes on two idle cores.  A first run, with an empty JIT
cache (~/.cache/lsd_ocp/jit), adds about 30 s of compiling for the transient lap.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import pytest
from click.testing import CliRunner
from conftest import ROOT

from lsd_ocp.cli import main

# A 3 m mesh for the transient lap of the 90-degree bend (docs/fit.md uses the same mesh);
# written into the temporary copy, beside the shipped track it overrides.
TOUR_BEND = """\
# tests/test_readme_tour.py: tracks/bend_90.yaml on a 3 m transient mesh
name: tour_bend
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/bend_90.yaml
friction: 1.0
transient: {step: 3.0}
"""


# A two-point sweep (one speed, 9 points per envelope) for the local Dask cluster.
TOUR_SWEEP = """\
# tests/test_readme_tour.py: two points of configs/sweeps/small_example.yaml's kind
name: tour_tiny
base: ../rwd_touring_car.yaml
parameters:
  differential.friction_faces: [4, 16]
metric: {type: gg_area, speeds: [20.0], points: 9}
"""


class Step(NamedTuple):
    """One command of the tour.

    ``written`` is the README/docs line verbatim, or ``None`` for a command of this test that
    covers an option a usage pattern shows and no example uses (``command`` then holds it);
    ``command`` is what is appended to ``written`` (more options, never fewer).  ``{scheduler}``
    is replaced by the address of a local Dask cluster.
    """

    written: str | None
    command: str = ""
    exit: int = 0
    subprocess: bool = False
    output: str = ""  # text the output must contain

    @property
    def line(self) -> str:
        return " ".join(p for p in (self.written, self.command) if p)


STEPS = [
    # README, set-up (also run by .ci/run in a fresh clone)
    Step("lsd-ocp gg configs/rwd_touring_car.yaml"),
    # README, tour table (the rows without placeholders)
    Step("lsd-ocp gg configs/rwd_touring_car.yaml configs/diffs/plate_setup_{a,b,c}.yaml "
         "--phases", output="wrote results/phases.h5"),
    # README, examples
    Step("lsd-ocp check configs/rwd_touring_car.yaml", output="valid car config"),
    Step("lsd-ocp diff-map configs/diffs/vcp.yaml"),
    Step("lsd-ocp gg configs/rwd_touring_car.yaml --diff configs/diffs/open.yaml "
         "--speeds 20,40,60"),
    Step("lsd-ocp lap tracks/brands_hatch.yaml --diff locked", output="QSS lap time"),
    Step("lsd-ocp report results/brands_hatch_qss.h5 -o results/report.html",
         output="wrote results/report.html"),
    Step("lsd-ocp gg configs/rwd_touring_car.yaml --speeds 20 --grid 0.2"),
    Step("lsd-ocp sim tracks/manoeuvres/skid_pan.yaml"),
    # the fit-passive --verify chain of issue 21, as real processes (stderr included)
    Step("lsd-ocp gg configs/rwd_touring_car.yaml --diff configs/diffs/active.yaml "
         "-o results/active.h5", subprocess=True),
    Step("lsd-ocp fit-passive results/active.h5 --verify", subprocess=True,
         output="verify (source job re-run"),
    Step("lsd-ocp sweep configs/sweeps/small_example.yaml --workers 2", subprocess=True),
    # the options of the usage patterns that no example shows
    Step(None, "lsd-ocp lap tracks/bend_90.yaml --method qss --diff configs/diffs/open.yaml "
               "--friction 0.85 -o results/bend_qss.h5"),
    Step(None, "lsd-ocp lap tracks/tour_bend.yaml --method transient --diff locked "
               "-o results/bend_transient.h5", output="transient lap time"),
    # report of several files (MORE.h5 of the usage line): QSS and transient laps, a GG map
    Step(None, "lsd-ocp report results/bend_qss.h5 results/bend_transient.h5 results/active.h5 "
               "-o results/bend_report.html", output="wrote results/bend_report.html"),
    Step(None, "lsd-ocp fit-passive results/active.h5 -o results/active_passive.yaml"),
    Step(None, "lsd-ocp sweep configs/sweeps/small_example.yaml --workers 2 --retry-failed",
         subprocess=True, output="(0 run now, 6 from the file)"),
    Step(None, "lsd-ocp sweep configs/sweeps/tour_tiny.yaml --scheduler {scheduler} "
               "-o results/dask_sweep.h5", subprocess=True, output="2 done (2 run now"),
]

NOT_RUNNABLE = {
    "lsd-ocp sweep configs/sweeps/ramp_9x9.yaml --scheduler tcp://SCHEDULER:8786":
        "needs a Dask scheduler at SCHEDULER:8786 and solves 81 GG points (minutes); the "
        "--scheduler path runs here on a local Dask cluster with the small example",
}

_FENCE = re.compile(r"^[ \t]*```[^\n]*\n(.*?)^[ \t]*```", re.S | re.M)
_TOUR_ROW = re.compile(r"^\|\s*`(lsd-ocp [^`]+)`\s*\|", re.M)
_PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(\.[A-Za-z0-9]+)?$")
_OPTION = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)")


def _block_commands(text: str) -> list[str]:
    """The ``lsd-ocp`` commands of the fenced blocks of ``text`` (``$`` prompts, ``&&`` chains
    and ``\\`` continuations allowed)."""
    out = []
    for block in _FENCE.findall(text):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"(^|\s)#.*$", "", line)  # shell comments
            for part in re.split(r"&&|;", line):
                part = " ".join(part.split())
                part = part.removeprefix("$ ")
                if part.startswith("lsd-ocp "):
                    out.append(part)
    return out


def documented_commands(root: Path) -> list[tuple[str, str]]:
    """(file, command) of every command of the README's tour table and fenced blocks and of the
    fenced blocks of docs/*.md."""
    readme = (root / "README.md").read_text()
    cmds = [("README.md", row.replace("\\|", "|")) for row in _TOUR_ROW.findall(readme)]
    cmds += [("README.md", c) for c in _block_commands(readme)]
    for doc in sorted((root / "docs").glob("*.md")):
        cmds += [(f"docs/{doc.name}", c) for c in _block_commands(doc.read_text())]
    return cmds


def _brace_expand(token: str) -> list[str]:
    m = re.match(r"(.*?)\{([^{}]*,[^{}]*)\}(.*)", token)
    if not m:
        return [token]
    return [x for alt in m.group(2).split(",") for x in _brace_expand(m[1] + alt + m[3])]


def argv(line: str) -> list[str]:
    """Arguments after ``lsd-ocp``, as a shell would pass them (brace expansion included)."""
    return [a for tok in shlex.split(line)[1:] for a in _brace_expand(tok)]


def is_pattern(cmd: str) -> bool:
    """A usage line: bracketed options, or a positional placeholder such as ``CONFIG``."""
    return "[" in cmd or any(_PLACEHOLDER.match(t) for t in shlex.split(cmd)[2:])


def pattern_options(pattern: str) -> tuple[set[str], set[str]]:
    """(required, bracketed) options a usage line shows."""
    outside = re.sub(r"\[[^\]]*\]", " ", pattern)
    every = set(_OPTION.findall(pattern))
    required = set(_OPTION.findall(outside))
    return required, every - required


def _options(cmd: str) -> set[str]:
    return {t.split("=")[0] for t in shlex.split(cmd) if t.startswith("-")}


def coverage_problems(docs: list[tuple[str, str]]) -> list[str]:
    """What of ``docs`` ((file, command) pairs) STEPS and NOT_RUNNABLE do not account for."""
    written = {s.written for s in STEPS if s.written}
    run = [s.line for s in STEPS]
    problems = []
    for where, cmd in docs:
        if cmd in NOT_RUNNABLE:
            continue
        if is_pattern(cmd):
            sub = shlex.split(cmd)[1]
            required, optional = pattern_options(cmd)
            cover = [c for c in run if shlex.split(c)[1] == sub and required <= _options(c)]
            if not cover:
                problems.append(f"{where}: no command of STEPS covers `{cmd}`")
            for opt in sorted(optional - set().union(*map(_options, cover))):
                problems.append(f"{where}: `{cmd}`: no command of STEPS shows {opt}")
        elif cmd not in written:
            problems.append(f"{where}: `{cmd}` is neither run in STEPS nor listed in "
                            "NOT_RUNNABLE with a reason")
    lines = {c for _, c in docs}
    problems += [f"STEPS: `{w}` is no longer in the README or docs" for w in written - lines]
    problems += [f"NOT_RUNNABLE: `{c}` is no longer in the docs" for c in NOT_RUNNABLE
                 if c not in lines]
    problems += [f"NOT_RUNNABLE: `{c}` has no reason" for c, why in NOT_RUNNABLE.items()
                 if len(why.split()) < 3]
    return problems


def test_every_documented_command_is_run_or_listed():
    docs = documented_commands(ROOT)
    assert len(docs) >= 10, docs  # the parser still finds the tour
    problems = coverage_problems(docs)
    assert not problems, "\n".join(problems)


def test_a_new_command_or_option_without_its_step_fails(tmp_path):
    # what the README line below the examples promises: a new example, or a new option in a
    # usage line, fails the coverage test until it has its step
    for name in ("configs", "tracks", "docs"):
        (tmp_path / name).mkdir()
    for doc in (ROOT / "docs").glob("*.md"):
        (tmp_path / "docs" / doc.name).write_text(doc.read_text())
    readme = (ROOT / "README.md").read_text()
    new = "lsd-ocp lap tracks/spielberg.yaml --diff open"
    readme = readme.replace("lsd-ocp check configs/rwd_touring_car.yaml\n",
                            f"lsd-ocp check configs/rwd_touring_car.yaml\n{new}\n", 1)
    readme = readme.replace("[-o FIT.yaml] [--verify]`", "[-o FIT.yaml] [--verify] [--plot]`", 1)
    (tmp_path / "README.md").write_text(readme)
    problems = coverage_problems(documented_commands(tmp_path))
    assert any(new in p and "neither run" in p for p in problems), problems
    assert any("no command of STEPS shows --plot" in p for p in problems), problems
    assert len(problems) == 2, problems


def test_steps_only_add_options():
    # the test may append options, never drop or change the ones the docs show
    for s in STEPS:
        if s.written:
            assert shlex.split(s.line)[: len(shlex.split(s.written))] == shlex.split(s.written)
        assert s.line.startswith("lsd-ocp ") and shlex.split(s.line)[1] in main.commands


def test_the_parser_reads_patterns_and_commands():
    # the classification the coverage rests on, on lines of the README's own forms
    assert is_pattern("lsd-ocp gg CONFIG --grid 0.2")
    assert is_pattern("lsd-ocp fit-passive RESULTS.h5 [-o FIT.yaml] [--verify]")
    assert not is_pattern("lsd-ocp sweep configs/sweeps/ramp_9x9.yaml --scheduler tcp://S:1")
    assert pattern_options("lsd-ocp gg CONFIG --grid 0.2 [--speeds 20,30] [-o OUT.h5]") == (
        {"--grid"}, {"--speeds", "-o"})
    assert argv("lsd-ocp gg a.yaml d/p_{a,b}.yaml --phases") == [
        "gg", "a.yaml", "d/p_a.yaml", "d/p_b.yaml", "--phases"]
    text = ("```bash\n# lsd-ocp; no command\n$ lsd-ocp check X.yaml && lsd-ocp gg \\\n"
            "  c.yaml  # a comment\n```\n")
    assert _block_commands(text) == ["lsd-ocp check X.yaml", "lsd-ocp gg c.yaml"]


class _Result(NamedTuple):
    exit: int | None
    output: str
    error: str | None  # an exception other than SystemExit, with its type
    seconds: float


class Tour:
    """Runs STEPS in order, once, in a temporary copy of the repository; each step on demand."""

    def __init__(self, root: Path, cwd: Path):
        for name in ("configs", "tracks", "docs"):
            shutil.copytree(root / name, cwd / name)
        shutil.copy2(root / "README.md", cwd / "README.md")
        (cwd / "tracks" / "tour_bend.yaml").write_text(TOUR_BEND)
        (cwd / "configs" / "sweeps" / "tour_tiny.yaml").write_text(TOUR_SWEEP)
        self.cwd = cwd
        self.done: list[_Result] = []
        self.cluster = None

    def scheduler(self) -> str:
        if self.cluster is None:
            import distributed  # the test extra installs dask[distributed]

            self.cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1,
                                                    processes=True, dashboard_address=None)
        return self.cluster.scheduler_address

    def result(self, i: int) -> _Result:
        while len(self.done) <= i:
            self.done.append(self._run(STEPS[len(self.done)]))
        return self.done[i]

    def _run(self, step: Step) -> _Result:
        line = step.line
        if "{scheduler}" in line:
            line = line.replace("{scheduler}", self.scheduler())
        t0 = time.perf_counter()
        if step.subprocess:
            exe = Path(sys.executable).with_name("lsd-ocp")
            cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "lsd_ocp.cli"]
            env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
            p = subprocess.run([*cmd, *argv(line)], cwd=self.cwd, env=env, capture_output=True,
                               text=True, timeout=900)
            return _Result(p.returncode, p.stdout + p.stderr, None, time.perf_counter() - t0)
        with pytest.MonkeyPatch.context() as mp:
            mp.chdir(self.cwd)
            r = CliRunner().invoke(main, argv(line))
        err = None
        if r.exception is not None and not isinstance(r.exception, SystemExit):
            err = f"{type(r.exception).__name__}: {r.exception}"
        return _Result(r.exit_code, r.output, err, time.perf_counter() - t0)

    def close(self) -> None:
        if self.cluster is not None:
            self.cluster.close()


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    t = Tour(ROOT, tmp_path_factory.mktemp("readme_tour"))
    yield t
    t.close()


@pytest.mark.parametrize("i", range(len(STEPS)), ids=[s.line for s in STEPS])
def test_command_runs_as_documented(tour, i):
    step, res = STEPS[i], tour.result(i)
    shown = f"`{step.line}` ({res.seconds:.1f} s):\n{res.output[-3000:]}"
    assert res.error is None, f"{res.error}\n{shown}"
    assert "Traceback" not in res.output, shown
    assert res.exit == step.exit, shown
    assert step.output in res.output, shown
    wrote = re.findall(r"^wrote (.+)$", res.output, flags=re.M)
    assert all((tour.cwd / w.strip()).is_file() for w in wrote), shown
