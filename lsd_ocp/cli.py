"""The ``lsd-ocp`` command line: parse, call, report.  No physics or I/O logic lives here.

Exit codes: 0 success, 1 a solver did not converge (results are still written and marked),
2 bad input (config, track, result file or option), with a one-line message per problem.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from lsd_ocp import __version__
from lsd_ocp.config._base import is_file
from lsd_ocp.errors import ConfigError, InputError, LsdOcpError, SolverError

# --------------------------------------------------------------------------------------------
# option types: every number given on the command line is finite and in a plausible range
# --------------------------------------------------------------------------------------------
#: Plausible ranges of the numeric options (limits included).  ``--friction`` is the track
#: file's ``friction`` (lsd_ocp.config.lap), ``--speeds`` the config's speeds (Speed in
#: lsd_ocp.config._base, here from 1 m/s: below it the QSS slip definitions degenerate),
#: ``--grid`` lsd_ocp.jobs.handling.MIN/MAX_GRID_STEP; tests/test_outputs_signals.py checks
#: that they agree.
SPEED_RANGE = (1.0, 150.0)
FRICTION_RANGE = (0.05, 2.0)
GRID_RANGE = (0.02, 5.0)
WORKERS_RANGE = (1, 512)


def _opt(param: click.Parameter | None) -> str:
    if param is None:
        return "value"
    opts = getattr(param, "opts", None) or [param.name or "value"]
    return "/".join(opts)


class FiniteFloat(click.ParamType):
    """A finite float in ``lo`` .. ``hi`` (``unit``); NaN, infinities and blanks are refused."""

    name = "number"

    def __init__(self, lo: float, hi: float, unit: str):
        self.lo, self.hi, self.unit = float(lo), float(hi), unit

    def _range(self) -> str:
        return f"from {self.lo:g} to {self.hi:g} {self.unit}".rstrip()

    def convert(self, value: Any, param: Any, ctx: Any) -> float:
        import math

        if isinstance(value, int | float) and not isinstance(value, bool):
            v = float(value)
        else:
            try:
                v = float(str(value).strip())
            except ValueError:
                self.fail(f"{_opt(param)}: expected a number {self._range()}, got {value!r}",
                          param, ctx)
        if not math.isfinite(v) or not self.lo <= v <= self.hi:
            self.fail(f"{_opt(param)}: expected a finite number {self._range()}, "
                      f"got {value!r}", param, ctx)
        return v


class FiniteInt(click.ParamType):
    """An integer in ``lo`` .. ``hi``."""

    name = "integer"

    def __init__(self, lo: int, hi: int):
        self.lo, self.hi = int(lo), int(hi)

    def convert(self, value: Any, param: Any, ctx: Any) -> int:
        try:
            v = int(str(value).strip())
        except ValueError:
            self.fail(f"{_opt(param)}: expected an integer from {self.lo} to {self.hi}, got "
                      f"{value!r}", param, ctx)
        if not self.lo <= v <= self.hi:
            self.fail(f"{_opt(param)}: expected an integer from {self.lo} to {self.hi}, got "
                      f"{value!r}", param, ctx)
        return v


class SpeedList(click.ParamType):
    """``U1,U2,...``: strictly increasing positive speeds in m/s, each in :data:`SPEED_RANGE`
    (:func:`lsd_ocp.api.gg.check_speeds`: the message the API raises)."""

    name = "speeds"

    def convert(self, value: Any, param: Any, ctx: Any) -> list[float]:
        if isinstance(value, list):
            return value
        from lsd_ocp.api.gg import check_speeds

        try:
            return check_speeds([p.strip() for p in str(value).split(",")], shown=str(value))
        except InputError as exc:
            self.fail(str(exc), param, ctx)


class SchedulerAddress(click.ParamType):
    """A Dask scheduler address ``tcp://HOST:PORT`` (port 1-65535)."""

    name = "address"

    def convert(self, value: Any, param: Any, ctx: Any) -> str:
        from lsd_ocp.sweeps.run import check_scheduler_address

        try:
            return check_scheduler_address(value, what=_opt(param))
        except InputError as exc:
            self.fail(str(exc), param, ctx)


