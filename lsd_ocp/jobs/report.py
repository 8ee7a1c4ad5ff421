"""``lsd-ocp report``: one self-contained, interactive HTML page of lap and GG results
(issue 19 item 2, :mod:`lsd_ocp.api.report`).

Check the output -> read every result file (one line naming a missing or wrong file) -> build
the page -> write it (staged and renamed by the CLI's transaction, so a failed run writes
nothing).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lsd_ocp.api.report import SUMMARY, report_html, report_runs, summary_rows
from lsd_ocp.jobs.common import check_outputs
from lsd_ocp.results import write_text

__all__ = ["ReportJob", "run_report"]


@dataclass
class ReportJob:
    """What one ``report`` run produced.

    Attributes
    ----------
    table : str
        The runs of the page (label, kind, lap time, converged), for the terminal.
    files : list of Path
        The HTML file written.
    """

    table: str
    files: list[Path]


def default_output(first: str | Path) -> Path:
    """``<first result's stem>_report.html`` beside it."""
    first = Path(first)
    return first.with_name(f"{first.stem}_report.html")


def _table(rows: list[list[str]]) -> str:
    cols = [0, 1, 4, 5]  # run, kind, lap time, converged: the file and car are in the page
    head = [SUMMARY[c] for c in cols]
    body = [[row[c] for c in cols] for row in rows]
    width = [max(len(r[i]) for r in [head, *body]) for i in range(len(cols))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip()
                     for r in [head, *body])


def run_report(paths: list[str | Path], *, output: str | Path | None = None,
               title: str | None = None) -> ReportJob:
    """Write the HTML report of the result files ``paths`` (QSS and transient laps, GG results,
    in any mix; one works) to ``output`` (default :func:`default_output` of the first).

    Raises
    ------
    InputError
        No file, a missing file, a file that is not an lsd-ocp result, a result that is neither
        a lap nor a GG map, or an output that cannot be written or is one of the inputs.
    """
    from lsd_ocp.errors import InputError

    if not paths:
        raise InputError("report: expected one or more lap or gg result files")
    out = Path(output) if output is not None else default_output(paths[0])
    check_outputs(out, inputs=paths, suffixes=(".html",))
    runs = report_runs([Path(p) for p in paths])
    page = report_html(runs, title=title)
    write_text(out, page)
    return ReportJob(table=_table(summary_rows(runs)), files=[out])
