"""``lsd-ocp export RESULT.h5 --format csv|raceline``: a lap's channels as CSV with a units row
(:func:`lsd_ocp.api.export.export_csv`) or its racing line in the TUMFTM raceline layout
(:func:`lsd_ocp.api.export.export_raceline`), written atomically."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lsd_ocp import results
from lsd_ocp.api.export import as_lap, export_csv, export_raceline
from lsd_ocp.api.lap import Lap, QSSLap
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import check_outputs

__all__ = ["FORMATS", "ExportJob", "default_output", "run_export"]

#: The formats of ``--format``.
FORMATS = ("csv", "raceline")


@dataclass
class ExportJob:
    """What one ``export`` run wrote: the lap exported, the file and its data rows."""

    lap: QSSLap | Lap
    file: Path
    rows: int

    @property
    def method(self) -> str:
        """``QSS`` or ``transient (<mode>)``."""
        return "QSS" if isinstance(self.lap, QSSLap) else f"transient ({self.lap.mode})"


def default_output(result: str | Path, fmt: str) -> Path:
    """Beside the result file: ``<stem>.csv`` (csv) or ``<stem>_raceline.csv`` (raceline)."""
    result = Path(result)
    return result.with_name(result.stem + ("_raceline.csv" if fmt == "raceline" else ".csv"))


def run_export(result: str | Path, fmt: str, *, output: str | Path | None = None,
               step: float | None = None) -> ExportJob:
    """Export the lap of the result file ``result`` as ``fmt`` (:data:`FORMATS`) to
    ``output`` (default :func:`default_output`); ``step`` [m]: csv rows every ``step`` metres
    of distance instead of at the lap's own samples.  Bad input (missing file, not a lap,
    unknown format, a bad step) raises InputError before anything is written."""
    if fmt not in FORMATS:
        raise InputError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if step is not None and fmt != "csv":
        raise InputError("--step goes with --format csv (the raceline is written at the lap's "
                         "own points)")
    lap = as_lap(result)
    out = Path(output) if output is not None else default_output(result, fmt)
    check_outputs(out, inputs=[result], suffixes=(".csv",))
    text = str(export_csv(lap, step=step) if fmt == "csv" else export_raceline(lap))
    results.write_text(out, text)
    body = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    return ExportJob(lap=lap, file=out, rows=len(body) - (2 if fmt == "csv" else 0))