def _path_problem(value: str) -> str | None:
    """Why ``value`` cannot name a file at all (blank, a NUL byte, a name over 255 bytes)."""
    import os

    if not value.strip():
        return "expected a file name, got an empty string"
    if "\x00" in value:
        return f"a file name cannot contain a NUL byte, got {value!r}"
    limit = 255
    with contextlib.suppress(OSError, ValueError, AttributeError):
        limit = os.pathconf(os.path.dirname(os.path.abspath(value)) or "/", "PC_NAME_MAX")
    long = [part for part in Path(value).parts if len(os.fsencode(part)) > limit]
    if long:
        return f"a file name may have at most {limit} bytes, got {len(os.fsencode(long[0]))}"
    return None


class InputFile(click.ParamType):
    """A file argument or option: a path that can name a file (:func:`_path_problem`); whether
    it exists and what it holds is the loader's to say (one line naming the file)."""

    name = "file"

    def convert(self, value: Any, param: Any, ctx: Any) -> Path:
        if isinstance(value, Path):
            return value
        problem = _path_problem(str(value))
        if problem:  # an option's message starts with it; click names an argument itself
            self.fail(f"{_opt(param)}: {problem}" if isinstance(param, click.Option) else problem,
                      param, ctx)
        return Path(value)


class OutputPath(click.ParamType):
    """An output file: not empty, and writable as far as can be told before the run
    (:func:`lsd_ocp.results.check_output`; the job checks it again against its inputs)."""

    name = "file"

    def __init__(self, suffixes: tuple[str, ...] = (".h5",)):
        self.suffixes = suffixes

    def convert(self, value: Any, param: Any, ctx: Any) -> Path:
        from lsd_ocp.results import check_output

        problem = _path_problem(str(value))
        if problem:
            self.fail(f"{_opt(param)}: {problem}", param, ctx)
        try:
            return check_output(str(value), option=_opt(param), suffixes=self.suffixes)
        except InputError as exc:
            self.fail(str(exc), param, ctx)


