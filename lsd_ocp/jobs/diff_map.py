"""``lsd-ocp diff-map``: locking-torque maps of a differential, to HDF5 and PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lsd_ocp import results
from lsd_ocp.config.loader import dump_resolved, load_data, validate
from lsd_ocp.jobs.common import check_outputs


def _load_diff(path: Path) -> tuple[Any, str, Any]:
    """The differential config of a diff file or of a car file, its name and resolved data."""
    data, src = load_data(path)
    if isinstance(data, dict) and "differential" in data:
        from lsd_ocp.config.car import CarConfig

        car = validate(data, CarConfig, src)
        return car.differential, f"{car.name} differential", data
    from lsd_ocp.config.differential import DiffConfig

    return validate(data, DiffConfig, src), path.stem, data


def write_diff_map(
    config: str | Path,
    output: str | Path | None = None,
) -> tuple[Path, Path, list[str]]:
    """Compute the maps of Figs 3.2, 3.8 and 3.22 for ``config``; write HDF5 and PNG.

    Returns the two paths and a few summary lines for the terminal.
    """
    from lsd_ocp.diffmap import compute_diff_map, plot_diff_map

    config = Path(config)
    diff_cfg, name, data = _load_diff(config)
    h5 = Path(output) if output is not None else Path(f"{config.stem}_diff_map.h5")
    png = h5.with_suffix(".png")
    check_outputs(h5, [png], inputs=[config])
    dmap = compute_diff_map(diff_cfg)
    groups: dict[str, dict[str, results.Var]] = {"diff_map": {}}
    for key, (array, units, dims) in dmap.arrays().items():
        groups["diff_map"][key] = results.Var(array, units, tuple(dims))
    result = results.ResultFile(
        kind="diff-map",
        groups=groups,
        group_attrs={"diff_map": dict(dmap.attrs())},
        attrs={"config_yaml": dump_resolved(data), "config_file": str(config), "name": name},
    )
    results.write(h5, result)
    plot_diff_map(dmap, png)
    summary = [f"{name}: {diff_cfg.type} differential"]
    summary += [f"  {k} = {v}" for k, v in dmap.attrs().items() if not isinstance(v, list)]
    return h5, png, summary
