"""The ``lsd-ocp`` command line: parse, call, report.  No physics or I/O logic lives here.

Exit codes: 0 success, 1 a solver did not converge (results are still written and marked),
2 bad input (config, track, result file or option), with a one-line message per problem.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from lsd_ocp import __version__
from lsd_ocp.errors import ConfigError, LsdOcpError, SolverError


def _report_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn user-facing errors into messages on stderr and exit codes, without tracebacks."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ConfigError as exc:
            for line in exc.messages:
                click.echo(f"error: {line}", err=True)
            sys.exit(2)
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


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lsd-ocp")
def main() -> None:
    """lsd-ocp: which limited-slip differential setup makes this car fastest?"""


@main.command()
@click.argument("config", type=click.Path(path_type=Path))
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
@click.argument("config", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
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


if __name__ == "__main__":  # pragma: no cover
    main()