class _OneLineGroup(click.Group):
    """Usage errors (bad option values, unknown options, missing arguments) are one line on
    stderr, ``error: ...``, with exit code 2, like every other bad input."""

    def main(self, args: Any = None, prog_name: Any = None, complete_var: Any = None,
             standalone_mode: bool = True, **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click.exceptions.Abort:
            click.echo("interrupted", err=True)
            sys.exit(130)
        except click.ClickException as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare ``lsd-ocp``: the help page
                exc.show()
                sys.exit(exc.exit_code)
            msg = exc.format_message()
            if isinstance(exc, click.BadParameter) and exc.message.startswith("-"):
                msg = exc.message  # the option types' messages start with the option
            click.echo(f"error: {' '.join(msg.split())}", err=True)
            sys.exit(exc.exit_code)
        if isinstance(rv, int) and rv:
            sys.exit(rv)
        return rv


#: Commands whose files are not staged for one rename at the end: a sweep appends every
#: finished point to its file as it arrives (resumable by design, docs/sweeps.md).
_UNSTAGED = {"sweep", "check"}


def _input_paths(kwargs: dict[str, Any]) -> list[Path]:
    """The files named on the command line (every argument and option but the output)."""
    out: list[Path] = []
    for k, v in kwargs.items():
        if k == "output" or v is None or isinstance(v, bool):
            continue
        for item in v if isinstance(v, tuple | list) else [v]:
            if isinstance(item, str | Path) and is_file(item):
                out.append(Path(item))
    return out


def _staged(func: Callable[..., Any], args: Any, kwargs: dict[str, Any]) -> Any:
    """Run a command with its files staged (renamed together when it returns, or when it
    raises :class:`SolverError`: unconverged results are written, flagged).  What it prints
    on stdout is held back until the files are in place, so a run whose files could not be
    written never says ``wrote ...``."""
    import io

    from lsd_ocp import results
    from lsd_ocp.jobs.common import input_files

    buf = io.StringIO()
    unconverged: SolverError | None = None
    with results.transaction(inputs=input_files(*_input_paths(kwargs))):
        with contextlib.redirect_stdout(buf):
            try:
                rv = func(*args, **kwargs)
            except SolverError as exc:
                unconverged = exc
    click.echo(buf.getvalue(), nl=False)
    if unconverged is not None:
        raise unconverged
    return rv


def _report_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn user-facing errors into messages on stderr and exit codes, without tracebacks.

    Also: SIGINT stops the command (:mod:`lsd_ocp.interrupt`, exit 130), and all the files of
    one run are written to temporaries and renamed together at its end
    (:func:`lsd_ocp.results.transaction`), so a failed or interrupted run leaves the old
    result as it was; a file that cannot be written is one line and exit 1.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from lsd_ocp import interrupt, results
        from lsd_ocp.errors import echo_warnings  # each distinct warning: one stderr line

        try:
            with interrupt.install(), echo_warnings(lambda m: click.echo(m, err=True)):
                if func.__name__ in _UNSTAGED:
                    return func(*args, **kwargs)
                return _staged(func, args, kwargs)
        except ConfigError as exc:
            for line in exc.messages:
                click.echo(f"error: {line}", err=True)
            sys.exit(2)
        except results.WriteError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(1)
        except SolverError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(1)
        except LsdOcpError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            click.echo("interrupted; no partial result file was left behind", err=True)
            sys.exit(130)

    return wrapper


@click.group(cls=_OneLineGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lsd-ocp")
def main() -> None:
    """lsd-ocp: which limited-slip differential setup makes this car fastest?"""


@main.command()
@click.argument("config", type=InputFile())
@_report_errors
def check(config: Path) -> None:
    """Validate CONFIG (a car, differential, tyre or track file) and print it resolved, in SI."""
    from lsd_ocp.jobs.check import check_config

    kind, rows = check_config(config)
    click.echo(f"{config}: valid {kind} config")
    width = max((len(r[0]) for r in rows), default=10)
    for name, value, unit in rows:
        click.echo(f"  {name:<{width}}  {value:>14}  {unit}")


@main.command("diff-map")
@click.argument("config", type=InputFile())
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    default=None,
    help="HDF5 file to write (default: <config name>_diff_map.h5); the PNG goes beside.",
)
@_report_errors
def diff_map(config: Path, output: Path | None) -> None:
    """Locking-torque maps of a differential (a diff file, or a car file's differential)."""
    from lsd_ocp.jobs.diff_map import write_diff_map

    h5, png, summary = write_diff_map(config, output)
    for line in summary:
        click.echo(line)
    click.echo(f"wrote {h5}")
    click.echo(f"wrote {png}")


def _progress_factory(total: int | None, name: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="pt", disable=None, leave=False)


def _gg_table(res) -> None:
    """The table of one car's envelopes (``res``: :class:`lsd_ocp.api.gg.GGResult`)."""
    meta = res.envelopes.meta
    click.echo(
        f"\n{res.name} ({meta['diff']} differential), {meta['form']} form, "
        f"{meta['n_z']} variables x {meta['n_g']} constraints per point"
    )
    click.echo(
        f"  {'U [m/s]':>8} {'area [(m/s2)2]':>15} {'peak ay':>8} {'max ax':>8} "
        f"{'min ax':>8} {'converged':>10}"
    )
    for row in res.summary():
        click.echo(
            f"  {row['speed']:8.1f} {row['area']:15.2f} {row['ay_peak']:8.3f} "
            f"{row['ax_max']:8.3f} {row['ax_min']:8.3f} "
            f"{row['converged']:>5d}/{row['points']:<4d}"
        )


def _grid_table(job) -> None:
    click.echo(f"  feasibility grid ({job.name}):")
    click.echo(
        f"  {'U [m/s]':>8} {'points':>7} {'feasible':>9} {'Re(lambda) [1/s]':>20} "
        f"{'f_ref [Hz]':>10} {'N_diff [N m]':>18}"
    )
    for r in job.summary():
        click.echo(
            f"  {r['speed']:8.1f} {r['points']:7d} {r['feasible']:9d} "
            f"{r['eig_max_min']:9.2f}..{r['eig_max_max']:<9.2f} "
            f"{r['bandwidth_ref_hz']:10.3f} {r['N_diff_min']:8.0f}..{r['N_diff_max']:<8.0f}"
        )


@main.command()
@click.argument("configs", nargs=-1, required=True, type=InputFile())
@click.option(
    "--diff",
    "diff",
    type=InputFile(),
    default=None,
    help="A differential YAML that replaces each car's differential.",
)
@click.option(
    "--speeds",
    type=SpeedList(),
    default=None,
    metavar="U1,U2,...",
    help="Speeds in m/s (default: the config's gg.speeds, 20-60 m/s).",
)
@click.option(
    "--grid",
    "grid",
    type=FiniteFloat(*GRID_RANGE, "m/s^2"),
    default=None,
    metavar="STEP",
    help="Also solve the feasibility grid inside each envelope with this step in "
    "m/s^2 (e.g. 0.2) and map N_diff, stability, agility and understeer (Ch. 6).",
)
@click.option(
    "--phases",
    is_flag=True,
    help="Compare the configs at the braking, entry, apex and exit points (Tables 6.6-6.7).",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    default=None,
    help="HDF5 file (default: results/<name>_gg.h5); PNGs go beside it.",
)
@_report_errors
def gg(
    configs: tuple[Path, ...],
    diff: Path | None,
    speeds: list[float] | None,
    grid: float | None,
    phases: bool,
    output: Path | None,
) -> None:
    """QSS GG-V envelopes of one or more cars (thesis Chapter 5), solved by IPOPT."""
    from lsd_ocp.jobs import gg as job

    if phases:
        from lsd_ocp.jobs.handling import run_phases

        for name, value in (("--diff", diff), ("--grid", grid)):
            if value is not None:  # the setups are the CONFIGS; the phase points are fixed
                raise InputError(f"{name} does not go with --phases: give each setup as a car "
                                 "file, or as a differential file after its car")

        result = run_phases(list(configs), speeds=speeds, output=output)
        click.echo(result.text)
        for path in result.files:
            click.echo(f"wrote {path}")
        return
    if grid is not None:
        from lsd_ocp.jobs.handling import run_grid

        jobs = run_grid(
            list(configs),
            step=grid,
            diff=diff,
            speeds=speeds,
            output=output,
            progress_factory=_progress_factory,
        )
        failed = 0
        for gj in jobs:
            _gg_table(gj.result)
            _grid_table(gj)
            failed += gj.result.n_failed
            for path in gj.files + gj.pngs:
                click.echo(f"wrote {path}")
        if failed:
            raise SolverError(f"{failed} GG point(s) did not converge; they are flagged")
        return
    result = job.run(
        list(configs), diff=diff, speeds=speeds, output=output, progress_factory=_progress_factory
    )
    for res in result.results:
        _gg_table(res)
    for path in result.files + result.pngs:
        click.echo(f"wrote {path}")
    click.echo(f"wall time {result.wall_time:.2f} s")
    if result.n_failed:
        raise SolverError(
            f"{result.n_failed} GG point(s) did not converge; they are flagged "
            "in the result file ('converged' = false) and left out of areas"
        )


@main.command()
@click.argument("manoeuvre", type=InputFile())
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    default=None,
    help="HDF5 file (default: results/<manoeuvre>_sim.h5); PNGs go beside it.",
)
@_report_errors
def sim(manoeuvre: Path, output: Path | None) -> None:
    """Closed-loop time simulation of the 7-DOF model (preview-steer driver, Eq 4.47-4.50)."""
    from lsd_ocp.jobs.sim import run_sim

    result = run_sim(manoeuvre, output=output)
    click.echo(result.table)
    for path in result.files + result.pngs:
        click.echo(f"wrote {path}")
    click.echo(f"wall time {result.wall_time:.2f} s")


