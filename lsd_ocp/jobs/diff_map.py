"""``lsd-ocp diff-map``: locking-torque maps of a differential
(:func:`lsd_ocp.api.diffmap.diff_map`), to HDF5 and PNG."""

from __future__ import annotations

from pathlib import Path

from lsd_ocp.jobs.common import check_outputs


def write_diff_map(
    config: str | Path,
    output: str | Path | None = None,
) -> tuple[Path, Path, list[str]]:
    """Compute the maps of Figs 3.2, 3.8 and 3.22 for ``config``; write HDF5 and PNG.

    Returns the two paths and a few summary lines for the terminal.
    """
    from lsd_ocp.api.diffmap import diff_map, load_diff

    config = Path(config)
    load_diff(config)  # a bad file is reported before the output paths, as before
    h5 = Path(output) if output is not None else Path(f"{config.stem}_diff_map.h5")
    png = h5.with_suffix(".png")
    check_outputs(h5, [png], inputs=[config])
    result = diff_map(config)
    result.to_hdf5(h5)
    (png,) = result.save_plots(h5.with_suffix(""))
    return h5, png, result.summary
