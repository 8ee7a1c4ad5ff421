"""``lsd-ocp compare A.h5 B.h5 ...``: runs side by side (:func:`lsd_ocp.api.compare.compare`):
the table of lap times, sector times and deltas against the first run (or of envelope areas
for GG-V maps), and its PNGs, written together (atomically, by the CLI's transaction)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lsd_ocp.api.compare import Comparison, compare
from lsd_ocp.jobs.common import check_outputs, safe_stem

__all__ = ["CompareJob", "default_stem", "run_compare"]


@dataclass
class CompareJob:
    """What one ``compare`` run produced: the comparison, its table and the PNGs."""

    comparison: Comparison
    table: str
    files: list[Path] = field(default_factory=list)


def default_stem(paths: list[Path]) -> Path:
    """``results/<first run>_compare`` (``_vs_<second>`` for two runs): the PNGs' stem."""
    stems = [safe_stem(Path(p).stem, "run") for p in paths[:2]]
    tail = f"_vs_{stems[1]}" if len(paths) == 2 else ""
    return Path("results") / f"{stems[0]}{tail}_compare"


def run_compare(paths: list[str | Path], *, output: str | Path | None = None,
                sectors: list[float] | None = None) -> CompareJob:
    """Load and compare the result files ``paths`` (the first is the reference), then write
    ``<stem>_<figure>.png`` for each figure of :attr:`Comparison.figure_names`; ``output`` is
    the stem (a ``.png`` suffix is dropped), default :func:`default_stem`.

    Every input is checked (missing file, not a lap or GG-V result, runs on different tracks,
    bad ``sectors``) before any file is written.
    """
    paths = [Path(p) for p in paths]
    cmp = compare(paths, sectors=sectors)
    stem = Path(output) if output is not None else default_stem(paths)
    if stem.suffix.lower() == ".png":
        stem = stem.with_suffix("")
    pngs = [Path(f"{stem}_{name}.png") for name in cmp.figure_names]
    check_outputs(pngs[0], pngs[1:], inputs=paths, suffixes=(".png",))
    job = CompareJob(comparison=cmp, table=cmp.table())
    job.files += cmp.save_plots(stem)
    return job