@main.command()
@click.argument("track", type=InputFile())
@click.option(
    "--method",
    type=click.Choice(["qss", "transient"]),
    default=None,
    help="qss: GG-V map + forward/backward speed profile (Sec 5.3); transient: "
    "minimum-time optimal control by direct collocation (Ch. 7). Default: the "
    "track file's method.",
)
@click.option(
    "--diff",
    "diff",
    default=None,
    metavar="open|locked|optimal|DIFF.yaml",
    help="Differential: open, locked, optimal (transient only: T_lock free) or a "
    "differential YAML (passive model).",
)
@click.option(
    "--friction",
    type=FiniteFloat(*FRICTION_RANGE, ""),
    default=None,
    help="Road friction scale (λμ, Sec 7.3.1), e.g. 0.85.",
)
@click.option(
    "--line",
    type=click.Choice(["centreline", "min_curvature"]),
    default=None,
    help="QSS only: the line driven, the centreline or the minimum-curvature line "
    "(docs/tracks.md). Default: the track file's qss.line, else min_curvature on a closed "
    "circuit and centreline on an open track.",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    default=None,
    help="HDF5 file (default: results/<track>_<method>.h5); PNGs go beside it.",
)
@click.option(
    "--sensitivities",
    "sensitivities",
    is_flag=False,
    flag_value="all",
    default=None,
    metavar="[KEY,...]",
    help="Transient only: lap-time sensitivities dT/dp from the solve (envelope theorem, "
    "docs/sensitivities.md) to the named parameters KEY,... (without KEYs: all), printed "
    "by magnitude, stored as the HDF5 group 'sensitivities' and <stem>_sensitivities.png.",
)
@_report_errors
def lap(
    track: Path, method: str | None, diff: str | None, friction: float | None,
    output: Path | None, sensitivities: str | None = None, line: str | None = None,
) -> None:
    """Lap time of the car named in the TRACK file."""
    from lsd_ocp.jobs import lap as job

    if diff is not None and _path_problem(diff):
        raise InputError(f"--diff: expected open, locked, optimal or a differential file, got "
                         f"{diff!r}")
    if diff is not None and str(diff) == "optimal":  # T_lock is a control: only the OCP has it
        if method == "qss":
            raise InputError("--diff optimal needs --method transient (the locking torque is a "
                             "control of the transient OCP); the QSS optimum is the active "
                             "differential (--diff configs/diffs/active.yaml)")
        method = "transient"
    from lsd_ocp.config.track_file import track_method

    method = method or track_method(track)
    if line is not None and method != "qss":
        raise InputError("--line needs --method qss (the transient OCP optimises its own "
                         "line)")
    sens: bool | list[str] | None = None
    if sensitivities is not None:
        if method != "transient":
            raise InputError("--sensitivities needs --method transient (they are derivatives "
                             "of the transient OCP's optimum)")
        sens = (True if sensitivities.strip() in ("", "all")
                else [k.strip() for k in sensitivities.split(",") if k.strip()])
    if method == "transient":
        from lsd_ocp.jobs.lap_transient import run_transient

        result = run_transient(
            track,
            diff=diff,
            friction=friction,
            output=output,
            progress=lambda msg: click.echo(f"  {msg}", err=True),
            sensitivities=sens,
        )
        click.echo(
            f"{result.name}: transient lap time {result.lap_time:.3f} s, IPOPT "
            f"{result.ipopt_status} after {result.iterations} iterations"
        )
        click.echo(
            f"  NLP {result.n_variables} variables x {result.n_constraints} "
            f"constraints; build {result.build_time:.2f} s, solve "
            f"{result.solve_time:.2f} s"
        )
        lap_ = result.lap
        if lap_.accuracy is not None:
            st = lap_.mesh_stages
            click.echo(f"  error-controlled mesh: estimated lap-time error "
                       f"{lap_.estimated_error:.2e} s (tolerance {lap_.accuracy:g} x lap time "
                       f"= {lap_.accuracy * lap_.lap_time:.2e} s); stages (intervals, "
                       "iterations): " + ", ".join(
                           f"{int(n)}/{int(i)}" for n, i in zip(st["intervals"],
                                                                st["iterations"], strict=True)))
        if result.sensitivities is not None:
            sv = result.sensitivities
            click.echo(f"lap-time sensitivities at the optimum ({sv.cost * 1e3:.1f} ms, "
                       f"{100.0 * sv.cost / max(result.solve_time, 1e-12):.2f} % of the solve):")
            click.echo(sv.table())
        for path in result.files:
            click.echo(f"wrote {path}")
        if lap_.accuracy_met is False:
            raise SolverError(
                f"{result.name}: the estimated lap-time error {lap_.estimated_error:.2e} s is "
                f"above the tolerance ({lap_.accuracy:g} x lap time) after "
                f"{len(lap_.mesh_stages['intervals']) - 1} refined meshes "
                "(transient.mesh_stages); the lap is written flagged accuracy_met = false")
        return
    from lsd_ocp.plots import line_label

    result = job.run_qss(
        track, diff=diff, friction=friction, line=line, output=output,
        progress_factory=_progress_factory,
    )
    lp = result.lap
    click.echo(
        f"{result.name}: QSS lap time {lp.lap_time:.3f} s on {line_label(lp.line)} "
        f"({'closed' if lp.closed else 'open'}), speed {lp.U.min():.1f}-{lp.U.max():.1f}"
        " m/s"
    )
    click.echo(
        f"  GG-V map {lp.map_wall_time:.2f} s ({len(lp.ggv.speeds)} speeds), "
        f"speed profile {lp.lap_wall_time:.3f} s"
    )
    for warning in lp.warnings:
        click.echo(f"warning: {warning}", err=True)
    for path in result.files:
        click.echo(f"wrote {path}")
    if not lp.converged:
        raise SolverError(
            f"{lp.ggv.n_failed} GG point(s) did not converge; the lap used "
            "the converged ones only"
        )


