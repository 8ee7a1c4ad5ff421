"""``lsd-ocp lap``: lap times on a track file (QSS method of thesis Sec 5.3).

Load the track file (:func:`lsd_ocp.config.track_file.load_lap_config`, with ``--diff`` and
``--friction``), check the outputs, build the geometry, call the study API
(:func:`lsd_ocp.api.lap.qss_lap`) and write its HDF5 and PNGs.

Where the QSS lap's speed leaves the GG-V map's speed range (slow hairpins below the lowest
map speed, typically), the nearest envelope is used and the lap warns (``LapJob.warnings``);
the map is not extended, so a lap's result depends only on the speeds the file asks for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lsd_ocp.api.lap import QSSLap, qss_lap, qss_map_speeds
from lsd_ocp.api.track import Track
from lsd_ocp.config.track_file import build_lap_track, load_lap_config
from lsd_ocp.errors import InputError
from lsd_ocp.jobs.common import check_outputs, default_output


@dataclass
class LapJob:
    """What one ``lap`` run produced: the lap (with its GG-V map, ``lap.ggv``) and the files."""

    name: str
    lap: QSSLap
    files: list[Path] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """One line per warning of the lap (points outside the map's speed range)."""
        return self.lap.warnings


def run_qss(
    path: str | Path, *, diff=None, friction=None, line: str | None = None,
    output: Path | None = None, progress_factory=None
) -> LapJob:
    """GG-V map of the track file's car, then the QSS lap along the track's line (``line``:
    ``--line``, replacing the file's ``qss.line``)."""
    if diff is not None and str(diff) == "optimal":
        raise InputError(
            "--diff optimal needs --method transient; the QSS optimum is the "
            "active differential (--diff configs/diffs/active.yaml)"
        )
    cfg, text = load_lap_config(path, diff=diff, friction=friction, method="qss", line=line)
    out = Path(output) if output is not None else default_output(cfg.name, "_qss.h5", "track")
    check_outputs(out, [out.with_name(out.stem + "_speed.png"),
                        out.with_name(out.stem + "_map.png")], inputs=[path, diff])
    track = Track(cfg, build_lap_track(path, cfg), text, Path(path))
    total = len(qss_map_speeds(track)) * cfg.qss.points
    bar = progress_factory(total, cfg.name) if progress_factory else None
    try:
        lap = qss_lap(track, progress=bar.update if bar is not None else None, check=False)
    finally:
        if bar is not None:
            bar.close()
    job = LapJob(name=cfg.name, lap=lap)
    job.files.append(lap.to_hdf5(out))
    job.files.extend(lap.save_plots(out.with_suffix("")))
    return job