@main.command("fit-passive")
@click.argument("results_file", metavar="RESULTS.h5", type=InputFile())
@click.option(
    "-o",
    "--output",
    type=OutputPath((".yaml", ".yml")),
    default=None,
    help="Differential YAML to write (default: <results>_fit.yaml); HDF5 and PNG go beside it.",
)
@click.option(
    "--verify",
    is_flag=True,
    help="Re-run the source job with the fitted diff and report what it loses "
    "against the optimal diff and the best of open and locked.",
)
@_report_errors
def fit_passive(results_file: Path, output: Path | None, verify: bool) -> None:
    """Fit a passive plate LSD to the optimal bias history of a gg (active) or lap result."""
    from lsd_ocp.jobs.fit import run_fit

    result = run_fit(results_file, output_yaml=output, verify=verify)
    click.echo(result.table)
    for path in result.files:
        click.echo(f"wrote {path}")
    failed = verify_failures(result.verify)
    if failed:
        raise SolverError(f"--verify: the {', '.join(failed)} run(s) did not converge; the fit "
                          "and its files are written, the comparison is incomplete")


def verify_failures(v: dict | None) -> list[str]:
    """Names of the ``--verify`` runs that did not converge (or gave no value):
    :func:`lsd_ocp.api.fit.verify_failures` of ``FitJob.verify``."""
    from lsd_ocp.api.fit import verify_failures as failures

    return failures(v)


@main.command()
@click.argument("results_files", metavar="RESULT.h5 [MORE.h5 ...]", nargs=-1, required=True,
                type=InputFile())
@click.option(
    "-o",
    "--output",
    type=OutputPath((".html",)),
    default=None,
    help="HTML file to write (default: <first result>_report.html beside it).",
)
@_report_errors
def report(results_files: tuple[Path, ...], output: Path | None) -> None:
    """One self-contained, interactive HTML page of lap and GG results (no network needed)."""
    from lsd_ocp.jobs.report import run_report

    result = run_report(list(results_files), output=output)
    click.echo(result.table)
    for path in result.files:
        click.echo(f"wrote {path}")


def sweep_metrics() -> list[tuple[str, str]]:
    """(``metric.type``, summary) of every metric a sweep file accepts, read off its schema."""
    import typing

    from lsd_ocp.config.sweep import Metric

    (union, *_) = typing.get_args(Metric)
    out = []
    for model in typing.get_args(union):
        (name,) = typing.get_args(model.model_fields["type"].annotation)
        doc = " ".join((model.__doc__ or "").split("\n\n")[0].split())
        out.append((str(name), doc))
    return out


class _SweepCommand(click.Command):
    """The ``sweep`` command: its help ends with the metrics of the sweep schema."""

    def format_epilog(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        with formatter.section("Metrics (metric.type)"):
            formatter.write_dl(sweep_metrics())
        super().format_epilog(ctx, formatter)


@main.command(cls=_SweepCommand)
@click.argument("sweep_file", metavar="SWEEP.yaml", type=InputFile())
@click.option(
    "--workers",
    type=FiniteInt(*WORKERS_RANGE),
    default=None,
    help="Local worker processes (default: the sweep file's, else all cores).",
)
@click.option(
    "--scheduler",
    type=SchedulerAddress(),
    default=None,
    metavar="tcp://HOST:PORT",
    help="Run on a Dask distributed cluster (needs the lsd-ocp[dask] extra).",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    default=None,
    help="HDF5 file (default: results/<name>_sweep.h5); re-running resumes it.",
)
@click.option("--retry-failed", is_flag=True, help="Run the points that failed last time again.")
@_report_errors
def sweep(
    sweep_file: Path,
    workers: int | None,
    scheduler: str | None,
    output: Path | None,
    retry_failed: bool,
) -> None:
    """Parameter sweep of GG areas or lap times; resumable, local processes or Dask."""
    from lsd_ocp.jobs.sweep import run_sweep

    result = run_sweep(
        sweep_file,
        workers=workers,
        scheduler=scheduler,
        output=output,
        retry_failed=retry_failed,
        progress_factory=_progress_factory,
    )
    click.echo(result.table)
    click.echo(
        f"{result.n_done} done ({result.n_run} run now, {result.n_skipped} from the "
        f"file), {result.n_failed} failed, of {result.n_points} points"
    )
    for path in result.files:
        click.echo(f"wrote {path}")
    if result.n_failed:
        raise SolverError(
            f"{result.n_failed} sweep point(s) failed; their reasons are in the "
            "result file; --retry-failed runs them again"
        )



# --------------------------------------------------------------------------------------------
# compare and export (issue 19): runs side by side, laps out to other tools
# --------------------------------------------------------------------------------------------
def _sector_list(value: str | None) -> list[float] | None:
    """``--sectors S1,S2,...`` as numbers (the API checks that they are increasing and inside
    the lap; an empty list is its error too)."""
    if value is None:
        return None
    parts = [p.strip() for p in value.split(",") if p.strip()]
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--sectors: expected sector boundaries in metres, S1,S2,..., got "
                         f"{value!r}") from None


@main.command()
@click.argument("runs", nargs=-1, required=True, type=InputFile(), metavar="A.h5 [B.h5 ...]")
@click.option(
    "--sectors",
    default=None,
    metavar="S1,S2,...",
    help="Sector boundaries in metres along the centreline (default: the track file's "
    "sectors:, else thirds of the lap).",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath(()),
    default=None,
    metavar="OUT",
    help="Stem of the PNGs, OUT_delta.png, OUT_speed.png, ... (default: "
    "results/<A>_vs_<B>_compare).",
)
@_report_errors
def compare(runs: tuple[Path, ...], sectors: str | None, output: Path | None) -> None:
    """Compare lap results (QSS or transient, on one track) or GG-V maps: table and PNGs."""
    from lsd_ocp.jobs.compare import run_compare

    result = run_compare(list(runs), output=output, sectors=_sector_list(sectors))
    click.echo(result.table)
    for path in result.files:
        click.echo(f"wrote {path}")


@main.command()
@click.argument("result_file", metavar="RESULT.h5", type=InputFile())
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["csv", "raceline"]),
    required=True,
    help="csv: the channels with a units row; raceline: the TUMFTM raceline CSV "
    "(s, x, y, psi, kappa, vx, ax).",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath((".csv",)),
    default=None,
    help="CSV file (default: beside RESULT.h5, <stem>.csv or <stem>_raceline.csv).",
)
@click.option(
    "--step",
    type=FiniteFloat(1e-3, 1e6, "m"),
    default=None,
    metavar="M",
    help="csv only: one row every M metres of distance (default: the lap's own samples).",
)
@_report_errors
def export(result_file: Path, fmt: str, output: Path | None, step: float | None) -> None:
    """Export a lap result (QSS or transient) as CSV channels or a TUMFTM raceline."""
    from lsd_ocp.jobs.export import run_export

    result = run_export(result_file, fmt, output=output, step=step)
    lap = result.lap
    click.echo(f"{lap.name}: {fmt} of the {result.method} lap ({lap.lap_time:.3f} s), "
               f"{result.rows} rows")
    click.echo(f"wrote {result.file}")


if __name__ == "__main__":  # pragma: no cover
    main()
